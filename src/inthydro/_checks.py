"""Argument checks shared by every constructor: one message shape, naming the argument."""
from __future__ import annotations

import difflib
import math
import os

import numpy as np


def refuse_existing(name, path, overwrite):
    """``ValueError("name='path': file exists …")`` unless ``overwrite`` or ``path`` is new:
    nothing already written is replaced without being asked."""
    path = os.fspath(path)
    if os.path.exists(path) and not overwrite:
        raise ValueError(f"{name}={path!r}: file exists (pass --overwrite to replace it)")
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
    near = difflib.get_close_matches(str(word), [str(o) for o in options], n=1)
    return f" (did you mean {near[0]!r}?)" if near else ""
