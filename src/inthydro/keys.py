"""The converters of case keys: each takes ``(key, value)``, returns the value in its type and
raises a one-line ``ValueError`` naming the key and the value it rejects.  The case schema
(:mod:`inthydro.cases.schema`) and the models' own sections (:mod:`inthydro.models.registry`)
are written with them; they stand below both."""
from __future__ import annotations

import math

from ._checks import did_you_mean

#: a key without a default: the case must give it
REQUIRED = object()
#: absent unless given: TOML has no null
OPTIONAL = object()
#: the largest integer a key may take: a run records every key as a 64-bit netCDF attribute
INT_MAX = 2**63 - 1


def is_number(value):
    """An int or a float, not a bool."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def real(key, value):
    """A finite number, as a float."""
    if not is_number(value) or not math.isfinite(value):
        raise ValueError(f"{key}={value!r}: must be a finite number")
    return float(value)


def integer(key, value):
    """An integer of magnitude at most :data:`INT_MAX`."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"{key}={value!r}: must be an integer")
    if not -INT_MAX <= value <= INT_MAX:
        raise ValueError(f"{key}={value!r}: must be an integer of magnitude <= 2^63 - 1 (a run "
                         "records it as a 64-bit attribute)")
    return value


def string(key, value):
    """A string."""
    if not isinstance(value, str):
        raise ValueError(f"{key}={value!r}: must be a string")
    return value


def boolean(key, value):
    """true or false."""
    if not isinstance(value, bool):
        raise ValueError(f"{key}={value!r}: must be true or false")
    return value


def list_of(convert, what):
    """A converter for one value or a list of values, each read by ``convert``."""
    def converter(key, value):
        items = value if isinstance(value, list) else [value]
        try:
            return [convert(key, v) for v in items] if items else convert(key, value)
        except ValueError:
            raise ValueError(f"{key}={value!r}: must be {what}") from None
    return converter


def positive(key, value):
    """A finite number > 0."""
    value = real(key, value)
    if not value > 0:
        raise ValueError(f"{key}={value!r}: must be > 0")
    return value


def nonnegative(key, value):
    """A finite number >= 0."""
    value = real(key, value)
    if not value >= 0:
        raise ValueError(f"{key}={value!r}: must be >= 0")
    return value


def counting(key, value):
    """An integer >= 1."""
    value = integer(key, value)
    if value < 1:
        raise ValueError(f"{key}={value!r}: must be an integer >= 1")
    return value


def choice(*options):
    """A converter for one of the strings ``options`` (a near miss suggested)."""
    def convert(key, value):
        if string(key, value) not in options:
            raise ValueError(f"{key}={value!r}: must be one of {', '.join(options)}"
                             f"{did_you_mean(value, options)}")
        return value
    return convert
