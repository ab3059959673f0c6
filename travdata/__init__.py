"""travdata: traversability-aware legged navigation data and evaluation toolkit."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("travdata")
except PackageNotFoundError:  # running from a source tree that was not installed
    __version__ = "0.0.0+source"

__all__ = ["__version__"]
