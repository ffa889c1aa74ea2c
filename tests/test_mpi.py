"""Distributed runs (``mpirun -n 2``, mpi4py-fft) against the serial code: the same files to
1e-13 of the flow's scale in 2D and 3D, both quadratures and both models, slab and an axis-1
decomposition, restarts from one rank count onto the other, rank 0 alone printing, and what is
not distributed refused.

Every distributed run goes through ``mpirun`` in a subprocess; the serial runs are in-process.
Skipped when mpirun or mpi4py-fft is missing, except under ``CI=true``, where that fails."""
import importlib.util
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import netCDF4
import numpy as np
import pytest

import inthydro
import inthydro.cases
from inthydro.cli import main
from inthydro.fft import backends
from inthydro.models import fused
from inthydro.parallel import Layout, _process_grid

from test_cases import CASES

HERE = Path(__file__).parent
MPIRUN = shutil.which("mpirun")
MISSING = [what for what, ok in (("mpirun", MPIRUN is not None),
                                 ("mpi4py_fft", importlib.util.find_spec("mpi4py_fft") is not None))
           if not ok]
if MISSING and os.environ.get("CI") == "true":
    raise RuntimeError(f"CI=true: tests/test_mpi.py needs {', '.join(MISSING)} (.ci/run installs them)")
needs_mpi = pytest.mark.skipif(bool(MISSING), reason=f"{', '.join(MISSING)} not installed")

