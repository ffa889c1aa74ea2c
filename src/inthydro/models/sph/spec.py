"""``model.equations = "sph"``: the continuum limit at fixed h of an SPH scheme
(:class:`~.model.SPHModel`, docs/theory/particles.md#sph-limits), the scheme's options in the
case's ``[sph]`` section."""
from __future__ import annotations

from ...keys import boolean, choice, nonnegative, positive
from ..registry import ModelSpec, register_model
from .model import DENSITY, PRESSURE, VISCOSITY, SPHModel

#: the ``[sph]`` section: key -> (default, converter)
SECTION = {"pressure": ("symmetric", choice(*PRESSURE)),
           "viscosity": ("none", choice(*VISCOSITY)),
           "density": ("continuity", choice(*DENSITY)),
           "viscosity_alpha": (1.0, positive),
           "xsph": (0.0, nonnegative),
           "background_pressure": (0.0, nonnegative),
           "shift_time": (0.0, nonnegative),
           "density_correction": (0.0, nonnegative),
           "edac": (False, boolean),
           "edac_alpha": (0.5, positive),
           "average_pressure": (True, boolean),
           "incompressible": (False, boolean)}


def _check(case, state):
    """Refused where the forms do not apply (an energy equation, the lattice quadrature, random
    fluxes); the warnings: the fluid keys they do not read."""
    sc, fc = case["sph"], case["fluid"]
    if state.energy:
        raise ValueError("model.equations='sph': needs model.energy=false (the SPH forms are "
                         "barotropic and isothermal)")
    if case["kernel"]["quadrature"] != "continuum":
        raise ValueError(f"kernel.quadrature={case['kernel']['quadrature']!r}: "
                         "model.equations='sph' needs the continuum quadrature")
    if case["fluctuations"]["enabled"]:
        raise ValueError("fluctuations.enabled=true: model.equations='sph' has no random fluxes")
    unused = [k for k in ("bulk_viscosity",) if fc[k]]
    if sc["viscosity"] not in ("morris", "laminar", "adami") and fc["viscosity"]:
        unused.insert(0, "viscosity")
    return [f"fluid.{key}={fc[key]!r}: model.equations='sph' with sph.viscosity="
            f"{sc['viscosity']!r} does not use it" for key in unused]


def _edac(sc, fc, h):
    """EDAC's options (``sph.edac``): ν_e = ``edac_alpha h c/8`` as PySPH's ``EDACScheme`` sets
    it, c = ``fluid.sound_speed``; None without."""
    if not sc["edac"]:
        return None
    c = fc["sound_speed"]
    return {"viscosity": sc["edac_alpha"] * h * c / 8.0, "sound_speed": c,
            "average": sc["average_pressure"]}


def _build(ctx):
    sc, kc, fc = ctx.case["sph"], ctx.case["kernel"], ctx.case["fluid"]
    h = kc.get("h", kc["r0"])
    return SPHModel(ctx.interpolant, ctx.eos, ctx.transport, ctx.state.temperature,
                    sc["pressure"], sc["viscosity"], sc["density"], sc["viscosity_alpha"],
                    h, sc["xsph"], fc["rest_density"], sc["background_pressure"],
                    sc["shift_time"], _edac(sc, fc, h), sc["incompressible"],
                    sc["density_correction"])


SPEC = register_model(ModelSpec(
    name="sph",
    build=_build,
    work_fields=lambda ctx: SPHModel.batch_fields(ctx.ndim, ctx.case["sph"]),
    fft_count=lambda model, random=False: None,
    section=SECTION,
    check=_check,
    distributed=True,
    restartable=False,
    exponential=False,
    state_fields=lambda ctx: ctx.state.size + (ctx.case["sph"]["density"] != "summation")
    + ctx.case["sph"]["edac"]))
