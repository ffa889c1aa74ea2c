"""Case files: the TOML schema (:mod:`.schema`), named initial conditions (:mod:`.initial`) and
the construction of a run from a resolved case (:mod:`.build`)."""
from .build import Run, build
from .initial import INITIAL
from .schema import SCHEMA, dumps, flatten, load, parse_set, resolve

__all__ = ["Run", "build", "INITIAL", "SCHEMA", "dumps", "flatten", "load", "parse_set", "resolve"]