TG2 = str(CASES / "taylor_green_2d.toml")
TG3 = str(CASES / "taylor_green_3d.toml")
SHORT = ["time.t_end=0.2", "output.every=0.1", "output.diagnostics_every=2"]
#: (name, case, overrides, decomposition): small grids, odd and even axes, both quadratures
RUNS = [
    ("tg2_continuum", TG2, ["grid.shape=[16, 12]", "kernel.r0=0.4"], "slab"),
    ("tg2_lattice", TG2, ["grid.shape=[12, 15]", "kernel.r0=0.9", "kernel.quadrature='lattice'"],
     "slab"),
    ("tg2_reference", TG2, ["grid.shape=[16, 10]", "model.equations='navier-stokes'",
                            "model.dealias=true"], "slab"),
    ("tg3_continuum", TG3, ["grid.shape=[8, 6, 10]", "kernel.r0=0.6"], "slab"),
    ("tg3_lattice", TG3, ["grid.shape=[8, 8, 6]", "kernel.r0=1.2", "kernel.quadrature='lattice'"],
     "1x2"),
    ("tg3_reference", TG3, ["grid.shape=[8, 6, 6]", "model.equations='navier-stokes'"], "1x2"),
    # the exponential integrators: per-mode operators of each rank's spectral block
    ("tg2_etdrk4", TG2, ["grid.shape=[16, 12]", "kernel.r0=0.4", "time.integrator='etdrk4'",
                         "time.dt=0.02"], "slab"),
    ("tg3_if_rk4", TG3, ["grid.shape=[8, 6, 10]", "model.equations='navier-stokes'",
                         "time.integrator='if-rk4'", "time.dt=0.02"], "1x2"),
    # the SSP Runge-Kutta schemes, the embedded one's error norm over every rank
    ("tg2_ssp_rk3", TG2, ["grid.shape=[16, 12]", "kernel.r0=0.4", "time.integrator='ssp-rk3'"],
     "slab"),
    ("tg3_ssp_rk43", TG3, ["grid.shape=[8, 6, 10]", "model.equations='navier-stokes'",
                           "time.integrator='ssp-rk43'"], "1x2"),
    # η ∝ T^0.7: the numpy path (the others run the fused kernels on each rank's block)
    ("tg2_varying", TG2, ["grid.shape=[16, 12]", "kernel.r0=0.4", "fluid.temperature_exponent=0.7"],
     "slab"),
] + [
    # fluctuating: the same realization on any rank count (counter-based normals; the chunked
    # PCG64 streams cut to each rank's block), from an equilibrium start, the stochastic
    # Runge-Kutta scheme with the fused random fluxes, and the exact update
    (name, case, sets + ["fluctuations.enabled=true", "fluctuations.boltzmann=1e-4",
                         "fluctuations.seed=7"], dec) for name, case, sets, dec in [
        ("tg2_fluct", TG2, ["grid.shape=[16, 12]", "kernel.r0=0.4", "time.dt=0.01",
                            "time.integrator='rk3-stochastic'", "fluctuations.start='equilibrium'"],
         "slab"),
        ("tg3_fluct_pcg64", TG3, ["grid.shape=[8, 6, 10]", "model.equations='navier-stokes'",
                                  "time.dt=0.02", "time.integrator='rk3-stochastic'",
                                  "fluctuations.start='equilibrium'",
                                  "fluctuations.generator='pcg64'"], "1x2"),
        # the paper's pair noise: its pairs' fields from the neighbouring blocks, the flux of
        # a pair whose first cell is the neighbour's from there
        ("tg2_pair", TG2, ["grid.shape=[24, 24]", "kernel.name='gaussian'", "kernel.r0=0.3",
                           "kernel.quadrature='lattice'", "time.dt=0.005",
                           "fluctuations.noise='pair'", "time.integrator='rk3-stochastic'"],
         "slab"),
        ("tg2_euler_maruyama", TG2, ["grid.shape=[16, 12]", "kernel.r0=0.4", "time.dt=0.002",
                                     "time.integrator='euler-maruyama'"], "slab"),
        ("tg2_ou", TG2, ["grid.shape=[16, 12]", "kernel.r0=0.4", "time.dt=0.05",
                         "time.integrator='ornstein-uhlenbeck'"], "slab"),
        ("tg2_ou_pcg64", TG2, ["grid.shape=[12, 10]", "model.equations='navier-stokes'",
                               "time.dt=0.05", "time.integrator='ornstein-uhlenbeck'",
                               "fluctuations.generator='pcg64'"], "slab"),
        # the Hamiltonian form: its momentum projection sums over the ranks
        ("tg2_hamiltonian", TG2, ["grid.shape=[16, 12]", "kernel.r0=0.4", "time.dt=0.01",
                                  "model.energy=false", "fluid.conductivity=0",
                                  "integral.form='hamiltonian'", "time.integrator='rk3-stochastic'",
                                  "fluctuations.start='equilibrium'"], "slab")]
]
SW1 = str(CASES / "sound_wave_1d.toml")
RUNS += [
    # 1D grids: blocks of the line, the transforms gathering it (every model and integrator
    # kind: the fused kernels, the exponential integrators, fluctuations, a pair sum's halo),
    # a sound wave of δρ/ρ0 = 0.2 (nonlinear)
    ("sw1_integral", SW1, ["initial.amplitude=0.2", "grid.shape=[48]"], "slab"),
    ("sw1_ns_etdrk4", SW1, ["initial.amplitude=0.2", "grid.shape=[40]",
                            "model.equations='navier-stokes'", "time.integrator='etdrk4'"],
     "slab"),
    ("sw1_fluct", SW1, ["initial.amplitude=0.2", "grid.shape=[32]",
                        "fluctuations.enabled=true", "fluctuations.boltzmann=1e-4",
                        "fluctuations.seed=7", "time.dt=0.01", "time.integrator='rk3-stochastic'",
                        "fluctuations.start='equilibrium'"], "slab"),
    ("sw1_sph", SW1, ["initial.amplitude=0.2", "grid.shape=[40]", "model.equations='sph'",
                      "model.energy=false", "fluid.conductivity=0.0", "fluid.viscosity=0.0",
                      "sph.viscosity='monaghan'"], "slab"),
]
WCSPH = str(CASES / "taylor_green_wcsph_2d.toml")
RUNS += [
    # the SPH forms' limits: spectral products, and Monaghan's pair sum over each rank's block
    # with the halo of the kernel's reach from its neighbours (slab, 1x2 and 2x1 in 3D)
    ("sph_monaghan", WCSPH, ["grid.shape=[24, 20]", "model.equations='sph'",
                             "sph.viscosity='monaghan'",
                             "sph.viscosity_alpha=0.5", "fluid.viscosity=0.0"], "slab"),
    ("sph_summation", WCSPH, ["grid.shape=[20, 16]", "model.equations='sph'",
                              "sph.pressure='sum-over-product'",
                              "sph.density='summation'", "sph.viscosity='morris'"], "slab"),
    # GTVF: its laminar pair sum with the halo, and its density correction at every 0.002
    ("sph_gtvf", WCSPH, ["grid.shape=[24, 20]", "kernel.h=0.0625", "model.equations='sph'",
                         "sph.density='gtvf'", "sph.viscosity='laminar'",
                         "sph.background_pressure=100.0", "sph.shift_time=0.001",
                         "sph.density_correction=0.002"], "slab"),
    ("sph3_monaghan", TG3, ["grid.shape=[12, 12, 8]", "model.equations='sph'",
                            "model.energy=false", "kernel.r0=0.5", "sph.viscosity='monaghan'",
                            "fluid.viscosity=0.0", "fluid.conductivity=0.0"], "1x2"),
]
#: runs of :data:`RUNS` also made on 4 ranks (3D: a 2x2 process grid)
RUNS_4 = {"tg2_fluct": "slab", "tg2_pair": "slab", "sw1_fluct": "slab",
          "tg3_fluct_pcg64": "pencil", "tg3_continuum": "pencil",
          "sph_monaghan": "slab", "sph3_monaghan": "pencil"}

