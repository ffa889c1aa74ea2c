"""Argument checks shared by every constructor: one message shape, naming the argument."""
from __future__ import annotations

import difflib
import errno
import math
import os
import tempfile

import numpy as np


def cache_dir():
    """The user's cache of inthydro: ``$XDG_CACHE_HOME/inthydro`` (default ``~/.cache/inthydro``),
    where FFTW wisdom and the runs of studies without an output file are kept."""
    from pathlib import Path
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "inthydro"


def writable_path(name, path, overwrite=False):
    """``path``, a file about to be written, once it is known that it can be: its directory
    exists and is writable, it is not a directory, and it does not exist unless ``overwrite`` —
    nothing already written is replaced without being asked.  Else ``ValueError`` naming
    ``name`` and the path.

    Writable means a file can be created there: ``os.access`` alone says yes to root for
    ``/proc`` or a read-only mount, so a probe file is created and removed."""
    path = os.fspath(path)
    folder = os.path.dirname(path) or "."
    if os.path.isdir(path):
        raise ValueError(f"{name}={path!r}: is a directory")
    if not os.path.isdir(folder):
        raise ValueError(f"{name}={path!r}: directory {folder!r} does not exist")
    if not os.access(folder, os.W_OK):
        raise ValueError(f"{name}={path!r}: directory {folder!r} is not writable")
    try:
        fd, probe = tempfile.mkstemp(prefix=".inthydro-probe-", dir=folder)
    except OSError as exc:      # /proc says ENOENT: nothing a reader can act on
        why = "" if exc.errno == errno.ENOENT else f": {exc.strerror or exc}"
        raise ValueError(f"{name}={path!r}: directory {folder!r} is not writable (a file cannot "
                         f"be created there{why})") from None
    os.close(fd)
    os.unlink(probe)
    if os.path.exists(path) and not overwrite:
        raise ValueError(f"{name}={path!r}: file exists (pass --overwrite to replace it)")
    return path


def distinct_outputs(outputs, inputs=()):
    """Each ``(key, path, overwrite)`` output writable; no output the same file as another or as
    an input (``inputs``: paths), ``--overwrite`` or not: nothing read or written is lost."""
    seen = {os.path.realpath(p): f"{name}" for name, p in inputs}
    for key, path, overwrite in outputs:
        if path is None:
            continue
        real = os.path.realpath(path)
        if real in seen:
            raise ValueError(f"{key}={os.fspath(path)!r}: the same file as {seen[real]}")
        seen[real] = f"{key}={os.fspath(path)!r}"
        writable_path(key, path, overwrite)


def require_extension(key, path, allowed, what):
    """``path`` ends in one of ``allowed`` (what it will hold, ``what``, needs them)."""
    if os.path.splitext(os.fspath(path))[1].lower() not in allowed:
        raise ValueError(f"{key}={os.fspath(path)!r}: {what} needs one of the extensions "
                         f"{', '.join(allowed)}")


#: the image formats a figure may be written in (matplotlib's, by the file's extension)
FIGURES = (".png", ".pdf", ".svg", ".jpg", ".jpeg", ".eps")


def figure_path(name, path, overwrite=False):
    """:func:`writable_path` for an image: its extension must name a format, since matplotlib
    would otherwise add ``.png`` and write a file that was never checked."""
    path = writable_path(name, path, overwrite)
    if os.path.splitext(path)[1].lower() not in FIGURES:
        raise ValueError(f"{name}={path!r}: an image needs one of the extensions "
                         f"{', '.join(FIGURES)}")
    return path


def finite_number(name, value, above=None, at_least=None) -> float:
    """``float(value)`` if it is a real number (not a bool), finite, and ``> above`` /
    ``>= at_least`` where given; else ``ValueError("name=value: must be a finite number > above")``."""
    bound = "" if above is None else f" > {above:g}"
    bound = bound if at_least is None else f" >= {at_least:g}"
    ok = (not isinstance(value, bool) and isinstance(value, (int, float, np.integer, np.floating))
          and math.isfinite(value)
          and (above is None or value > above) and (at_least is None or value >= at_least))
    if not ok:
        raise ValueError(f"{name}={value!r}: must be a finite number{bound}")
    return float(value)


def did_you_mean(word, options) -> str:
    """`` (did you mean 'x'?)`` for the option closest to ``word``, or ``""``: the one hint every
    unknown key, section or value gets."""
    options = [str(o) for o in options]
    lowered = {o.lower(): o for o in options}
    near = difflib.get_close_matches(str(word).lower(), list(lowered), n=1)
    return f" (did you mean {lowered[near[0]]!r}?)" if near else ""
