"""The case file: sections, keys, defaults, ``--set`` overrides, and the resolved parameters.

A case is a TOML file (``docs/cases.md`` documents every key).  :func:`load` reads it, applies
``--set section.key=value`` overrides, checks that every section and key is known and of the right
type, fills the defaults, and returns the *resolved* case: a plain ``{section: {key: value}}``
dictionary with every key present, which is what a run records in its output.
"""
from __future__ import annotations

import math
import tomllib
from pathlib import Path

from .._checks import did_you_mean
from ..keys import (OPTIONAL, REQUIRED, boolean, choice, counting, integer, list_of, positive,
                    real, string)
from ..interpolant import QUADRATURES, WEIGHTS
from ..models.catalog import MODELS, model_names, model_sections
from ..integrators.registry import names as integrator_names
from ..fluid.transport import case_keys as transport_keys
from ..fluctuations.names import GENERATORS
from .build import EOS

_ints = list_of(integer, "an integer or a list of integers")
_floats = list_of(real, "a finite number or a list of them")


def _seed(key, value):
    value = integer(key, value)
    if value < 0:
        raise ValueError(f"{key}={value!r}: must be an integer >= 0")
    return value


def _shape(key, value):
    shape = _ints(key, value)
    if not 1 <= len(shape) <= 3 or any(n < 2 for n in shape):
        raise ValueError(f"{key}={value!r}: must be 1-3 integers >= 2")
    return shape


def _lengths(key, value):
    lengths = _floats(key, value)
    if any(not L > 0 for L in lengths):
        raise ValueError(f"{key}={value!r}: every length must be > 0")
    return lengths


def _times(key, value):
    if value == []:
        raise ValueError(f"{key}={value!r}: must be increasing times >= 0 (omit the key for none)")
    times = _floats(key, value)
    times = times if isinstance(times, list) else [times]
    if not times or any(t < 0 for t in times) or any(b <= a for a, b in zip(times, times[1:])):
        raise ValueError(f"{key}={value!r}: must be increasing times >= 0")
    return times


def _cfl(key, value):
    value = positive(key, value)
    if value > 1:
        raise ValueError(f"{key}={value!r}: must be <= 1 (both steppers are stable for the "
                         "largest rate alone and for their sum up to 1)")
    return value


def _backend(key, value):
    from ..fft import registered_backends
    return value if string(key, value) == "" else choice(*registered_backends())(key, value)


def _convention(key, value):
    from ..smoothing.conventions import CONVENTIONS
    return choice(*CONVENTIONS)(key, value)


def _check_kernel(kc, ndim):
    """``kernel.name`` in ``kernel.convention`` and ``ndim`` dimensions, and one width: ``r0``
    (ours) or ``h`` (the code's smoothing length, from which r0 is derived).  Both may be given
    only as a run records them, r0 the one h gives."""
    from ..smoothing.conventions import entry
    conv, code = kc["convention"], entry(kc["convention"], kc["name"], ndim)
    if "h" in kc and "r0" in kc and kc["r0"] != code.factor * kc["h"]:
        raise ValueError(f"kernel.r0={kc['r0']!r}, kernel.h={kc['h']!r}: give one of them, not "
                         f"both (h gives r0 = {code.factor * kc['h']!r})")
    if "r0" in kc and "h" not in kc and conv != "inthydro":
        raise ValueError(f"kernel.r0={kc['r0']!r}: kernel.convention={conv!r} takes kernel.h, the "
                         f"code's smoothing length (r0 = {code.factor:g} h is derived from it)")


def _initial_type(key, value):
    from .initial import INITIAL
    return choice(*INITIAL)(key, value)


TWO_PI = 2.0 * math.pi

#: the models ``model.equations`` chooses, as they registered (:mod:`inthydro.models.catalog`):
#: the paper's integral equations, the navier-stokes reference, and the continuum limit of an
#: SPH scheme at fixed h (docs/theory/particles.md#sph-limits)
EQUATIONS = model_names()

#: sections one model reads, by the ``model.equations`` that reads them (each model's spec):
#: resolved (every key filled) for that model only, and refused, when given, with any other
MODEL_SECTIONS = model_sections()