#: (model, grid) of tests/mpi_transforms.py's tendencies
RUNS_MODELS = (("integral", [8, 6, 10]), ("navier-stokes", [8, 10, 6]))


def _mpirun(args, tmp_path, n=2, check=True, env=None):
    """``mpirun -n n`` of this Python with ``args``, in ``tmp_path`` (``env``: more variables):
    the CompletedProcess."""
    env = dict(os.environ, INTHYDRO_THREADS="1", HDF5_USE_FILE_LOCKING="FALSE",
               PYTHONPATH=os.pathsep.join([str(Path(inthydro.__file__).parents[1]),
                                           os.environ.get("PYTHONPATH", "")]), **(env or {}))
    root = ["--allow-run-as-root"] if hasattr(os, "geteuid") and os.geteuid() == 0 else []
    cmd = [MPIRUN, *root, "--oversubscribe", "-n", str(n), sys.executable, *args]
    done = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    if check and done.returncode:
        raise AssertionError(f"{' '.join(cmd)} exited {done.returncode}:\n{done.stderr[-3000:]}")
    return done


def _sets(overrides):
    return [x for item in overrides for x in ("--set", item)]


def _serial(case, overrides, out, restart=None):
    args = ["run", case, "--quiet", "--out", str(out), *_sets(overrides)]
    assert main(args + (["--restart", str(restart)] if restart else [])) == 0


