"""Every model, by the name ``model.equations`` gives it: each registers one :class:`ModelSpec`
from its own package (``models/<name>/``), and this module is all that the case layer asks about
a model — its own case section, its checks, how many grid fields it holds (the memory estimate),
what random fluxes it takes and how it is built (docs/architecture.md, *Adding a model*).

The shape of PySPH's ``Scheme`` and Dedalus' registries: a model owns its options and refuses
what it does not take; a chooser (:func:`model_spec`) picks one by name.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

#: the registered models, in the order of registration (the order ``model.equations`` lists)
MODELS: dict = {}


@dataclass
class ModelContext:
    """What a resolved case has made before its model: ``case`` (resolved), ``grid``, the fluid
    as given (``eos``, ``transport``) and as the model holds it (``state``, the
    :class:`~inthydro.models.state.StateLayout`; ``eos_m``, ``transport_m``, held at T0 when
    isothermal), and, where the model uses a kernel, ``kernel``; ``transforms`` and
    ``interpolant`` once they are made (after the memory check)."""
    case: dict
    grid: Any
    eos: Any
    transport: Any
    state: Any
    eos_m: Any
    transport_m: Any
    kernel: Any = None
    transforms: Any = None
    interpolant: Any = None

    @property
    def ndim(self):
        return self.grid.ndim

    @property
    def dealias(self):
        return self.case["model"]["dealias"]


@dataclass(frozen=True)
class ModelSpec:
    """One model, as the case layer sees it.

    ``name``: its ``model.equations``.  ``build(ctx)``: the model.  ``work_fields(ctx)``: the
    grid fields one deterministic evaluation holds beyond the state (transform batches, the
    tendency), for the memory estimate; ``noise_fields(ctx)``: those an evaluation with random
    fluxes adds (None: the model takes none).  ``section``: its own case section's keys,
    ``{key: (default, converter)}`` (:mod:`inthydro.keys`), resolved for this model only and
    refused with another (``section_name``, default ``name``).  ``check(case, state)``: refuses
    (``ValueError`` naming the key) what the model does not take, before anything is allocated,
    and returns the warnings the case deserves (one line each).  ``uses_kernel``: it reads ``[kernel]`` (its r0 required).  ``noises``: the
    ``fluctuations.noise`` forms it takes.  ``distributed``, ``restartable``, ``exponential``:
    whether it runs over several ranks, continues from a run's file, and has the linearization
    the exponential integrators and the exact update stand on.  ``state_fields(ctx)``: the
    components of its state (default: the fluid's).  ``nonlinear_level``: the cell rms of δρ/ρ0
    above which a nonlinear stochastic stepper was measured to bias its structure factors by 1 %
    (None: not measured), or a function of the resolved case that gives it
    (:meth:`nonlinear_level_of`).  ``fft_count(model, random)``: its single-field transforms per
    evaluation, ``(forward, inverse)``."""
    name: str
    build: Callable
    work_fields: Callable
    fft_count: Callable
    noise_fields: Callable | None = None
    section: dict = field(default_factory=dict)
    section_name: str | None = None
    check: Callable | None = None
    uses_kernel: bool = True
    noises: tuple = ()
    distributed: bool = True
    restartable: bool = True
    exponential: bool = True
    state_fields: Callable | None = None
    nonlinear_level: float | Callable | None = None

    def nonlinear_level_of(self, case):
        """:attr:`nonlinear_level` for the resolved ``case`` (None: none applies)."""
        level = self.nonlinear_level
        return level(case) if callable(level) else level

    @property
    def own_section(self):
        """The name of its own case section (None when it has no keys of its own)."""
        return (self.section_name or self.name) if self.section else None


def register_model(spec):
    """Add ``spec`` under its name (once: a second spec of one name is an error)."""
    if spec.name in MODELS:
        raise ValueError(f"model {spec.name!r}: registered twice")
    MODELS[spec.name] = spec
    return spec


def model_names():
    """The registered models' names, in the order of registration."""
    return tuple(MODELS)


def model_spec(name):
    """The :class:`ModelSpec` of ``model.equations = name``; a ``ValueError`` naming every choice
    otherwise."""
    if name not in MODELS:
        raise ValueError(f"model.equations={name!r}: must be one of {', '.join(MODELS)}")
    return MODELS[name]


def model_sections():
    """``{section: model name}`` of the models' own case sections."""
    return {spec.own_section: spec.name for spec in MODELS.values() if spec.own_section}
