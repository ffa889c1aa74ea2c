"""From a resolved case to the objects of a run: grid, transforms, kernel, interpolant, fluid,
model, simulation, initial state and output times — each built once (DESIGN.md's data flow)."""
from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from ..fft import make_transforms
from ..fluid import IdealGas, Transport, VanDerWaals
from ..grid import Grid
from ..interpolant import Interpolant
from ..models.integral import IntegralModel
from ..models.navier_stokes import NavierStokesModel
from ..simulation import Simulation, output_times
from ..smoothing import kernel, kernel_names
from .initial import INITIAL

EQUATIONS = ("integral", "navier-stokes")
EOS = {"ideal": lambda f: IdealGas(f["gas_constant"], f["gamma"]),
       "van-der-waals": lambda f: VanDerWaals(f["gas_constant"], f["gamma"], f["a"], f["b"])}


@contextmanager
def _section(name):
    """Name the section in an error raised by a constructor (``r0=-1: …`` → ``kernel.r0=-1: …``)."""
    try:
        yield
    except ValueError as exc:
        raise ValueError(f"{name}.{exc}") from None


def _choice(key, value, options):
    if value not in options:
        raise ValueError(f"{key}={value!r}: must be one of {', '.join(options)}")
    return value


@dataclass
class Run:
    """Everything a run needs, built from one resolved case."""
    case: dict
    grid: Grid
    model: object
    simulation: Simulation
    state: np.ndarray
    times: list


def build(case):
    """The :class:`Run` of a resolved case (see :mod:`inthydro.cases.schema`).  Defaults that
    depend on other keys are written into ``case``: ``time.cfl = 0.5`` when no ``dt`` is given,
    ``output.every = t_end``."""
    g, kc, mc, fc, ic, tc = (case[s] for s in ("grid", "kernel", "model", "fluid", "initial", "time"))
    shape, length = g["shape"], g["length"]
    if len(length) == 1:
        length = length * len(shape)
    if not 1 <= len(shape) <= 3 or any(n < 2 for n in shape):
        raise ValueError(f"grid.shape={shape!r}: must be 1-3 integers >= 2")
    if len(length) != len(shape):
        raise ValueError(f"grid.length={g['length']!r}: must be one number or {len(shape)} numbers")
    grid = Grid(tuple(shape), tuple(length))
    transforms = make_transforms(grid.shape, mc["backend"] or None)
    with _section("fluid"):
        eos = EOS[_choice("eos", fc["eos"], tuple(EOS))](fc)
        transport = Transport(fc["viscosity"], fc["bulk_viscosity"], fc["conductivity"],
                              fc["temperature_exponent"], fc["reference_temperature"])
    equations = _choice("model.equations", mc["equations"], EQUATIONS)
    if equations == "integral":
        if "r0" not in kc:
            raise ValueError("kernel.r0: missing (required for model.equations='integral')")
        with _section("kernel"):
            ker = kernel(_choice("name", kc["name"], tuple(kernel_names())), kc["r0"])
            interp = Interpolant(grid, ker, kc["quadrature"], kc["weight"],
                                 transforms=transforms, dealias=mc["dealias"])
        model = IntegralModel(interp, eos, transport)
    else:
        model = NavierStokesModel(grid, eos, transport, transforms=transforms, dealias=mc["dealias"])
    init = INITIAL[_choice("initial.type", ic["type"], tuple(INITIAL))]
    state = model.conserved(*init(grid, eos, ic))
    bad = model.bad_state(state)
    if bad is not None:
        raise ValueError(f"initial.type={ic['type']!r}: non-physical initial state, {bad[0]} at grid "
                         f"index {tuple(int(i) for i in bad[1])}")
    if mc["dealias"]:  # start in the space the tendencies live in
        state = transforms.inverse(transforms.forward(state) * grid.dealias_mask)
    if "dt" in tc and "cfl" in tc:
        raise ValueError(f"time.dt={tc['dt']!r}, time.cfl={tc['cfl']!r}: give one of them, not both")
    for key in ("t_end", "dt", "cfl"):
        if key in tc and not tc[key] > 0:
            raise ValueError(f"time.{key}={tc[key]!r}: must be > 0")
    if "dt" not in tc:
        tc.setdefault("cfl", 0.5)   # recorded in the case: every resolved parameter is written
    dt, cfl = tc.get("dt"), tc.get("cfl")
    simulation = Simulation(model, _choice("time.integrator", tc["integrator"], ("rk4", "ssp-rk3")),
                            dt=dt, cfl=cfl)
    every = case["output"].setdefault("every", tc["t_end"])
    if not every > 0:
        raise ValueError(f"output.every={every!r}: must be > 0")
    return Run(case, grid, model, simulation, state, output_times(tc["t_end"], every))