def _assert_same_file(a_path, b_path, frames=slice(None)):
    """Two runs' files: the same variables, dimensions and steps, every field and diagnostic
    to 1e-13 of its scale — measured at most 4.3e-16 (fields) and 3.6e-16 (diagnostics).  The
    scale of a velocity component is the flow's, the largest |v_a| over all components (vz of
    the 3D Taylor–Green vortex is 1e-3 of the others: 4e-15 of its own size, 6e-17 of the
    flow's), of a total momentum the mass times that (the totals are zero to round-off), of
    the rest (ρ, T, p, e and the other diagnostics, none near zero) its own largest value — of
    p at least ``c² max ρ`` with ``c² = ptp(p)/ptp(ρ)``, the factor by which a stiff equation
    of state carries ρ's round-off into p (100 in the SPH cases, whose |p| is 0.5)."""
    with netCDF4.Dataset(a_path) as a, netCDF4.Dataset(b_path) as b:
        assert list(a.variables) == list(b.variables)
        assert {k: len(v) for k, v in a.dimensions.items()} == \
            {k: len(v) for k, v in b.dimensions.items()} or frames != slice(None)
        for name in ("time", "step"):
            np.testing.assert_array_equal(a[name][frames], b[name][frames])
        velocity = [name for name in a.variables if name in ("vx", "vy", "vz")]
        assert len(velocity) == sum(axis in a.variables for axis in ("x", "y", "z")) >= 1
        flow = max(float(np.max(np.abs(a[name][frames]))) for name in velocity)
        # not near zero itself: 0.36–0.39 in the 2D and 3D runs, 0.2–0.26 in the 1D sound waves
        assert flow > 0.1
        for name in a.variables:
            var = a[name]
            if var.dimensions[:1] != ("time",) or name in ("time", "step"):
                continue
            if var.dtype is str:            # the random stream's state: the same text
                assert list(var[frames]) == list(b[name][frames]), name
                continue
            x, y = np.asarray(var[frames]), np.asarray(b[name][frames])
            assert x.shape == y.shape, name
            scale = flow if name in velocity else np.max(np.abs(x))
            if name == "p" and np.ptp(a["rho"][frames]) > 0:      # p = P(ρ) carries ρ's error
                rho = np.asarray(a["rho"][frames])
                scale = max(scale, np.ptp(x) / np.ptp(rho) * np.max(np.abs(rho)))
            assert np.max(np.abs(x - y)) <= 1e-13 * scale, name
        if frames == slice(None):
            mass = float(np.max(np.abs(a["mass"][:])))
            for name in a.variables:
                if a[name].dimensions == ("diagnostics_time",):
                    x, y = np.asarray(a[name][:]), np.asarray(b[name][:])
                    scale = mass * flow if name.startswith("momentum_") else np.max(np.abs(x))
                    assert np.max(np.abs(x - y)) <= 1e-13 * scale, name


def test_a_serial_run_never_imports_mpi(tmp_path):
    """The serial layout is the whole grid, its collectives the identity, and a serial run
    (also one rank under mpirun) does not start MPI."""
    code = ("import sys; from inthydro.cases import build, load; "
            f"run = build(load({TG2!r}, ['grid.shape=[8, 6]'])[0]); L = run.grid.layout; "
            "print(L.size, L.local_shape, L.local_spectral_shape, run.model.transforms.name, "
            "'mpi4py' in sys.modules)")
    env = dict(os.environ, PYTHONPATH=str(Path(inthydro.__file__).parents[1]))
    for name in ("OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "MV2_COMM_WORLD_SIZE"):
        env.pop(name, None)
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          check=True)
    assert done.stdout.split() == ["1", "(8,", "6)", "(8,", "4)", backends()[0], "False"], \
        done.stdout
    layout = Layout((8, 6))
    a = np.arange(48.0).reshape(8, 6)
    assert layout.gather(a) is a and layout.sum(3.0) == 3.0 and layout.first(None) is None
    assert layout.first(((0,), "rho = -1", (2, 3))) == ("rho = -1", (2, 3))


@needs_mpi
def test_the_mpi4py_fft_backend_named_in_a_serial_run():
    """``model.backend = "mpi4py-fft"`` on one process (a PFFT of its own): the tendency of the
    serial backends to 1e-13 of its largest component (measured 8.7e-15 and 1.1e-14: the
    tendency of the near-steady vortex is a small difference of larger terms), both
    quadratures, 3D."""
    code = ("import numpy as np; from inthydro.cases import build, load\n"
            "for q in ('continuum', 'lattice'):\n"
            f"    sets = ['grid.shape=[6, 8, 5]', 'kernel.r0=1.2', 'kernel.quadrature=' + repr(q)]\n"
            f"    a, b = (build(load({TG3!r}, sets + ['model.backend=' + repr(n)])[0])\n"
            "            for n in ('numpy', 'mpi4py-fft'))\n"
            "    assert b.model.transforms.name == 'mpi4py-fft'\n"
            "    ra, rb = a.model.rhs(a.state), b.model.rhs(a.state)\n"
            "    print(float(np.max(np.abs(ra - rb)) / np.max(np.abs(ra))))\n")
    env = dict(os.environ, PYTHONPATH=str(Path(inthydro.__file__).parents[1]))
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
    errors = [float(x) for x in done.stdout.split()]
    assert len(errors) == 2 and max(errors) <= 1e-13, errors


