"""The `travdata` command-line interface (Typer), installed as `travdata.cli`."""

__all__ = ["app", "main"]


# lazy: app imports every travdata.cli.X, whose import runs this __init__ first: at the top it would be a cycle
def __getattr__(name: str):
    if name in ("app", "main"):
        from travdata.cli import app as _app_module

        return getattr(_app_module, name)
    raise AttributeError(name)
