"""Record the tendencies (right-hand sides) of ~2600 model configurations, and compare a later
tree's against the record: the guard of a refactor of the models that must leave every tendency
bit-identical (to 1e-15 of its scale).

    python benchmarks/tendencies.py --write FILE.npz      # evaluate and record
    python benchmarks/tendencies.py --compare FILE.npz    # again, compare; exit 1 on a change
    python benchmarks/tendencies.py --count               # how many configurations, by kind

Every configuration is built as a user builds a run: a shipped case (``cases/sound_wave_1d.toml``,
``cases/taylor_green_2d.toml``, ``cases/taylor_green_3d.toml``, one per dimension) with ``--set``
style overrides (``inthydro.cases.load(path, overrides)``, then ``inthydro.cases.build``); a
combination the case schema or the build refuses (a ``ValueError``) is skipped and not counted.
The overrides span

* the dimension and the grid: 8 and 9 cells in 1D, 8x8 and 9x7 in 2D, 6x6x6 and 5x5x5 in 3D,
  the odd grids with anisotropic lengths; a few 96x88 and 21x20x20 grids on 2 threads, where the
  fused kernels run their parallel compilations;
* every FFT backend registered and importable here (:func:`inthydro.fft.registered_backends`:
  numpy, scipy, pyfftw, mpi4py-fft on one process): pyfftw in every group (the default, whose
  in-place inverse workspaces the fused kernels read padded) and beside it one other, chosen by
  a hash of the configuration's label, so that each appears with every model and fluid;
* ``model.equations`` integral, navier-stokes and sph, ``model.energy`` true and false,
  ``model.dealias``; for the integral model and the sph forms the kernel (every library kernel,
  and every code kernel of ``kernel.convention`` through ``kernel.h``), ``kernel.quadrature`` and
  ``kernel.weight``, chosen by the label's hash; every ``[sph]`` pressure x viscosity x density
  form, and PySPH's schemes as their cases assemble them (:data:`SPH_SCHEMES`: wcsph, tvf, edac,
  isph, gtvf);
* every equation of state (ideal, van-der-waals, tait, linear) and six transport sets: constant
  η, ζ, κ; all zero; ζ = κ = 0; η = 0; one power law shared by the three; three laws of
  different shapes (η and ζ formed apart);
* fluctuations (``rk3-stochastic``, a fixed seed): the interpolant's random fluxes (both
  models) and the paper's pair noise (integral model, lattice quadrature);
* the Hamiltonian form of the isothermal integral laws (``integral.form``), with and without
  the random fluxes, for the fluids and transports it takes;
* the fused (numba) and the numpy path: where ``cases.build`` gives a fused model (or fused
  random fluxes) a twin of it is built with ``fused=False`` on the same interpolant/transforms
  (the models' and :class:`~inthydro.fluctuations.noise.RandomFluxes`' own keyword), and
  recorded as its own configuration (``path=numpy``).

Each configuration is evaluated at a fixed state: the built initial state with a seeded smooth
perturbation of ρ, v and T (and of ρ_SPH apart from σ), which keeps ρ and T positive.  What is
evaluated is what the integrators call: the equation ``Scheme.equation(model, noise)`` makes — the
model's ``rhs`` (with ``out=`` where it takes one, as RK4 calls it), and for a fluctuating run the
:class:`~inthydro.integrators.equation.Equation` with its noise: its drift, ``noise(y, z)`` (the
random fluxes' tendency per unit 1/√Δt) and ``increment(y, (z_A, z_B), Δt, weights)`` of
rk3-stochastic's first stage, the random fluxes folded into one rhs evaluation as the stepper
runs them; the unit noise is drawn by ``sample()`` from the run's generator reset to its state
after the build.  Per evaluation the transforms' own count of single-field FFTs
(``Transforms.counts``) is recorded, and the count the model states (``model.fft_count()``).
Each evaluation runs twice (the rhs also once more after the fluctuating ones): a second result
that is not the first to the bit is reported as not repeatable.

``--compare`` prints the number of configurations, how many are bit-identical, how many are
within 1e-15 (max|new − old| / max|old|, per array), the largest of that ratio and its
configuration, and every configuration with another FFT count, missing from the tree or new in
it; it exits with status 1 on any of these.

To be repeatable the script fixes what would otherwise vary between runs: one thread (the
parallel group two), ``FFTW_ESTIMATE`` planning (``--fftw-effort``; ``FFTW_MEASURE``, the
project's default, picks plans by timing: two runs under it, each with fresh wisdom, differed by
up to 1.7e-13 of the tendency's scale on the 96x88 grids) and FFTW wisdom in a fresh temporary
directory (``XDG_CACHE_HOME``), not the user's cache (whose wisdom of other runs would choose
the plans).  The record keeps these settings; a compare
under other settings says so.  The first run on a tree compiles numba's kernels (about a
minute); the evaluations then take well under a minute on 2 cores.
"""
from __future__ import annotations