def test_decompositions_are_named_or_refused():
    assert _process_grid("slab", 3) == (-1,) and _process_grid("pencil", 3) == (-1, -1)
    assert _process_grid("1x2", 3) == (1, 2)
    for bad in ("cube", "2x2x2", "0x2"):
        with pytest.raises(ValueError, match=f"^INTHYDRO_DECOMPOSITION='{bad}': must be"):
            _process_grid(bad, 3)


@pytest.fixture(scope="module")
def distributed(tmp_path_factory):
    """Every distributed run of this module in one ``mpirun -n 2`` (its start-up is most of
    the time): the runs of :data:`RUNS`, two halves for the restarts, and a restart of a
    serial file; then the serial runs they are compared with."""
    tmp = tmp_path_factory.mktemp("mpi")
    jobs = [{"case": case, "set": SHORT + sets, "out": str(tmp / f"{name}_mpi.nc"),
             "decomposition": dec} for name, case, sets, dec in RUNS]
    name, case, sets, _ = RUNS[0]
    # restarts across rank counts: 2 ranks → 1 and 1 → 2, both to the end of a whole run
    half = SHORT + sets + ["time.t_end=0.1"]
    _serial(case, half, tmp / "half_serial.nc")
    jobs.append({"case": case, "set": half, "out": str(tmp / "half_mpi.nc")})
    jobs.append({"case": case, "set": SHORT + sets, "out": str(tmp / "rest_mpi.nc"),
                 "restart": str(tmp / "half_serial.nc")})
    (tmp / "jobs.json").write_text(json.dumps(jobs))
    _mpirun([str(HERE / "mpi_runs.py"), str(tmp / "jobs.json")], tmp)
    four = [{"case": case, "set": SHORT + sets, "out": str(tmp / f"{name}_mpi4.nc"),
             "decomposition": RUNS_4[name]} for name, case, sets, _ in RUNS if name in RUNS_4]
    (tmp / "jobs4.json").write_text(json.dumps(four))
    _mpirun([str(HERE / "mpi_runs.py"), str(tmp / "jobs4.json")], tmp, n=4)
    for name, case, sets, _ in RUNS:
        _serial(case, SHORT + sets, tmp / f"{name}_serial.nc")
    _serial(RUNS[0][1], SHORT + RUNS[0][2], tmp / "rest_serial.nc", restart=tmp / "half_mpi.nc")
    return tmp


@needs_mpi
@pytest.mark.parametrize("name", [run[0] for run in RUNS])
def test_two_ranks_write_the_serial_file(distributed, name):
    _assert_same_file(distributed / f"{name}_serial.nc", distributed / f"{name}_mpi.nc")


@needs_mpi
@pytest.mark.parametrize("name", list(RUNS_4))
def test_four_ranks_write_the_serial_file(distributed, name):
    """A fluctuating run on 4 ranks (in 3D a 2x2 process grid, pencils) is the serial run
    too: the same realization, the same frames to 1e-13 of each field's scale."""
    _assert_same_file(distributed / f"{name}_serial.nc", distributed / f"{name}_mpi4.nc")


@needs_mpi
def test_restart_onto_another_rank_count(distributed):
    """A serial file continued on 2 ranks, and a 2-rank file continued serially, end where the
    uninterrupted serial run does (their files start at the restart frame, t = 0.1)."""
    whole = distributed / "tg2_continuum_serial.nc"
    for continued in ("rest_mpi.nc", "rest_serial.nc"):
        with netCDF4.Dataset(distributed / continued) as c:
            assert list(c["time"][:]) == [0.1, 0.2]
        _assert_same_file(whole, distributed / continued, frames=slice(-1, None))
    _assert_same_file(distributed / "half_serial.nc", distributed / "half_mpi.nc")