#: section -> key -> (default, converter); every converter names the key and the value it rejects
SCHEMA = {
    "grid": {"shape": (REQUIRED, _shape), "length": ([TWO_PI], _lengths)},
    "kernel": {"name": ("exponential", string), "convention": ("inthydro", _convention),
               "r0": (OPTIONAL, positive), "h": (OPTIONAL, positive),
               "cutoff": (OPTIONAL, positive),
               "quadrature": ("continuum", choice(*QUADRATURES)),
               "weight": ("volume", choice(*WEIGHTS))},
    "model": {"equations": ("integral", choice(*EQUATIONS)),
              "dealias": (False, boolean), "energy": (True, boolean), "backend": ("", _backend)},
    **{section: MODELS[name].section for section, name in MODEL_SECTIONS.items()},
    "fluid": {"eos": ("ideal", choice(*EOS)), "gas_constant": (1.0, positive),
              "gamma": (5.0 / 3.0, real), "a": (0.0, real), "b": (0.0, real),
              "rest_density": (1.0, positive), "sound_speed": (1.0, positive),
              "tait_exponent": (7.0, positive), "background_pressure": (0.0, real),
              "heat_capacity": (1.0, positive),
              "viscosity": (0.0, real), "bulk_viscosity": (0.0, real),
              "conductivity": (0.0, real), **transport_keys()[0],
              "reference_temperature": (1.0, positive), "reference_density": (1.0, positive),
              **transport_keys()[1]},
    "initial": {"type": (REQUIRED, _initial_type), "amplitude": (1e-3, real),
                "density": (1.0, positive), "temperature": (1.0, positive),
                "pressure": (OPTIONAL, positive), "mode": (1, counting),
                "velocity": (1.0, real), "thickness": (0.1, positive), "width": (0.5, positive),
                "shift": ([0.0], list_of(real, "a number or a list of numbers, one per axis")),
                "uniform_density": (False, boolean)},
    "time": {"t_end": (REQUIRED, positive), "dt": (OPTIONAL, positive),
             "cfl": (OPTIONAL, _cfl), "integrator": ("rk4", choice(*integrator_names()))},
    "fluctuations": {"enabled": (False, boolean), "boltzmann": (OPTIONAL, positive),
                     "seed": (0, _seed), "start": ("initial", choice("initial", "equilibrium")),
                     "noise": ("interpolant", choice("interpolant", "pair")),
                     "generator": (GENERATORS[0], choice(*GENERATORS))},
    "output": {"every": (OPTIONAL, positive), "times": (OPTIONAL, _times),
               "diagnostics_every": (10, counting),
               "title": ("", string), "units": ("nondimensional", choice("nondimensional", "SI"))},
}


#: keys that moved (case files before the SPH scheme's options had their own section): an old key
#: is refused naming its new place, never read as an alias
MOVED = {("model", "pressure"): "sph.pressure", ("model", "viscosity"): "sph.viscosity",
         ("model", "density"): "sph.density", ("model", "viscosity_alpha"): "sph.viscosity_alpha",
         ("fluctuations", "form"): "fluctuations.noise"}


def _moved(section, key, value):
    """The one-line refusal of a key that moved (:data:`MOVED`, and ``model.form``)."""
    name = f"{section}.{key}={value!r}"
    if (section, key) == ("model", "form"):
        if value == "sph":
            return f'{name}: moved: use model.equations = "sph" (its options in [sph])'
        return (f"{name}: removed: model.equations chooses the model (\"integral\", the paper's "
                "form and the default, \"navier-stokes\" or \"sph\"); drop the key")
    extra = " (with model.equations = \"sph\")" if section == "model" else ""
    return f"{name}: moved to {MOVED[section, key]}{extra}"


def upgrade(case):
    """A case as a run's file recorded it before the keys moved (:data:`MOVED`), in today's
    keys: ``model.form = "sph"`` is ``model.equations = "sph"`` with the scheme's keys in
    ``[sph]``, the paper's form drops them (they were not read), ``fluctuations.form`` is
    ``fluctuations.noise``.  A case in today's keys is returned as it is (a copy)."""
    case = {s: dict(v) if isinstance(v, dict) else v for s, v in case.items()}
    model = case.get("model")
    if isinstance(model, dict) and ("form" in model or any(
            section == "model" and key in model for section, key in MOVED)):
        moved = {key: model.pop(key) for section, key in MOVED
                 if section == "model" and key in model}
        if model.pop("form", "paper") == "sph":
            model["equations"] = "sph"
            case["sph"] = {**moved, **case.get("sph", {})}
    noise = case.get("fluctuations")
    if isinstance(noise, dict) and "form" in noise:
        noise.setdefault("noise", noise.pop("form"))
    return case


def parse_set(item):
    """``"section.key=value"`` → ``(section, key, value)``; the value is read as TOML, and taken
    as a plain string when it is not TOML."""
    if "=" not in item or "." not in item.split("=", 1)[0]:
        raise ValueError(f"--set {item!r}: expected section.key=value")
    path, text = item.split("=", 1)
    section, key = path.strip().split(".", 1)
    try:
        value = tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        value = text.strip()
    return section, key.strip(), value


