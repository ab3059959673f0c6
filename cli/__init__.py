"""The `travdata` command-line interface (Typer), installed as `travdata.cli`."""

__all__ = ["app", "main"]


def __getattr__(name: str):  # lazy, so `import travdata.cli` stays cheap
    if name in ("app", "main"):
        from travdata.cli import app as _app_module

        return getattr(_app_module, name)
    raise AttributeError(name)
