"""The installed version of inthydro (``0+unknown`` when running from a source tree), at the
bottom of the layers so that the writers of files (:mod:`inthydro.io.netcdf`, the study's cache)
can record it without importing the package's facade."""
from importlib.metadata import PackageNotFoundError, version as _version

try:
    __version__ = _version("inthydro")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0+unknown"