@needs_mpi
def test_only_rank_0_prints_and_unsupported_runs_are_refused(tmp_path):
    case = ["run", TG2, *_sets(["grid.shape=[8, 8]", "time.t_end=0.05", "kernel.r0=0.5",
                                "kernel.quadrature='lattice'"])]
    done = _mpirun(["-m", "inthydro.cli", *case, "--out", "a.nc"], tmp_path)
    assert done.stdout.count(" step, written to a.nc") + done.stdout.count(" steps, written to a.nc") \
        == 1, done.stdout
    # one warning (the lattice's r0 check, r0 < dx), one progress line per frame: rank 0's
    assert done.stderr.count("inthydro: warning: kernel.r0=0.5") == 1, done.stderr
    assert done.stderr.count("frame written: t = 0.05/0.05") == 1, done.stderr
    # the pair noise takes its pairs' reach from the neighbouring blocks: refused where a block
    # is narrower (the exponential kernel's pairs reach 13 points, a block has 4), before
    # anything runs
    bad = _mpirun(["-m", "inthydro.cli", *case, "--out", "b.nc", *_sets([
        "fluctuations.enabled=true", "fluctuations.boltzmann=1e-6", "fluctuations.noise='pair'",
        "time.integrator='euler-maruyama'"])], tmp_path, check=False)
    assert bad.returncode == 2
    lines = [line for line in bad.stderr.splitlines() if line.startswith("inthydro: error:")]
    assert lines == ["inthydro: error: fluctuations.noise='pair': a reach of 13 points along "
                     "axis 0 is more than the smallest block (4 points) on 2 ranks; use fewer "
                     "ranks or another decomposition"], bad.stderr
    assert not (tmp_path / "b.nc").exists()
    # a 1D grid is cut into blocks along its axis, not into pencils
    one = _mpirun(["-m", "inthydro.cli", "run", str(CASES / "sound_wave_1d.toml"), "--out",
                   "c.nc"], tmp_path, check=False,
                  env={"INTHYDRO_DECOMPOSITION": "1x2"})
    lines = [line for line in one.stderr.splitlines() if line.startswith("inthydro: error:")]
    assert one.returncode == 2 and lines == [
        "inthydro: error: INTHYDRO_DECOMPOSITION='1x2': a 1D grid is cut into blocks along its "
        "one axis (slab)"], one.stderr
    assert not (tmp_path / "c.nc").exists()
    # Monaghan's pair sum needs its reach from the neighbouring blocks: refused where a block
    # is narrower than that (on 4 ranks: a kernel within half the box reaches at most half a
    # block's worth past 2), before anything runs
    wide = _mpirun(["-m", "inthydro.cli", "run", WCSPH, "--out", "d.nc", *_sets([
        "grid.shape=[8, 24]", "model.equations='sph'", "sph.viscosity='monaghan'",
        "fluid.viscosity=0.0", "kernel.h=0.15"])], tmp_path, n=4, check=False)
    lines = [line for line in wide.stderr.splitlines() if line.startswith("inthydro: error:")]
    assert wide.returncode == 2 and lines == [
        "inthydro: error: sph.viscosity='monaghan': a reach of 3 points along axis 0 is more "
        "than the smallest block (2 points) on 4 ranks; use fewer ranks or another "
        "decomposition"], wide.stderr
    assert not (tmp_path / "d.nc").exists()