import argparse
import atexit
import collections
import inspect
import json
import math
import os
import shutil
import sys
import tempfile
import time
import warnings
import zlib
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CASES = REPO / "cases"
BASE_CASE = {1: "sound_wave_1d.toml", 2: "taylor_green_2d.toml", 3: "taylor_green_3d.toml"}
TOLERANCE = 1e-15
#: the perturbation's seed and amplitudes (relative for ρ, T and ρ_SPH; absolute for v)
SEED, DRHO, DV, DT_REL = 20240601, 0.05, 0.1, 0.05
#: the fluctuations: k_B, the stream's seed, the Δt of the increment
BOLTZMANN, NOISE_SEED, NOISE_DT = 1e-4, 7, 1e-3
R0 = 1.3
TWO_PI = 2 * math.pi

GRIDS = {1: [("8", [8], [TWO_PI]), ("9", [9], [5.0])],
         2: [("8x8", [8, 8], [TWO_PI, TWO_PI]), ("9x7", [9, 7], [TWO_PI, 5.0])],
         3: [("6x6x6", [6, 6, 6], [TWO_PI] * 3), ("5x5x5", [5, 5, 5], [TWO_PI, 5.0, 4.0])]}
#: grids large enough for the fused kernels' parallel compilations on 2 threads
#: (models.fused.PARALLEL_POINTS per thread)
PARALLEL_GRIDS = [("96x88", [96, 88], [TWO_PI, TWO_PI]), ("21x20x20", [21, 20, 20], [TWO_PI] * 3)]

EOS = {"ideal": {"eos": "ideal", "gas_constant": 1.0, "gamma": 1.4},
       "van-der-waals": {"eos": "van-der-waals", "gas_constant": 1.0, "gamma": 1.4, "a": 0.3,
                         "b": 0.2},
       "tait": {"eos": "tait", "rest_density": 1.0, "sound_speed": 1.3, "tait_exponent": 7.0,
                "background_pressure": 0.2, "heat_capacity": 1.5},
       "linear": {"eos": "linear", "rest_density": 1.0, "sound_speed": 1.3,
                  "background_pressure": 0.1, "heat_capacity": 1.5}}
_ALL = {"viscosity": 0.05, "bulk_viscosity": 0.02, "conductivity": 0.08}
TRANSPORT = {
    "const": dict(_ALL),
    "zero": {"viscosity": 0.0, "bulk_viscosity": 0.0, "conductivity": 0.0},
    "shear": {"viscosity": 0.05, "bulk_viscosity": 0.0, "conductivity": 0.0},   # ζ = κ = 0
    "no-shear": {"viscosity": 0.0, "bulk_viscosity": 0.03, "conductivity": 0.08},  # η = 0
    "power": dict(_ALL, temperature_exponent=0.7, density_exponent=0.5,
                  reference_temperature=0.9, reference_density=1.1),
    "split": dict(_ALL, viscosity_density_exponent=1.0,
                  bulk_viscosity_temperature_exponent=0.5,
                  conductivity_temperature_exponent=0.7, conductivity_density_exponent=-0.3),
}
#: the transport sets of the fluctuating runs: ζ = κ = 0 (no heat current, a stress of η alone)
#: with the integral model's interpolant noise only, whose fused random batches it changes
NOISE_TRANSPORT = {("integral", "interpolant"): ("const", "shear", "no-shear", "power"),
                   ("integral", "pair"): ("const", "no-shear", "power"),
                   ("navier-stokes", "interpolant"): ("const", "no-shear", "power")}
SPH_FORMS = [(p, v, n) for p in ("symmetric", "sum-over-product")
             for v in ("none", "morris", "monaghan") for n in ("continuity", "summation")]
#: PySPH's schemes as their cases assemble them (the pair sums' laminar and Adami viscosities,
#: XSPH, the transport velocities, EDAC, the incompressible projection, GTVF's forms)
SPH_SCHEMES = {
    "wcsph": {"pressure": "symmetric", "viscosity": "laminar", "density": "continuity",
              "xsph": 0.5},
    "tvf": {"pressure": "adami", "viscosity": "adami", "density": "summation",
            "background_pressure": 4.0, "shift_time": 0.01},
    "edac": {"pressure": "adami", "viscosity": "adami", "density": "summation",
             "background_pressure": 4.0, "shift_time": 0.01, "edac": True},
    "isph": {"pressure": "symmetric", "viscosity": "laminar", "density": "summation",
             "incompressible": True},
    "gtvf": {"pressure": "symmetric", "viscosity": "laminar", "density": "gtvf",
             "background_pressure": 4.0, "shift_time": 0.01, "density_correction": 0.01},
}


# ---- settings fixed before inthydro is imported ---------------------------------------------