def read(path):
    """The raw ``{section: {key: value}}`` of a TOML case file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"case={str(path)!r}: cannot read ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise ValueError(f"case={str(path)!r}: not a text file (a case is UTF-8 TOML)") from None
    try:
        return tomllib.loads(text), text
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"case={str(path)!r}: not valid TOML ({exc})") from None


#: keys whose default is another key's value: each coefficient's law parameters (its exponents,
#: ...) default to the shared ones
DERIVED = transport_keys()[2]

#: keys of which a case gives at most one; overriding one drops the other from the file
EXCLUSIVE = {("time", "dt"): "cfl", ("time", "cfl"): "dt", ("kernel", "r0"): "h", ("kernel", "h"): "r0",
             ("output", "every"): "times", ("output", "times"): "every"}

#: keys an override of ``[]`` removes, as if the file did not give them: ``--set output.times=[]``
#: clears a case's listed times, so that its ``output.every`` (or every's default) applies
CLEARABLE = {("output", "times")}


def resolve(raw, overrides=()):
    """Apply ``overrides`` (``(section, key, value)``), check every key, fill the defaults.

    An override of ``time.dt`` replaces a ``time.cfl`` of the file (and the other way round); an
    override of ``[]`` removes a :data:`CLEARABLE` key (and leaves its exclusive partner).  A
    model's own section (:data:`MODEL_SECTIONS`: ``[sph]``) is resolved for that model only and
    refused with another — except that an override of ``model.equations`` drops the file's
    sections of the other models (``--set model.equations=navier-stokes`` runs the reference of a
    case of the SPH limit), not one an override gives; a key that moved (:data:`MOVED`, ``model.form``) is refused naming
    its new place."""
    raw = {s: dict(v) if isinstance(v, dict) else v for s, v in raw.items()}
    overridden = set()
    for section, key, value in overrides:
        raw.setdefault(section, {})
        if not isinstance(raw[section], dict):
            raise ValueError(f"{section}={raw[section]!r}: must be a [section]")
        if value == [] and (section, key) in CLEARABLE:
            raw[section].pop(key, None)
            overridden.add((section, key))
            continue
        other = EXCLUSIVE.get((section, key))
        if other is not None and (section, other) not in overridden:
            raw[section].pop(other, None)
        raw[section][key] = value
        overridden.add((section, key))
    if ("model", "equations") in overridden:      # the file's section of the model it replaces
        chosen = raw["model"]["equations"]
        for section, model in MODEL_SECTIONS.items():
            if model != chosen and not any(s == section for s, _ in overridden):
                raw.pop(section, None)
    resolved = {}
    for section, entries in raw.items():
        if section not in SCHEMA:
            raise ValueError(f"[{section}]: unknown section{did_you_mean(section, SCHEMA)}")
        if not isinstance(entries, dict):
            raise ValueError(f"{section}={entries!r}: must be a [section]")
        for key in entries:
            if (section, key) in MOVED or (section, key) == ("model", "form"):
                raise ValueError(_moved(section, key, entries[key]))
            if key not in SCHEMA[section]:
                raise ValueError(f"{section}.{key}: unknown key{did_you_mean(key, SCHEMA[section])}")
    for section, keys in SCHEMA.items():
        given = raw.get(section, {})
        if section in MODEL_SECTIONS and resolved["model"]["equations"] != MODEL_SECTIONS[section]:
            if section in raw:
                raise ValueError(f"[{section}]: read only by model.equations = "
                                 f"\"{MODEL_SECTIONS[section]}\", not "
                                 f"{resolved['model']['equations']!r}; drop the section")
            continue
        out = resolved[section] = {}
        for key, (default, convert) in keys.items():
            if key in given:
                out[key] = convert(f"{section}.{key}", given[key])
            elif default is REQUIRED:
                raise ValueError(f"{section}.{key}: missing (required)")
            elif default is not OPTIONAL:
                out[key] = list(default) if isinstance(default, list) else default
    for key, shared in DERIVED.items():
        if shared in resolved["fluid"]:
            resolved["fluid"].setdefault(key, resolved["fluid"][shared])
    _check_kernel(resolved["kernel"], len(resolved["grid"]["shape"]))
    return resolved


def load(path, overrides=()):
    """Read, override and resolve a case file: ``(resolved, text)``."""
    raw, text = read(path)
    return resolve(raw, [parse_set(o) if isinstance(o, str) else o for o in overrides]), text


def _toml_value(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return repr(value)


def dumps(case):
    """The resolved case as TOML text (``tomllib.loads(dumps(c)) == c``)."""
    lines = []
    for section, entries in case.items():
        lines.append(f"[{section}]")
        lines += [f"{key} = {_toml_value(value)}" for key, value in entries.items()]
        lines.append("")
    return "\n".join(lines)


def flatten(case):
    """``{"section_key": value}`` for netCDF attributes (lists stay lists, booleans become 0/1)."""
    flat = {}
    for section, entries in case.items():
        for key, value in entries.items():
            flat[f"{section}_{key}"] = int(value) if isinstance(value, bool) else value
    return flat