@needs_mpi
def test_the_file_commands_under_mpirun_are_rank_0s(tmp_path):
    """``structure`` and ``particles`` under ``mpirun -n 2``: rank 0 does the work alone (the
    particles' run its own process's), the other rank returns at once — one file, one line
    printed, the serial command's numbers (the same structure factors of a fluctuating run's
    file to 1e-12; the same particles)."""
    import xarray as xr
    fluct = next(sets for name, _, sets, _ in RUNS if name == "tg2_fluct")
    _serial(TG2, fluct + ["time.t_end=0.1", "output.every=0.02"], tmp_path / "f.nc")
    done = _mpirun(["-m", "inthydro.cli", "structure", "f.nc", "--out", "s_mpi.nc"], tmp_path)
    assert done.stdout.count("inthydro: ") == 1, done.stdout
    assert main(["structure", str(tmp_path / "f.nc"), "--out", str(tmp_path / "s_serial.nc"),
                 "--quiet"]) == 0
    with xr.open_dataset(tmp_path / "s_serial.nc") as a, xr.open_dataset(tmp_path / "s_mpi.nc") as b:
        names = [n for n in a.data_vars if n.startswith("S_")]
        assert names and set(names) <= set(b.data_vars)
        for name in names:
            np.testing.assert_allclose(b[name].values, a[name].values, rtol=1e-12, atol=0)
    sets = _sets(["grid.shape=[16, 12]", "kernel.r0=0.4"])
    done = _mpirun(["-m", "inthydro.cli", "particles", TG2, *sets, "--spacing", "0.7853981633974483",
                    "--format", "csv", "--out", "p_mpi.csv"], tmp_path)
    assert done.stdout.count("inthydro: ") == 1, done.stdout
    assert main(["particles", TG2, *sets, "--spacing", "0.7853981633974483", "--format", "csv", "--out",
                 str(tmp_path / "p_serial.csv")]) == 0
    assert (tmp_path / "p_mpi.csv").read_text() == (tmp_path / "p_serial.csv").read_text()


@needs_mpi
def test_a_study_on_several_ranks_is_the_serial_study(tmp_path):
    """``mpirun -n 2 inthydro converge``: the runs split between the ranks (each on one
    process, its results met in the study's cache), rank 0 writing the study and printing;
    the same errors and orders as the serial study (each run's own round-off: to 1e-12 of
    each error), the same cached runs; a refused case is one error line, no file."""
    import xarray as xr
    args = ["converge", TG2, "--r0", "0.5,0.4,0.3", "--n", "16", "--quiet",
            *_sets(["time.t_end=0.1", "output.every=0.1"])]
    assert main(args + ["--out", str(tmp_path / "serial.nc")]) == 0
    done = _mpirun(["-m", "inthydro.cli", *args, "--out", "mpi.nc"], tmp_path)
    # quiet: nothing of ours (colorama, which numba imports, resets the colours at exit on the
    # pseudo-terminal mpirun gives a rank's stdout)
    assert "inthydro" not in done.stdout and "error" not in done.stderr, done.stderr
    with xr.open_dataset(tmp_path / "serial.nc") as a, xr.open_dataset(tmp_path / "mpi.nc") as b:
        errors = [name for name in a.data_vars if name.startswith("error_")]
        assert errors and set(a.data_vars) == set(b.data_vars)
        for name in errors:
            np.testing.assert_allclose(b[name].values, a[name].values, rtol=1e-12, atol=0)
        assert float(b.run_time.min()) > 0
    assert len(list((tmp_path / "mpi.nc.runs").glob("*.npz"))) == 4      # 3 runs, 1 reference
    loud = _mpirun(["-m", "inthydro.cli", *[a for a in args if a != "--quiet"], "--out",
                    "loud.nc"], tmp_path)
    assert loud.stdout.count("inthydro: study written to loud.nc") == 1, loud.stdout
    assert "4 runs: 0 from" in loud.stderr and "(2 on each of 2 ranks, about)" in loud.stderr
    bad = _mpirun(["-m", "inthydro.cli", "converge", TG2, "--r0", "0.5,0.4", "--n", "16",
                   "--quiet", "--out", "bad.nc", *_sets(["time.t_end=0.1", "fluid.gamma=0.5"])],
                  tmp_path, check=False)
    lines = [line for line in bad.stderr.splitlines() if line.startswith("inthydro: error:")]
    assert bad.returncode != 0 and len(lines) == 1 and "fluid.gamma=0.5" in lines[0], bad.stderr
    assert not (tmp_path / "bad.nc").exists()


