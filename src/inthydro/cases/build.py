"""From a resolved case to the objects of a run: grid, transforms, kernel, interpolant, fluid,
model, simulation, initial state and output times — each built once (README, Layout)."""
from __future__ import annotations

import math
import warnings
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass

import numpy as np

from ..exponential import exponential_fields
from ..fft import fftw_effort, make_transforms, threads_for
from ..fluctuations.equilibrium import equilibrium_sample
from ..fluctuations.noise import RandomFluxes
from ..fluctuations.pairs import PairFluxes, pair_count
from ..fluctuations.stream import generator
from ..fluid import IdealGas, LinearEOS, Tait, VanDerWaals
from ..fluid.transport import transport_from_case
from ..grid import Grid
from ..integrators.registry import scheme
from ..integrators.equation import Equation
from ..interpolant import Interpolant
from ..models.catalog import ModelContext, model_spec
from ..models.state import StateLayout
from ..parallel import launched_ranks, make_layout
from ..simulation import Simulation, listed_times, output_times
from ..smoothing import conventions, kernel
from ..smoothing.cut import cut
from .initial import INITIAL, background
from .resources import check_frames, check_memory, check_steps

EOS = {"ideal": lambda f: IdealGas(f["gas_constant"], f["gamma"]),
       "van-der-waals": lambda f: VanDerWaals(f["gas_constant"], f["gamma"], f["a"], f["b"]),
       "tait": lambda f: Tait(f["rest_density"], f["sound_speed"], f["tait_exponent"],
                              f["background_pressure"], f["heat_capacity"]),
       "linear": lambda f: LinearEOS(f["rest_density"], f["sound_speed"],
                                     f["background_pressure"], f["heat_capacity"])}


class CaseWarning(UserWarning):
    """A case that runs but is unlikely to mean what it says."""


@contextmanager
def _section(name):
    """Name the section in an error raised by a constructor (``r0=-1: …`` → ``kernel.r0=-1: …``)."""
    try:
        yield
    except ValueError as exc:
        raise ValueError(f"{name}.{exc}") from None


@dataclass
class Run:
    """Everything a run needs, built from one resolved case."""
    case: dict
    grid: Grid
    model: object
    simulation: Simulation
    state: np.ndarray
    times: list
    #: the estimated peak memory of the run (of this rank's process), bytes
    #: (:func:`.resources.check_memory`)
    memory: float = 0.0