def _settings(effort):
    """Fix what varies between runs (module doc); returns the settings the record keeps."""
    os.environ["INTHYDRO_FFTW_EFFORT"] = effort
    os.environ["INTHYDRO_THREADS"] = "1"
    os.environ.pop("INTHYDRO_FFT", None)
    cache = tempfile.mkdtemp(prefix="tendencies-cache-")
    atexit.register(shutil.rmtree, cache, ignore_errors=True)
    os.environ["XDG_CACHE_HOME"] = cache
    return {"fftw_effort": effort, "threads": 1}


# ---- the configurations ----------------------------------------------------------------------

class Spec:
    """One configuration before it is built: its label (ordered ``name=value`` items, the path
    added once built), the case and its overrides, the threads, and whether it is the numpy
    twin of a fused build."""

    def __init__(self, group, label, d, overrides, threads=1, twin=False):
        self.group, self.label, self.d = group, label, d
        self.case = BASE_CASE[d]
        self.overrides, self.threads, self.twin = overrides, threads, twin

    def text(self):
        return " ".join(f"{k}={v}" for k, v in self.label)


def _toml(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return repr(value)


def _sets(section, values):
    return [f"{section}.{k}={_toml(v)}" for k, v in values.items()]


def _pick(label, salt, options):
    """One of ``options`` by a hash of the label: the same choice for the same label whatever
    else the enumeration holds."""
    return options[zlib.crc32(f"{label}|{salt}".encode()) % len(options)]


def _num(x):
    return f"{x:.4g}"


def _grid_items(d, name, shape, length):
    return [("d", d), ("grid", name), ("L", "x".join(_num(x) for x in length))], \
        {"shape": shape, "length": length}


def enumerate_specs(backends):
    """Every configuration (module doc), twins included."""
    from inthydro.smoothing import kernel_names
    from inthydro.smoothing.conventions import CONVENTIONS, table

    from inthydro.fft import backends as fft_backends

    distributed = set(fft_backends(distributed=True))
    kernels = list(kernel_names())
    # compact kernels: Monaghan's pair sum must reach less than the box
    compact = [k for k in kernels if k not in ("exponential", "gaussian", "spectral")]

    def usable(d):
        """The backends of a d-dimensional grid: mpi4py-fft transforms 2 or 3 axes only."""
        return [b for b in backends if d > 1 or b not in distributed]

    def two(label, d):
        """pyfftw and one other backend (or one, where pyfftw is not installed)."""
        names = usable(d)
        others = [b for b in names if b != "pyfftw"]
        if "pyfftw" not in names or not others:
            return [_pick(label, "backend", names)]
        return ["pyfftw", _pick(label, "backend", others)]

    def one(label, d):
        return [_pick(label, "backend", usable(d))]

    specs = []

    def add(group, items, d, grid, backend, model, extra, threads=1, fused_twin=True):
        label = list(items)
        label.insert(4, ("backend", backend))
        over = (_sets("grid", grid) + ["time.dt=0.001", f"model.backend={_toml(backend)}",
                                       f"model.equations={_toml(model)}"] + extra)
        specs.append(Spec(group, label, d, over, threads))
        if fused_twin:
            specs.append(Spec(group, label, d, over, threads, twin=True))

    def kernel_choice(tag, d, lattice=False):
        """Kernel, quadrature and weight by the tag's hash (``lattice``: that quadrature).  The
        spectral kernel (a delta function) has no lattice form; in 3D the lattice quadrature
        takes no exponential kernel, whose reach (and pair noise) spans a thousand images of
        the box and takes seconds."""
        slow = ("spectral", "exponential") if d == 3 else ("spectral",)
        name = _pick(tag, "kernel", [k for k in kernels if k not in slow] if lattice
                     else kernels)
        quad = "lattice" if lattice else "continuum" if name in slow else _pick(
            tag, "quadrature", ["continuum", "lattice"])
        weight = _pick(tag, "weight", ["volume", "eq29"]) if quad == "lattice" else "volume"
        return name, quad, weight

    def fluid_sets(eos, tr):
        return _sets("fluid", EOS[eos]) + _sets("fluid", TRANSPORT[tr])

    # the integral model and the reference, deterministic
    for d, grids in GRIDS.items():
        for gname, shape, length in grids:
            gitems, grid = _grid_items(d, gname, shape, length)
            for model in ("integral", "navier-stokes"):
                for eos in EOS:
                    for tr in TRANSPORT:
                        for energy in (True, False):
                            tag = f"{model}|{d}|{gname}|{eos}|{tr}|{energy}"
                            dealias = _pick(tag, "dealias", [False, True])
                            items = [("model", model), *gitems, ("eos", eos), ("transport", tr),
                                     ("energy", int(energy))]
                            extra = fluid_sets(eos, tr) + [f"model.energy={_toml(energy)}",
                                                           f"model.dealias={_toml(dealias)}",
                                                           f"kernel.r0={R0}"]
                            if model == "integral":
                                name, quad, weight = kernel_choice(tag, d)
                                items += [("kernel", name), ("quadrature", quad),
                                          ("weight", weight)]
                                extra += [f"kernel.name={_toml(name)}",
                                          f"kernel.quadrature={_toml(quad)}",
                                          f"kernel.weight={_toml(weight)}"]
                            items += [("dealias", int(dealias)), ("noise", "none")]
                            for backend in two(tag, d):
                                add("deterministic", items, d, grid, backend, model, extra)

    # the SPH forms (isothermal, continuum quadrature, no fluctuations)
    for d, grids in GRIDS.items():
        for gname, shape, length in grids:
            gitems, grid = _grid_items(d, gname, shape, length)
            for eos in EOS:
                for pressure, viscosity, density in SPH_FORMS:
                    tag = f"sph|{d}|{gname}|{eos}|{pressure}|{viscosity}|{density}"
                    name = _pick(tag, "kernel", compact if viscosity == "monaghan"
                                 else [k for k in kernels if k != "spectral"])
                    dealias = _pick(tag, "dealias", [False, True])
                    alpha = _pick(tag, "alpha", [1.0, 0.5]) if viscosity == "monaghan" else 1.0
                    tr = "shear" if viscosity == "morris" else "zero"
                    items = [("model", "sph"), *gitems, ("eos", eos), ("transport", tr),
                             ("energy", 0), ("kernel", name), ("dealias", int(dealias)),
                             ("sph", f"{pressure},{viscosity},{density}")]
                    if viscosity == "monaghan":
                        items.append(("alpha", alpha))
                    items.append(("noise", "none"))
                    extra = fluid_sets(eos, tr) + [
                        "model.energy=false", f"model.dealias={_toml(dealias)}",
                        f"kernel.r0={R0}", f"kernel.name={_toml(name)}",
                        f"sph.pressure={_toml(pressure)}", f"sph.viscosity={_toml(viscosity)}",
                        f"sph.density={_toml(density)}", f"sph.viscosity_alpha={alpha!r}"]
                    for backend in one(tag, d):
                        add("sph", items, d, grid, backend, "sph", extra, fused_twin=False)

    # PySPH's schemes (barotropic: linear and Tait; a compact kernel for the pair sums)
    for d, grids in GRIDS.items():
        for gname, shape, length in grids:
            gitems, grid = _grid_items(d, gname, shape, length)
            for eos in ("linear", "tait"):
                for scheme, forms in SPH_SCHEMES.items():
                    tag = f"sph-scheme|{d}|{gname}|{eos}|{scheme}"
                    name = _pick(tag, "kernel", compact)
                    dealias = _pick(tag, "dealias", [False, True])
                    items = [("model", "sph"), *gitems, ("eos", eos), ("transport", "shear"),
                             ("energy", 0), ("kernel", name), ("dealias", int(dealias)),
                             ("scheme", scheme), ("noise", "none")]
                    extra = fluid_sets(eos, "shear") + [
                        "model.energy=false", f"model.dealias={_toml(dealias)}",
                        f"kernel.r0={R0}", f"kernel.name={_toml(name)}"] + [
                        f"sph.{key}={_toml(value)}" for key, value in forms.items()]
                    for backend in one(tag, d):
                        add("sph", items, d, grid, backend, "sph", extra, fused_twin=False)

    # fluctuations: the interpolant's random fluxes (both models), the pair noise (lattice)
    for d, grids in GRIDS.items():
        for gname, shape, length in grids:
            gitems, grid = _grid_items(d, gname, shape, length)
            for model, noise in (("integral", "interpolant"), ("integral", "pair"),
                                 ("navier-stokes", "interpolant")):
                for eos in EOS:
                    for tr in NOISE_TRANSPORT[model, noise]:
                        for energy in (True, False):
                            tag = f"{model}|{noise}|{d}|{gname}|{eos}|{tr}|{energy}"
                            dealias = _pick(tag, "dealias", [False, True])
                            items = [("model", model), *gitems, ("eos", eos), ("transport", tr),
                                     ("energy", int(energy))]
                            extra = fluid_sets(eos, tr) + [
                                f"model.energy={_toml(energy)}", f"model.dealias={_toml(dealias)}",
                                f"kernel.r0={R0}", "time.integrator=\"rk3-stochastic\"",
                                "fluctuations.enabled=true", f"fluctuations.boltzmann={BOLTZMANN}",
                                f"fluctuations.seed={NOISE_SEED}", "fluctuations.start=\"initial\"",
                                f"fluctuations.noise={_toml(noise)}"]
                            if model == "integral":
                                name, quad, weight = kernel_choice(tag, d, noise == "pair")
                                items += [("kernel", name), ("quadrature", quad),
                                          ("weight", weight)]
                                extra += [f"kernel.name={_toml(name)}",
                                          f"kernel.quadrature={_toml(quad)}",
                                          f"kernel.weight={_toml(weight)}"]
                            items += [("dealias", int(dealias)), ("noise", noise)]
                            for backend in one(tag, d):
                                add("fluctuating", items, d, grid, backend, model, extra)

    # the Hamiltonian form of the isothermal integral laws ([integral] form; numpy only): the
    # fluids and transports it takes (the others are refused and skipped), with and without noise
    for d, grids in GRIDS.items():
        for gname, shape, length in grids:
            gitems, grid = _grid_items(d, gname, shape, length)
            for eos in ("ideal", "linear"):
                for tr in ("const", "zero", "shear", "no-shear"):
                    for noise in ("none", "interpolant"):
                        tag = f"hamiltonian|{noise}|{d}|{gname}|{eos}|{tr}"
                        dealias = _pick(tag, "dealias", [False, True])
                        name, quad, weight = kernel_choice(tag, d)
                        items = [("model", "integral"), *gitems, ("eos", eos), ("transport", tr),
                                 ("energy", 0), ("form", "hamiltonian"), ("kernel", name),
                                 ("quadrature", quad), ("weight", weight),
                                 ("dealias", int(dealias)), ("noise", noise)]
                        extra = fluid_sets(eos, tr) + [
                            "model.energy=false", "fluid.conductivity=0",
                            "integral.form=\"hamiltonian\"", f"model.dealias={_toml(dealias)}",
                            f"kernel.r0={R0}", f"kernel.name={_toml(name)}",
                            f"kernel.quadrature={_toml(quad)}", f"kernel.weight={_toml(weight)}"]
                        if noise != "none":
                            extra += ["time.integrator=\"rk3-stochastic\"",
                                      "fluctuations.enabled=true",
                                      f"fluctuations.boltzmann={BOLTZMANN}",
                                      f"fluctuations.seed={NOISE_SEED}",
                                      "fluctuations.start=\"initial\""]
                        group = "deterministic" if noise == "none" else "fluctuating"
                        for backend in one(tag, d):
                            add(group, items, d, grid, backend, "integral", extra,
                                fused_twin=False)

    # the code kernels of every kernel.convention, through kernel.h (2D)
    gitems, grid = _grid_items(2, *GRIDS[2][0])
    for convention in CONVENTIONS[1:]:
        for entry in table(convention):
            if 2 not in entry.dims:
                continue
            code = entry.names[0]
            h = R0 / entry.factor
            for model in ("integral", "sph"):
                tag = f"{convention}|{code}|{model}"
                items = [("model", model), *gitems, ("eos", "linear"), ("transport", "zero"),
                         ("energy", 0), ("kernel", f"{convention}:{code}"), ("noise", "none")]
                extra = fluid_sets("linear", "zero") + [
                    "model.energy=false", f"kernel.convention={_toml(convention)}",
                    f"kernel.name={_toml(code)}", f"kernel.h={h!r}"]
                for backend in one(tag, d):
                    add("conventions", items, 2, grid, backend, model, extra,
                        fused_twin=model == "integral")

    # 2 threads on grids where the fused kernels run parallel
    for gname, shape, length in PARALLEL_GRIDS:
        d = len(shape)
        gitems, grid = _grid_items(d, gname, shape, length)
        for model in ("integral", "navier-stokes"):
            for energy in (True, False):
                for noise in ("none", "interpolant"):
                    items = [("model", model), *gitems, ("eos", "ideal"), ("transport", "const"),
                             ("energy", int(energy)), ("noise", noise), ("threads", 2)]
                    extra = fluid_sets("ideal", "const") + [
                        f"model.energy={_toml(energy)}", f"kernel.r0={R0 / 4}",
                        "kernel.name=\"gaussian\""]
                    if noise != "none":
                        extra += ["time.integrator=\"rk3-stochastic\"", "fluctuations.enabled=true",
                                  f"fluctuations.boltzmann={BOLTZMANN}",
                                  f"fluctuations.seed={NOISE_SEED}",
                                  "fluctuations.start=\"initial\""]
                    for backend in ("pyfftw", "scipy"):
                        if backend in backends:
                            add("parallel", items, d, grid, backend, model, extra, threads=2)
    return specs


# ---- building and evaluating -----------------------------------------------------------------

class Skip(Exception):
    """A configuration that is not one: refused by the case, or a twin of a model that is not
    fused."""


def _numpy_twin(run):
    """The run's model and noise rebuilt with ``fused=False`` on the same interpolant and
    transforms (the numpy path), or None where neither is fused."""
    from inthydro.cases.build import EOS as CASE_EOS
    from inthydro.fluid.transport import transport_from_case
    from inthydro.fluctuations.noise import RandomFluxes
    from inthydro.fluctuations.pairs import PairFluxes
    from inthydro.fluctuations.stream import generator
    from inthydro.integrators.equation import Equation

    model, noise = run.model, run.simulation.noise
    fluxes_fused = noise is not None and getattr(noise.fluxes, "fused", False)
    if not (model.fused or fluxes_fused):
        return None
    fc = run.case["fluid"]
    eos, tr = CASE_EOS[fc["eos"]](fc), transport_from_case(fc)
    T0 = model.state.temperature
    # the model's own class (wherever a refactor puts it), as cases.build calls it
    if getattr(model, "interp", None) is not None:   # on the run's interpolant (any tree)
        twin = type(model)(model.interp, eos, tr, isothermal=T0, fused=False)
    else:                               # the reference: on the run's grid and transforms
        twin = type(model)(model.grid, eos, tr, transforms=model.transforms,
                           dealias=model.dealias, isothermal=T0, fused=False)
    twin_noise = None
    if noise is not None:
        kB = noise.fluxes.boltzmann
        fluxes = (PairFluxes(twin, kB) if isinstance(noise.fluxes, PairFluxes)
                  else RandomFluxes(twin, kB, fused=False))
        rng = generator(run.case["fluctuations"]["seed"])
        twin_noise = Equation(twin.rhs, fluxes, rng)
    return twin, twin_noise


def _smooth(rng, shape, modes=3):
    """A smooth periodic field of max |.| = 1: a few random low Fourier modes."""
    import numpy as np
    phase = [TWO_PI * i / n for i, n in zip(np.indices(shape), shape)]
    out = np.zeros(shape)
    for _ in range(modes):
        m = rng.integers(-2, 3, size=len(shape))
        if not m.any():
            m[0] = 1
        out += rng.uniform(0.5, 1.0) * np.cos(sum(k * p for k, p in zip(m, phase))
                                              + rng.uniform(0, TWO_PI))
    return out / np.abs(out).max()


def perturbed_state(model, y0, seed):
    """``y0`` with a smooth perturbation of ρ (×(1 + 5% s)), v (+0.1 s) and T (×(1 + 5% s)) and,
    for the SPH continuity density, of ρ_SPH apart from σ; on the model's modes."""
    import numpy as np
    rng = np.random.default_rng(seed)
    shape, d = model.grid.shape, model.ndim
    rho, v, T = model.primitives(y0)
    rho = rho * (1 + DRHO * _smooth(rng, shape))
    v = v + DV * np.stack([_smooth(rng, shape) for _ in range(d)])
    T = T * (1 + DT_REL * _smooth(rng, shape))
    y = model.conserved(rho, v, T)
    if getattr(model.state, "continuity", False):
        y[d + 1] *= 1 + DRHO * _smooth(rng, shape)
    y = model.project(y)
    bad = model.bad_state(y)
    if bad is not None:
        raise Skip(f"perturbed state is not physical: {bad}")
    return y


def _counted(transforms, call):
    """``call()`` and the single-field transforms it made: ``(result, [forward, inverse])``."""
    before = dict(transforms.counts)
    result = call()
    return result, [transforms.counts["forward"] - before["forward"],
                    transforms.counts["inverse"] - before["inverse"]]


def _same(a, b):
    """Whether ``a`` and ``b`` are the same to the bit."""
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def evaluate(spec):
    """``(key, arrays, info)`` of one configuration; :class:`Skip` where it is none."""
    import numpy as np
    from inthydro import cases
    from inthydro.integrators.equation import takes_out
    from inthydro.tableaus import STOCHASTIC_STAGES

    os.environ["INTHYDRO_THREADS"] = str(spec.threads)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            case, _ = cases.load(CASES / spec.case, spec.overrides)
            run = cases.build(case)
    except ValueError as exc:
        raise Skip(str(exc)) from None
    finally:
        os.environ["INTHYDRO_THREADS"] = "1"
    model, noise = run.model, run.simulation.noise
    if spec.twin:
        twin = _numpy_twin(run)
        if twin is None:
            raise Skip("not fused: the build is the numpy path already")
        model, noise = twin
        rhs_fused = flux_fused = False
    else:
        rhs_fused = bool(model.fused)
        flux_fused = bool(noise is not None and getattr(noise.fluxes, "fused", False))
    label = list(spec.label)
    label.append(("path", "fused" if rhs_fused else "numpy"))
    if noise is not None:
        label.append(("fluxes", "fused" if flux_fused else "numpy"))
    key = " ".join(f"{k}={v}" for k, v in label)
    # the equation the integrator steps (Scheme.equation), for the (twin) model
    scheme = run.simulation.scheme
    equation = scheme.equation(model, noise)
    seed = zlib.crc32(f"{SEED}|{spec.d}|{dict(spec.label)['grid']}".encode())
    y = perturbed_state(model, run.state, seed)
    F = model.transforms
    arrays, fft, findings = {}, {}, []

    def twice(kind, call):
        first, fft[kind] = _counted(F, call)
        second = call()
        if not _same(first, second):
            findings.append(f"{kind}: a second evaluation differs by "
                            f"{_relative(second, first):.3g}")
        arrays[kind] = np.array(first, copy=True)

    if noise is None:
        rhs = equation
        twice("rhs", lambda: np.array(rhs(y), copy=True))
        if takes_out(rhs):
            buf = np.full(y.shape, np.nan)
            got = rhs(y, out=buf)
            if not _same(got, arrays["rhs"]):
                findings.append(f"rhs(y, out=) differs from rhs(y) by "
                                f"{_relative(got, arrays['rhs']):.3g}")
    else:
        rng_state = equation.rng.bit_generator.state

        def samples():
            equation.rng.bit_generator.state = rng_state
            return [np.array(equation.sample(), copy=True) for _ in range(2)]

        weights = STOCHASTIC_STAGES["rk3-stochastic"][0][2]
        twice("rhs", lambda: np.array(equation.drift(y), copy=True))
        twice("noise", lambda: np.array(equation.noise(y, samples()[0]), copy=True))
        twice("increment", lambda: np.array(equation.increment(
            y, samples(), NOISE_DT, weights=weights, out=np.full(y.shape, np.nan)), copy=True))
        again = np.array(equation.drift(y), copy=True)
        if not _same(again, arrays["rhs"]):
            findings.append("rhs after the fluctuating evaluations differs by "
                            f"{_relative(again, arrays['rhs']):.3g}")
    stated = None
    if hasattr(model, "fft_count"):
        stated = {"deterministic": model.fft_count()}
        if noise is not None and "random" in inspect.signature(model.fft_count).parameters:
            stated["random"] = model.fft_count(random=True)
        if stated["deterministic"] != dict(zip(("forward", "inverse"), fft["rhs"])):
            findings.append(f"fft_count() {stated['deterministic']} but the rhs made {fft['rhs']}")
    info = {"group": spec.group, "case": spec.case, "set": spec.overrides,
            "threads": spec.threads, "twin": spec.twin, "fft": fft, "fft_count": stated,
            "findings": findings, "warnings": len(caught),
            "labels": dict(label), "evaluations": sorted(arrays)}
    return key, arrays, info


def _relative(new, old):
    """max|new − old| / max|old| (0 for two arrays of zeros; inf for shapes that differ)."""
    import numpy as np
    new, old = np.asarray(new), np.asarray(old)
    if new.shape != old.shape:
        return math.inf
    with np.errstate(invalid="ignore"):
        diff = np.abs(new - old)
    diff[np.isnan(new) & np.isnan(old)] = 0.0
    top, scale = float(np.max(diff, initial=0.0)), float(np.max(np.abs(old), initial=0.0))
    if math.isnan(top):
        return math.inf
    if scale == 0.0:
        return 0.0 if top == 0.0 else math.inf
    return top / scale


def run_all(only=None, quiet=False):
    """Evaluate every configuration: ``(results, skipped, seconds)``, results by key."""
    from inthydro.fft import _REGISTRY, registered_backends

    backends = [b for b in registered_backends() if _REGISTRY[b][1].available()]
    specs = enumerate_specs(backends)
    if only:
        specs = [s for s in specs if only in s.text()]
    results, skipped = {}, collections.Counter()
    reasons = collections.defaultdict(list)
    start = time.perf_counter()
    for n, spec in enumerate(specs):
        try:
            key, arrays, info = evaluate(spec)
        except Skip as exc:
            if not spec.twin:
                skipped[spec.group] += 1
                reasons[str(exc).split(":")[0]].append(spec.text())
            continue
        if key in results:
            raise RuntimeError(f"two configurations have the key {key!r}")
        results[key] = (arrays, info)
        if not quiet and (n + 1) % 500 == 0:
            print(f"  {n + 1}/{len(specs)} specs, {len(results)} configurations, "
                  f"{time.perf_counter() - start:.0f} s", file=sys.stderr, flush=True)
    seconds = time.perf_counter() - start
    if not quiet:
        print(f"skipped {sum(skipped.values())} combinations the case or the build refuses "
              "(not counted)" + "".join(f", {g} {c}" for g, c in sorted(skipped.items())))
        for reason, texts in sorted(reasons.items(), key=lambda kv: -len(kv[1])):
            print(f"  {len(texts):4d} x {reason}  (e.g. {texts[0]})")
    return results, seconds


def breakdown(results):
    """Counts of the configurations by model, d, backend, path and noise."""
    rows = []
    for field in ("model", "d", "backend", "path", "noise", "fluxes", "eos", "transport",
                  "energy", "dealias"):
        counts = collections.Counter(str(info["labels"].get(field, "-"))
                                     for _, info in results.values())
        rows.append(f"  {field:10s} " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    groups = collections.Counter(info["group"] for _, info in results.values())
    rows.append("  group      " + ", ".join(f"{k} {v}" for k, v in sorted(groups.items())))
    return "\n".join(rows)


def report_findings(results):
    found = [(key, f) for key, (_, info) in results.items() for f in info["findings"]]
    if found:
        print(f"\n{len(found)} findings (an evaluation not repeatable, or an FFT count not the "
              "stated one):")
        for key, f in found[:40]:
            print(f"  {key}: {f}")
        if len(found) > 40:
            print(f"  ... and {len(found) - 40} more")
    return found


# ---- the record ------------------------------------------------------------------------------

SEP = " :: "


def write(path, results, settings, seconds):
    import numpy as np
    meta = {"settings": settings, "seconds": seconds,
            "configs": {key: info for key, (_, info) in results.items()}}
    arrays = {f"{key}{SEP}{kind}": a for key, (got, _) in results.items()
              for kind, a in got.items()}
    np.savez_compressed(path, __meta__=np.array(json.dumps(meta)), **arrays)


def read(path):
    import numpy as np
    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(str(z["__meta__"][()]))
        arrays = collections.defaultdict(dict)
        for name in z.files:
            if name != "__meta__":
                key, kind = name.rsplit(SEP, 1)
                arrays[key][kind] = z[name]
    return meta, arrays


def compare(path, results, settings, only=None):
    """Print the comparison table; True when every configuration is within the tolerance, with
    its FFT counts, and none is missing or new."""
    meta, old = read(path)
    if only:
        old = {k: v for k, v in old.items() if only in k.split(" path=")[0]}
    if meta["settings"] != settings:
        print(f"note: recorded under {meta['settings']}, compared under {settings}")
    missing = sorted(set(old) - set(results))
    new = sorted(set(results) - set(old))
    common = sorted(set(old) & set(results))
    identical, within, worst, worst_key = 0, 0, 0.0, None
    exceeding, fft_diffs = [], []
    for key in common:
        got, info = results[key]
        was = old[key]
        rels = {kind: _relative(got.get(kind, []), was[kind]) for kind in was}
        rels.update({kind: math.inf for kind in got if kind not in was})
        rel = max(rels.values(), default=0.0)
        if set(got) == set(was) and all(_same(got[kind], was[kind]) for kind in was):
            identical += 1
        if rel <= TOLERANCE:
            within += 1
        else:
            exceeding.append((rel, key, {k: r for k, r in rels.items() if r > TOLERANCE}))
        if rel > worst or worst_key is None:
            worst, worst_key = rel, key
        was_info = meta["configs"][key]
        if was_info["fft"] != info["fft"] or was_info["fft_count"] != info["fft_count"]:
            fft_diffs.append((key, was_info["fft"], info["fft"], was_info["fft_count"],
                              info["fft_count"]))
    print(f"\n{'configurations recorded':32s} {len(old)}")
    print(f"{'configurations evaluated':32s} {len(results)}")
    print(f"{'compared':32s} {len(common)}")
    print(f"{'bit-identical':32s} {identical}")
    print(f"{'within ' + format(TOLERANCE, 'g') + ' (relative)':32s} {within}")
    print(f"{'exceeding':32s} {len(exceeding)}")
    print(f"{'max |new-old|/max|old|':32s} {worst:.3g}  ({worst_key})")
    print(f"{'FFT-count differences':32s} {len(fft_diffs)}")
    print(f"{'missing (recorded, not built)':32s} {len(missing)}")
    print(f"{'new (built, not recorded)':32s} {len(new)}")
    if exceeding:
        print("\nexceeding the tolerance (largest first):")
        for rel, key, kinds in sorted(exceeding, reverse=True)[:40]:
            print(f"  {rel:.3g}  {key}  " + ", ".join(f"{k} {r:.3g}" for k, r in kinds.items()))
        if len(exceeding) > 40:
            print(f"  ... and {len(exceeding) - 40} more")
    if fft_diffs:
        print("\nFFT counts (measured [forward, inverse] per evaluation; stated by fft_count()):")
        for key, a, b, sa, sb in fft_diffs[:40]:
            print(f"  {key}\n    was {a} {sa}\n    now {b} {sb}")
    for title, keys in (("missing", missing), ("new", new)):
        if keys:
            print(f"\n{title}:")
            for key in keys[:60]:
                print(f"  {key}")
            if len(keys) > 60:
                print(f"  ... and {len(keys) - 60} more")
    return not (exceeding or fft_diffs or missing or new)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    what = parser.add_mutually_exclusive_group(required=True)
    what.add_argument("--write", metavar="FILE.npz", help="evaluate and record")
    what.add_argument("--compare", metavar="FILE.npz", help="evaluate and compare to a record")
    what.add_argument("--count", action="store_true", help="evaluate, print the breakdown only")
    parser.add_argument("--only", metavar="TEXT",
                        help="only the configurations whose label (the key before its path=) "
                             "contains TEXT, e.g. 'model=sph d=2'")
    parser.add_argument("--fftw-effort", default="FFTW_ESTIMATE",
                        help="FFTW's planning effort (default FFTW_ESTIMATE: repeatable plans)")
    args = parser.parse_args(argv)
    settings = _settings(args.fftw_effort)
    import numpy as np
    try:
        import numba
        settings.update(numba=numba.__version__)
    except ImportError:
        settings.update(numba=None)
    settings.update(numpy=np.__version__)
    results, seconds = run_all(args.only)
    print(f"\n{len(results)} configurations in {seconds:.1f} s")
    print(breakdown(results))
    report_findings(results)
    if args.write:
        write(args.write, results, settings, seconds)
        print(f"\nwrote {args.write}")
        return 0
    if args.compare:
        return 0 if compare(args.compare, results, settings, args.only) else 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