@pytest.fixture(scope="module")
def transforms(tmp_path_factory):
    """tests/mpi_transforms.py on 2 ranks (slab, 1x2, 2x1) and on 4 (pencil: a 2x2 process
    grid in 3D): its arrays and counts."""
    tmp = tmp_path_factory.mktemp("mpi_transforms")
    found = {}
    for n, decs in ((2, ["slab", "1x2", "2x1"]), (4, ["pencil"])):
        _mpirun([str(HERE / "mpi_transforms.py"), str(tmp / f"r{n}.npz"), *decs], tmp, n=n)
        found.update(json.loads((tmp / f"r{n}.json").read_text()))
        found.update(np.load(tmp / f"r{n}.npz"))
    return found


@needs_mpi
@pytest.mark.parametrize("key", ["slab_3d", "slab_2d", "1x2_3d", "2x1_3d", "pencil_3d",
                                 "pencil_2d"])
def test_batched_transforms_are_numpys_with_one_exchange_per_transpose(transforms, key):
    """A batch of 2x3 fields, transformed in one chunk, is numpy's rfftn of each field and comes
    back; the 6 fields cost one all-to-all per transpose, not one per field per transpose;
    a 2x2 process grid (pencil on 4 ranks, 3D) transposes twice, a slab once."""
    a, f = transforms[f"{key}_input"], transforms[f"{key}_forward"]
    ndim = int(key[-2])
    ref = np.fft.rfftn(a, axes=tuple(range(-ndim, 0)))
    assert np.max(np.abs(f - ref)) <= 1e-14 * np.max(np.abs(ref))
    assert np.max(np.abs(transforms[f"{key}_back"] - a)) <= 1e-14 * np.max(np.abs(a))
    info = transforms[key]
    assert info["transposes"] == (2 if key == "pencil_3d" else 1)
    assert info["chunk"] == 6                      # small blocks: the whole batch in one
    assert info["exchanges"] == 2 * info["transposes"]     # one forward, one inverse


@needs_mpi
@pytest.mark.parametrize("dec", ["slab", "1x2", "2x1", "pencil"])
@pytest.mark.parametrize("model", ["integral", "navier-stokes"])
def test_distributed_tendency_and_exchanges_per_step(transforms, dec, model):
    """Each model's tendency on the decomposition, its fused kernels run on each rank's block
    where numba is installed, is the serial one to 1e-13 of its largest
    component (measured 1.1e-14 integral, 2.0e-14 reference; pencil: 4 ranks, 2x2), and an RK4
    step costs one all-to-all per transpose for each of its batched transforms
    — the integral model's rhs makes 2 (a forward and an inverse batch), the reference's 4 —
    where field by field it took one per field transformed (the serial fft_count, 4 times)."""
    shape = dict(RUNS_MODELS)[model]
    run = inthydro.cases.build(inthydro.cases.load(TG3, [
        f"grid.shape={shape}", f"model.equations='{model}'", "kernel.r0=0.6"])[0])
    serial = run.model.rhs(run.state)
    rhs = transforms[f"{dec}_{model}_rhs"]
    assert np.max(np.abs(rhs - serial)) <= 1e-13 * np.max(np.abs(serial))
    info = transforms[f"{dec}_{model}"]
    assert info["fused"] == run.model.fused == fused.AVAILABLE  # each rank's block, fused
    count = run.model.fft_count()
    assert info["field_transforms"] == 4 * (count["forward"] + count["inverse"])
    batches = 2 if model == "integral" else 4
    assert info["exchanges"] == 4 * batches * info["transposes"]
    assert info["transposes"] == (2 if dec == "pencil" else 1)
    assert info["ranks"] == (4 if dec == "pencil" else 2)