def build(case, serial=False):
    """The :class:`Run` of a resolved case (see :mod:`inthydro.cases.schema`).  Defaults that
    depend on other keys are written into ``case``: ``time.cfl = 0.5`` when no ``dt`` is given,
    ``output.every = t_end``, ``kernel.r0`` from ``kernel.h`` in ``kernel.convention``.
    ``serial``: the run of this process alone even under ``mpirun`` (a study's runs, split
    between the ranks), else distributed over the ranks ``mpirun`` started.

    Everything that can be checked from the case is checked before any array is allocated: the
    number of frames and the memory of the run (:mod:`.resources`), a kernel wider than half the
    box; the initial state is computed with floating-point errors raised, and refused when it is
    not one the model can evolve."""
    g, kc, mc, fc, ic, tc = (case[s] for s in ("grid", "kernel", "model", "fluid", "initial", "time"))
    if "dt" in tc and "cfl" in tc:
        raise ValueError(f"time.dt={tc['dt']!r}, time.cfl={tc['cfl']!r}: give one of them, not both")
    shape, length = g["shape"], g["length"]
    if len(length) == 1:
        length = length * len(shape)
    if len(length) != len(shape):
        raise ValueError(f"grid.length={g['length']!r}: must be one number or {len(shape)} numbers")
    ranks = 1 if serial else launched_ranks()
    layout = make_layout(tuple(shape), threads=threads_for(math.prod(shape) // ranks),
                         effort=fftw_effort(), serial=serial)
    if layout.distributed:
        _check_distributed(case, layout)
    grid = Grid(tuple(shape), tuple(length), layout=layout)
    with _section("fluid"):
        eos = EOS[fc["eos"]](fc)
        transport = transport_from_case(fc)
    if fc["b"] * ic["density"] >= 1.0:
        raise ValueError(f"fluid.b={fc['b']!r}: b * initial.density must be < 1 (van der Waals)")
    # isothermal: T held at the background temperature of [initial]
    state = StateLayout(grid.ndim, None if mc["energy"] else _background(eos, ic)[1])
    if not state.energy and fc["conductivity"]:
        warnings.warn(f"fluid.conductivity={fc['conductivity']!r}: model.energy=false has no "
                      "heat current; the conductivity is not used", CaseWarning, stacklevel=2)
    eos_m, transport_m = state.fluid(eos, transport)
    spec = model_spec(mc["equations"])
    _check_model(case, spec, state)
    ctx = ModelContext(case, grid, eos, transport, state, eos_m, transport_m)
    if spec.uses_kernel:
        name = _our_kernel(kc, grid.ndim)
        with _section("kernel"):
            ctx.kernel = _kernel(kc, name, grid)
    fields = spec.work_fields(ctx)
    xc = case["fluctuations"]
    if xc["enabled"]:
        fields += _noise_fields(grid.ndim) + (spec.noise_fields(ctx) if spec.noise_fields else 0)
        if xc["noise"] == "pair":   # two samples and their sum, every pair
            fields += 3 * pair_count(grid, ctx.kernel) * (grid.ndim * (grid.ndim + 3) // 2)
    oc = case["output"]
    if "every" in oc and "times" in oc:
        raise ValueError(f"output.every={oc['every']!r}, output.times={oc['times']!r}: give one "
                         "of them, not both")
    if "times" not in oc:
        oc.setdefault("every", tc["t_end"])
    check_frames(case)           # before the frame times are listed: there may be 1e8 of them
    if "times" in oc:
        times = listed_times(tc["t_end"], oc["times"])
        late = [t for t in oc["times"] if t > tc["t_end"]]
        if late:
            warnings.warn(f"output.times: {len(late)} of the times are after time.t_end="
                          f"{tc['t_end']!r}, the first {late[0]!r}; they are written only by a "
                          "restart to a later t_end", CaseWarning, stacklevel=2)
    else:
        times = output_times(tc["t_end"], oc["every"])
    stepper = scheme(tc["integrator"])
    if stepper.kind == "exponential" and not spec.exponential:
        raise ValueError(f"time.integrator={tc['integrator']!r}: the exponential integrators "
                         f"linearize the integral model or the reference, not model.equations="
                         f"{spec.name!r}; use an explicit one (rk4, ssp-rk3, ssp-rk43)")
    if stepper.kind == "exponential":   # coefficients and stages, in fields' worth
        fields += exponential_fields(grid.shape, state.energy, tc["integrator"],
                                     stepper.kept_steps)
    state_fields = state.size if spec.state_fields is None else spec.state_fields(ctx)
    memory = check_memory(case, fields, state_fields, layout=layout)

    ctx.transforms = make_transforms(grid.shape, mc["backend"] or None, layout=grid.layout)
    if spec.uses_kernel:
        with _section("kernel"):
            ctx.interpolant = Interpolant(grid, ctx.kernel, kc["quadrature"], kc["weight"],
                                          transforms=ctx.transforms, dealias=mc["dealias"])
    with _section(spec.own_section) if spec.own_section else nullcontext():
        model = spec.build(ctx)
    state = _initial_state(model, ic)
    if "dt" not in tc:
        tc.setdefault("cfl", CFL)   # recorded in the case: every resolved parameter is written
    dt, cfl = tc.get("dt"), tc.get("cfl")
    noise = _fluctuations(case["fluctuations"], model)
    if noise is not None and tc["integrator"] == "ornstein-uhlenbeck" \
            and case["fluctuations"]["noise"] != "interpolant":
        raise ValueError(f"fluctuations.noise={case['fluctuations']['noise']!r}: "
                         "time.integrator='ornstein-uhlenbeck' updates the linearized equations "
                         "with the noise that balances their dissipation (noise = 'interpolant') "
                         "only")
    state_before = state
    if noise is not None and case["fluctuations"]["start"] == "equilibrium":
        # a k_B too large overflows the sample: bad_state names what it made, without numpy's
        # warnings before the error
        with np.errstate(over="ignore", invalid="ignore"):
            state = equilibrium_sample(model, state, noise.fluxes.boltzmann, noise.rng,
                                       noise.fluxes.normals)
            bad = model.bad_state(state)
        if bad is not None:
            raise ValueError(f"fluctuations.boltzmann={noise.fluxes.boltzmann!r}: the equilibrium "
                             f"start is non-physical, {bad[0]} at "
                             f"{model.grid.describe_point(bad[1])}: the fluctuations of a cell of "
                             f"volume {grid.cell_volume:.4g} are too large for this k_B")
    with _section("time"):
        simulation = Simulation(model, tc["integrator"], dt=dt, cfl=cfl, noise=noise)
    if noise is not None:       # once the integrator is known to take the noise
        _check_linear(case, spec, model, state_before)
    check_steps(case, simulation.dt_limit(state))
    return Run(case, grid, model, simulation, state, times, memory)


def expected_cell_rms(model, y, boltzmann):
    """The equilibrium rms of δρ/ρ0 in one cell for ``k_B = boltzmann`` about the mean state of
    ``y`` (:func:`inthydro.fluctuations.modes.cell_rms`); None where that state has no
    equilibrium density fluctuations ((∂P/∂ρ)_T ≤ 0)."""
    from ..models.linear import mean_state
    from ..fluctuations.modes import LinearFluctuations, cell_rms
    rho0, _, T0 = mean_state(model, y)
    try:
        return cell_rms(LinearFluctuations(model, boltzmann, rho0, T0))
    except ValueError:
        return None


def _check_linear(case, spec, model, y):
    """Warn when a nonlinear stochastic stepper runs a model with the interpolant's noise at
    cell fluctuations above the level its spec measured (``nonlinear_level``: the integral
    model's; the reference showed no such dynamic excess, and the exact update
    (ornstein-uhlenbeck) is linear whatever k_B)."""
    xc, integrator = case["fluctuations"], case["time"]["integrator"]
    level = spec.nonlinear_level_of(case)
    if integrator == "ornstein-uhlenbeck" or level is None or xc["noise"] != "interpolant":
        return
    kB = xc["boltzmann"]
    rms = expected_cell_rms(model, y, kB)
    if rms is None or rms <= level:
        return
    warnings.warn(f"fluctuations.boltzmann={kB!r}: the equilibrium cell rms of drho/rho is "
                  f"{100 * rms:.3g} %, above the {100 * level:.3g} % where "
                  f"time.integrator={integrator!r} biases the {spec.name} model's static structure "
                  f"factors by more than 1 % (docs/results.md); to stay linear, lower "
                  f"fluctuations.boltzmann below {kB * (level / rms) ** 2:.2g} or use "
                  "time.integrator='ornstein-uhlenbeck'", CaseWarning, stacklevel=2)


#: the time.cfl of a case that gives neither time.dt nor time.cfl
CFL = 0.5


def _check_distributed(case, layout):
    """Refuse, on a run over several ranks, a model whose spec is not ``distributed`` (every
    registered one is, the SPH forms too); a decomposition the grid cannot take is refused by
    the layout, a reach wider than a block by the pair sums and the pair noise."""
    where = f"a run on {layout.size} ranks"
    name = case["model"]["equations"]
    if not model_spec(name).distributed:
        raise ValueError(f"model.equations={name!r}: not supported on {where} (run it on one)")


def _check_model(case, spec, state):
    """The model's own checks (:attr:`~inthydro.models.registry.ModelSpec.check`: refusals, and
    warnings of keys it does not read), then the random fluxes it takes."""
    for message in (spec.check(case, state) if spec.check else None) or ():
        warnings.warn(message, CaseWarning, stacklevel=3)
    xc = case["fluctuations"]
    if not xc["enabled"]:
        return
    if xc["noise"] == "pair" and ("pair" not in spec.noises
                                  or case["kernel"]["quadrature"] != "lattice"):
        raise ValueError("fluctuations.noise='pair': the paper's pair noise (Eqs. 42-44) needs "
                         "model.equations = 'integral' and kernel.quadrature = 'lattice'")
    if xc["noise"] not in spec.noises:
        raise ValueError(f"fluctuations.noise={xc['noise']!r}: model.equations={spec.name!r} "
                         f"takes noise = {', '.join(repr(n) for n in spec.noises)}")


def _noise_fields(d):
    """Grid fields a fluctuating run holds beyond a deterministic one, whatever the model: two
    unit noise samples and their stage combination (``d(d+1)/2 + d`` components each), the
    stress and the heat current (the model's own batches: its spec's ``noise_fields``)."""
    components = d * (d + 1) // 2 + d
    return 3 * components + d * d + d


def _fluctuations(xc, model):
    """The :class:`~inthydro.integrators.equation.Equation` of ``[fluctuations]`` (None when not
    enabled): the model's rhs, its random fluxes with ``k_B = boltzmann`` — through the
    interpolant, or the paper's pair noise of Eqs. 42–44 when ``noise = "pair"`` (lattice
    quadrature only) — their unit normals by ``generator`` — and a numpy Generator on the
    PCG64 bit generator seeded with ``seed`` (docs/theory/fluctuations.md#random-stream)."""
    if not xc["enabled"]:
        return None
    if "boltzmann" not in xc:
        raise ValueError("fluctuations.boltzmann: missing (required when fluctuations.enabled "
                         "= true)")
    form = xc["noise"]
    fluxes = (PairFluxes if form == "pair" else RandomFluxes)(model, xc["boltzmann"],
                                                               generator=xc["generator"])
    rng = generator(xc["seed"])
    return Equation(model.rhs, fluxes, rng)


def _our_kernel(kc, ndim):
    """Our name for the case's ``kernel.name`` in ``kernel.convention``; given ``kernel.h``,
    the r0 it maps to is written into the case (recorded as ``kernel_r0``), as given
    ``kernel.r0`` is (:mod:`inthydro.smoothing.conventions`)."""
    if "h" in kc:
        name, r0 = conventions.resolve(kc["convention"], kc["name"], kc["h"], ndim)
        kc.setdefault("r0", r0)
        return name
    return conventions.entry(kc["convention"], kc["name"], ndim).kernel


def _kernel(kc, name, grid):
    """The case's kernel, our ``name`` with ``kernel.r0`` (cut at ``kernel.cutoff`` h as a code
    cuts it, :mod:`inthydro.smoothing.cut`), refused when it is wider than half
    the box (it would reach its own periodic images), with a warning when it removes most of the
    box's longest wave or when the lattice quadrature samples it on fewer than one point per r0
    (Eq. 45)."""
    if "r0" not in kc:
        raise ValueError("r0: missing (give kernel.r0 or kernel.h; required for "
                         "model.equations='integral' and 'sph')")
    r0, half = kc["r0"], 0.5 * min(grid.length)
    if r0 >= half:
        raise ValueError(f"r0={r0!r}: the kernel is wider than half the box ({half:.6g}): it "
                         "reaches its own periodic images, and the flow is smoothed away")
    ker = kernel(name, r0)
    if "cutoff" in kc:              # in units of the code's h (r0 in our convention)
        if ker.support is not None:
            raise ValueError(f"cutoff={kc['cutoff']!r}: kernel {name!r} has a compact support "
                             f"({ker.support:g} r0) of its own; only an unbounded kernel is cut")
        ker = cut(ker, kc["cutoff"] * kc.get("h", r0) / r0)
    k_box = 2 * math.pi / max(grid.length)
    kept = float(ker.fhat(k_box, grid.ndim))
    if kept < 0.5:
        warnings.warn(f"kernel.r0={r0!r}: f^(2 pi/L) = {kept:.3g}: the kernel removes most of "
                      "the box's longest wave", CaseWarning, stacklevel=3)
    dx = max(grid.spacing)
    if kc["quadrature"] == "lattice" and dx >= r0:
        warnings.warn(f"kernel.r0={r0!r}: the lattice quadrature needs r0 > the grid spacing "
                      f"{dx:.4g} (Eq. 45); expect an O(1) error", CaseWarning, stacklevel=3)
    return ker


def _background(eos, ic):
    """``(ρ0, T0, p0)`` of ``[initial]``, a background that does not exist refused naming its key."""
    try:
        with np.errstate(over="raise", invalid="raise", divide="raise"):
            return background(eos, ic)
    except (OverflowError, FloatingPointError, ZeroDivisionError):
        raise ValueError(f"initial.pressure={ic.get('pressure')!r}: no background state of "
                         "this equation of state has it") from None


def _initial_state(model, ic):
    """The conserved initial state of ``[initial]`` on the model's modes; a value that overflows
    (``initial.amplitude = 1e300``) or a state the model cannot evolve is refused, and so is,
    for an isothermal model, an initial temperature that is not T0 everywhere."""
    if not model.energy:   # the model's equation of state is held at T0: ρ0 from P(ρ0, T0) = p0
        ic = dict(ic, temperature=model.state.temperature)
        rho0 = _background(model.eos, ic)[0]
        ic = {k: v for k, v in ic.items() if k != "pressure"}
        ic["density"] = rho0
    layout = model.grid.layout
    try:
        with np.errstate(over="raise", invalid="raise"):
            rho, v, T = INITIAL[ic["type"]](model.grid, model.eos, ic)
            state = model.conserved(rho, v, T)
        overflow = False
    except (OverflowError, FloatingPointError):
        overflow = True
    if layout.any(overflow):    # on every rank, wherever it overflowed
        numbers = {k: v for k, v in ic.items() if isinstance(v, float)}
        key = max(numbers, key=lambda k: abs(numbers[k]))
        raise ValueError(f"initial.{key}={numbers[key]!r}: the initial state overflows") from None
    if not model.energy and not layout.all(np.all(np.abs(T - model.state.temperature)
                                                  <= 1e-12 * model.state.temperature)):
        raise ValueError(f"initial.type={ic['type']!r}: T varies from "
                         f"{layout.min(np.min(T)):.6g} to "
                         f"{layout.max(np.max(T)):.6g}, but model.energy=false holds it at "
                         f"T0 = {model.state.temperature:.6g}")
    bad = model.bad_state(state)
    if bad is not None:
        raise ValueError(f"initial.type={ic['type']!r}: non-physical initial state, {bad[0]} at "
                         f"{model.grid.describe_point(bad[1])}")
    rho, _, T = model.primitives(state)
    unstable = model.eos.unstable(rho, T)
    unstable = layout.first(None if unstable is None else (0, *unstable))
    if unstable is not None and layout.is_root:
        warnings.warn(f"initial.type={ic['type']!r}: {unstable[0]} at "
                      f"{model.grid.describe_point(unstable[1])}; the equations have no interface "
                      "energy to hold a phase separation", CaseWarning, stacklevel=3)
    return model.project(state)   # start on the modes the tendencies live on
