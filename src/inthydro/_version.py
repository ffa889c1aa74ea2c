"""The installed version of inthydro (``0+unknown`` when running from a source tree), at the
bottom of the layers so that the writers of files (:mod:`inthydro.io.netcdf`, the study's cache)
can record it without importing the package's facade.

It is read from the installed distribution's ``METADATA`` (its ``Version:`` line), found on
``sys.path`` in order as :mod:`importlib.metadata` finds it, without that module's import
(30-40 ms of every command's start-up); where no ``inthydro-*.dist-info`` is found,
:mod:`importlib.metadata` is asked after all.
"""
import os
import sys


def _from_dist_info():
    """``Version:`` of the first ``inthydro-*.dist-info/METADATA`` on ``sys.path``, or None."""
    for entry in sys.path:
        try:
            names = os.listdir(entry or ".")
        except OSError:
            continue
        for name in names:
            if name.startswith("inthydro-") and name.endswith(".dist-info"):
                try:
                    with open(os.path.join(entry or ".", name, "METADATA"),
                              encoding="utf-8") as fh:
                        for line in fh:
                            if line.startswith("Version:"):
                                return line.split(":", 1)[1].strip()
                            if not line.strip():
                                break       # the headers end at the first empty line
                except OSError:
                    continue
    return None


def _version():
    found = _from_dist_info()
    if found is not None:
        return found
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version("inthydro")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree
        return "0+unknown"


__version__ = _version()
