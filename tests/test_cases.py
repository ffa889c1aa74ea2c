"""Case files, ``inthydro run`` and its netCDF output."""
import importlib.metadata
import math
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import inthydro
from inthydro.cases import build, dumps, flatten, load, parse_set, resolve
from inthydro.cases.initial import INITIAL
from inthydro.diagnostics import names as diagnostic_names
from inthydro.cli import main
from inthydro.fluid import IdealGas, VanDerWaals
from inthydro.grid import Grid
from inthydro.models import linear
from inthydro.simulation import output_times

CASES = Path(__file__).resolve().parent.parent / "cases"
REQUIRED_CASES = ["sound_wave_1d", "shear_wave_2d", "taylor_green_2d", "taylor_green_3d",
                  "heat_pulse_2d", "vdw_sound_wave_1d", "kelvin_helmholtz_2d"]
SMALL = {1: "[16]", 2: "[16, 16]", 3: "[8, 8, 8]"}


def test_every_required_case_is_shipped():
    assert {p.stem for p in CASES.glob("*.toml")} >= set(REQUIRED_CASES)


@pytest.mark.parametrize("name", REQUIRED_CASES)
def test_each_case_runs_and_writes_what_xarray_reads(name, tmp_path, capsys):
    """Each shipped case at a reduced size: variables, time series, every resolved parameter as
    an attribute, frames at the output times."""
    path = CASES / f"{name}.toml"
    raw = tomllib.loads(path.read_text())
    d = len(raw["grid"]["shape"])
    t_end = 2 * raw["output"]["every"]
    out = tmp_path / "run.nc"
    sets = [f"grid.shape={SMALL[d]}", f"time.t_end={t_end!r}"]
    if d > 1 and raw["grid"].get("length", 1.0) == [1.0, 1.0]:
        sets.append("kernel.r0=0.1")  # keep r0 above a 16-cell spacing
    argv = ["run", str(path), "--out", str(out)] + [a for s in sets for a in ("--set", s)]
    assert main(argv) == 0
    assert f"written to {out}" in capsys.readouterr().out
    case, text = load(path, sets)
    build(case)   # fills the derived defaults, as the run did
    with xr.open_dataset(out) as ds:
        axes = ("x", "y", "z")[:d]
        assert set(ds.data_vars) == {"rho", "T", "p", "e", "step", "diagnostics_step",
                                     *(f"v{a}" for a in axes), *diagnostic_names(axes)}
        assert ds["rho"].dims == ("time",) + axes[::-1]       # CF order: x varies fastest
        assert list(ds.time.values) == output_times(t_end, raw["output"]["every"])
        for key, value in flatten(case).items():
            assert np.array_equal(np.atleast_1d(ds.attrs[key]), np.atleast_1d(value)), key
        assert tomllib.loads(ds.attrs["case"]) == case
        assert ds.attrs["case_file"] == text
        assert ds.attrs["inthydro_version"] == inthydro.__version__
        assert inthydro.__version__ == importlib.metadata.version("inthydro")
        assert ds.attrs["status"] == "completed"
        mass = ds["mass"].values
        assert np.all(np.abs(mass - mass[0]) <= 1e-12 * mass[0])
        assert np.all(ds["rho"].values > 0) and np.all(ds["T"].values > 0)


def test_series_are_box_integrals_and_conserved(tmp_path):
    out = tmp_path / "tg.nc"
    assert main(["run", str(CASES / "taylor_green_2d.toml"), "--out", str(out),
                 "--set", "grid.shape=[24, 24]", "--set", "time.t_end=0.5"]) == 0
    with xr.open_dataset(out) as ds:
        cell = (2 * math.pi / 24) ** 2
        first = {name: ds[name].isel(time=0) for name in ("rho", "vx", "e")}
        assert float(ds["mass"][0]) == pytest.approx(float(first["rho"].sum()) * cell, rel=1e-14)
        assert float(ds["momentum_x"][0]) == pytest.approx(
            float((first["rho"] * first["vx"]).sum()) * cell, abs=1e-13)
        assert float(ds["energy"][0]) == pytest.approx(float(first["e"].sum()) * cell, rel=1e-14)
        for name in ("mass", "energy"):
            series = ds[name].values
            assert np.all(np.abs(series - series[0]) <= 1e-12 * abs(series[0]))
        ke = 0.5 * (ds["rho"] * (ds["vx"] ** 2 + ds["vy"] ** 2)).sum(("x", "y"))
        assert ke[-1] < 0.99 * ke[0]   # viscous: the vortex decays


@pytest.mark.parametrize("item,value", [("grid.shape=[8, 8]", [8, 8]), ("kernel.name=gaussian", "gaussian"),
                                        ("model.dealias=true", True), ("initial.amplitude=1e-3", 1e-3),
                                        ('kernel.name="exponential"', "exponential"),
                                        ("time.t_end = 2", 2)])
def test_set_values_are_read_as_toml_else_as_strings(item, value):
    section, key, got = parse_set(item)
    assert (section, key) == tuple(item.split("=")[0].strip().split(".")) and got == value
    assert type(got) is type(value)


def test_dt_override_replaces_the_files_cfl_and_both_in_one_place_is_an_error():
    raw = {"grid": {"shape": [8]}, "kernel": {"r0": 0.5}, "initial": {"type": "uniform"},
           "time": {"t_end": 1.0, "cfl": 0.3}}
    assert resolve(raw, [("time", "dt", 0.01)])["time"] == {"t_end": 1.0, "dt": 0.01, "integrator": "rk4"}
    both = resolve(raw, [("time", "dt", 0.01), ("time", "cfl", 0.2)])
    with pytest.raises(ValueError, match=r"^time.dt=0.01, time.cfl=0.2: give one"):
        build(both)


def test_an_empty_times_override_clears_the_files_listed_times():
    """``--set output.times=[]``: no listed times, as if the file gave none, so that its
    ``every`` (or every's default, t_end) applies; in a file, ``times = []`` is refused."""
    raw = {"grid": {"shape": [8]}, "kernel": {"r0": 0.5}, "initial": {"type": "uniform"},
           "time": {"t_end": 1.0, "dt": 0.5}, "output": {"times": [0.25, 0.5]}}
    cleared = resolve(raw, [parse_set("output.times=[]")])
    assert "times" not in cleared["output"] and "every" not in cleared["output"]
    assert list(build(cleared).times) == [0.0, 1.0]                   # every = t_end
    for sets in (["output.times=[]", "output.every=0.25"],
                 ["output.every=0.25", "output.times=[]"]):
        out = resolve(raw, [parse_set(s) for s in sets])["output"]
        assert "times" not in out and out["every"] == 0.25, sets
    both = dict(raw, output={"every": 0.25, "times": [0.5]})          # not a valid file, but
    assert resolve(both, [("output", "times", [])])["output"]["every"] == 0.25   # its every kept
    with pytest.raises(ValueError, match=r"^output.times=\[\]: must be increasing times >= 0 "
                                         r"\(omit the key for none"):
        resolve(dict(raw, output={"times": []}))


def test_resolved_case_round_trips_through_toml():
    case, _ = load(CASES / "kelvin_helmholtz_2d.toml")
    assert tomllib.loads(dumps(case)) == case


@pytest.mark.parametrize("sets,message", [
    (["time.dtt=0.1"], "time.dtt: unknown key (did you mean 'dt'?)"),
    (["grd.shape=[8]"], "[grd]: unknown section (did you mean 'grid'?)"),
    (["kernel.name=gauss"], "kernel.name='gauss': must be one of"),
    (["kernel.r0=-0.5"], "kernel.r0=-0.5: must be > 0"),
    (["fluid.eos=vdw"], "fluid.eos='vdw': must be one of ideal, van-der-waals"),
    (["grid.shape=[8, 1]"], "grid.shape=[8, 1]: must be 1-3 integers >= 2"),
    (["initial.type=vortex"], "initial.type='vortex': must be one of"),
    (["time.integrator=euler"], "time.integrator='euler': must be one of rk4, ssp-rk3"),
    (["model.dealias=maybe"], "model.dealias='maybe': must be true or false"),
    (["initial.pressure=-1"], "initial.pressure=-1.0: must be > 0"),
    (["initial.amplitude=5.0"], "initial.type='taylor_green': non-physical initial state, T = -"),
])
def test_bad_input_is_one_line_naming_key_and_value_exit_2(sets, message, tmp_path):
    out = tmp_path / "never.nc"
    argv = [sys.executable, "-m", "inthydro.cli", "run", str(CASES / "taylor_green_2d.toml"),
            "--out", str(out)] + [a for s in sets for a in ("--set", s)]
    run = subprocess.run(argv, capture_output=True, text=True)
    assert run.returncode == 2, run.stderr
    assert run.stderr.count("\n") == 1 and "Traceback" not in run.stderr
    assert run.stderr.startswith("inthydro: error: " + message), run.stderr
    assert not out.exists()


def test_existing_output_is_never_overwritten_without_overwrite(tmp_path):
    out = tmp_path / "kept.nc"
    out.write_bytes(b"precious")
    argv = ["run", str(CASES / "sound_wave_1d.toml"), "--out", str(out), "--set", "grid.shape=[8]",
            "--set", "time.t_end=0.1"]
    assert main(argv) == 2
    assert out.read_bytes() == b"precious"
    assert main(argv + ["--overwrite"]) == 0
    with xr.open_dataset(out) as ds:
        assert ds.attrs["status"] == "completed"


@pytest.mark.parametrize("sets", [
    ["fluctuations.seed=18446744073709551616"],          # past a 64-bit attribute
    ["fluctuations.seed=1e44"], ["fluctuations.seed=-1"], ["initial.mode=1180591620717411303424"],
    ["output.diagnostics_every=9223372036854775808"], ["time.dtt=0.1"], ["kernel.r0=-0.5"],
    ["time.integrator=euler"], ["initial.type=taylor_green", "initial.amplitude=5.0"],
    ["fluctuations.boltzmann=-1"],
    ["fluctuations.boltzmann=1e300"],       # its error alone: no overflow warnings before it
])
def test_a_refused_run_leaves_an_existing_file_as_it_was_even_with_overwrite(sets, tmp_path):
    """Every check, the conversion of the case into the file's attributes included, comes before
    the output is opened, and ``--overwrite`` replaces the file only with a first frame."""
    out = tmp_path / "good.nc"
    case = str(CASES / "equilibrium_fluctuations_2d.toml")
    base = ["run", case, "--out", str(out), "--set", "time.t_end=1", "--quiet"]
    assert main(base) == 0
    good = out.read_bytes()
    argv = [sys.executable, "-m", "inthydro.cli"] + base + ["--overwrite"] + \
        [a for s in sets for a in ("--set", s)]
    run = subprocess.run(argv, capture_output=True, text=True)
    assert run.returncode == 2 and "Traceback" not in run.stderr, run.stderr
    assert run.stderr.count("\n") == 1, run.stderr
    assert out.read_bytes() == good
    assert sorted(p.name for p in tmp_path.iterdir()) == ["good.nc"]


def test_a_writer_that_fails_before_its_first_frame_replaces_nothing(tmp_path):
    """The file is made under a partial name and renamed by its first frame: a failure before
    it (here, in the first frame's own fields) leaves the old file and no partial one."""
    from inthydro.io import FrameWriter

    case, text = load(CASES / "sound_wave_1d.toml", ["grid.shape=[8]"])
    run = build(case)
    out = tmp_path / "kept.nc"
    out.write_bytes(b"precious")
    with pytest.raises(RuntimeError, match="boom"):
        with FrameWriter(out, run.model, case, text, overwrite=True) as writer:
            assert out.read_bytes() == b"precious"
            raise RuntimeError("boom")
    assert out.read_bytes() == b"precious" and sorted(tmp_path.iterdir()) == [out]
    with FrameWriter(out, run.model, case, text, overwrite=True) as writer:
        writer.write(0.0, run.state, 0)
    assert sorted(tmp_path.iterdir()) == [out]
    with xr.open_dataset(out) as ds:
        assert ds.attrs["status"] == "completed" and ds.time.size == 1


def test_a_case_value_netcdf_cannot_store_is_refused_naming_its_key():
    from inthydro.io.netcdf import case_attributes

    case, _ = load(CASES / "sound_wave_1d.toml")
    assert case_attributes(case)["fluctuations_seed"] == case["fluctuations"]["seed"]
    case["fluctuations"]["seed"] = 2**64
    with pytest.raises(ValueError, match=r"^fluctuations.seed=18446744073709551616: cannot be recorded"):
        case_attributes(case)


def test_failed_run_keeps_its_frames_and_writes_the_last_good_state(tmp_path):
    """dt far past the acoustic limit: exit 1, one line naming time, step and place; the file
    holds every finished frame plus the last good state, and says why it stopped."""
    out = tmp_path / "failed.nc"
    argv = [sys.executable, "-m", "inthydro.cli", "run", str(CASES / "taylor_green_2d.toml"),
            "--out", str(out), "--set", "grid.shape=[16, 16]", "--set", "model.equations=navier-stokes",
            "--set", "time.dt=0.3", "--set", "time.t_end=50", "--set", "output.every=0.5", "--quiet"]
    run = subprocess.run(argv, capture_output=True, text=True)
    assert run.returncode == 1, run.stderr
    assert run.stderr.count("\n") == 1 and "Traceback" not in run.stderr
    assert "non-physical state" in run.stderr and " at x=" in run.stderr and ", y=" in run.stderr
    last_good = float(run.stderr.split("last good state at t=")[1].split(",")[0])
    with xr.open_dataset(out) as ds:
        assert ds.attrs["status"].startswith("failed: t=")
        times = ds.time.values
        assert times[-1] == pytest.approx(last_good) and np.all(np.diff(times) > 0)
        assert np.all(times[:-1] == [0.5 * k for k in range(len(times) - 1)])
        assert np.all(ds["rho"].isel(time=-1).values > 0) and np.all(ds["T"].isel(time=-1).values > 0)


# ---- initial conditions ------------------------------------------------------------------
P_INITIAL = {"amplitude": 0.3, "density": 1.2, "temperature": 1.0, "pressure": 1.5, "mode": 1,
             "velocity": 0.5, "thickness": 0.1, "width": 0.5}


@pytest.mark.parametrize("eos", [IdealGas(1.0, 1.4), VanDerWaals(1.0, 1.4, a=0.3, b=0.2)])
@pytest.mark.parametrize("d", [2, 3])
def test_taylor_green_pressure_is_the_stated_field(eos, d):
    grid = Grid((12,) * d, 2 * math.pi)
    rho, v, T = INITIAL["taylor_green"](grid, eos, P_INITIAL)
    X = grid.mesh(sparse=False)
    U, r0, p0 = 0.3, 1.2, 1.5
    if d == 2:
        p = p0 + r0 * U**2 / 4 * (np.cos(2 * X[0]) + np.cos(2 * X[1]))
        assert np.allclose(v[0], U * np.sin(X[0]) * np.cos(X[1]), rtol=0, atol=1e-15)
    else:
        p = p0 + r0 * U**2 / 16 * (np.cos(2 * X[0]) + np.cos(2 * X[1])) * (np.cos(2 * X[2]) + 2)
        assert np.all(v[2] == 0)
    assert np.all(rho == r0)
    assert np.abs(eos.pressure(rho, T) - p).max() <= 1e-14


def test_sound_wave_is_the_right_running_eigenmode():
    """Ideal gas: (δρ, δv, δT) is the eigenvector of docs/theory/laws.md#linear-modes's M (inviscid)
    with λ = -i c k; van der Waals: the perturbation is isentropic, c_v δT/T = R δρ / (ρ (1 -
    bρ))."""
    grid = Grid((32,), 2 * math.pi)
    p = dict(P_INITIAL, amplitude=1e-3, mode=2)   # the state is linear in A; 1e-3 keeps δρ exact
    p.pop("pressure")
    rho, v, T = INITIAL["sound_wave"](grid, IdealGas(1.0, 1.4), p)
    (X,) = grid.mesh()
    amp = [2 * np.mean(f * np.exp(-2j * X)) for f in (rho - 1.2, v[0], T - 1.0)]
    M = linear.longitudinal_matrix(2.0, 1.2, 1.0, 1.0, 1.4)
    c = math.sqrt(1.4)
    assert np.allclose(M @ amp, -2j * c * np.array(amp), rtol=0, atol=1e-12 * abs(amp[0]))
    assert amp[0] == pytest.approx(1.2e-3, rel=1e-12)
    vdw = VanDerWaals(1.0, 1.4, a=0.3, b=0.2)
    rho, v, T = INITIAL["sound_wave"](grid, vdw, p)
    entropy = vdw.cv * (T - 1.0) / 1.0 - (rho - 1.2) / (1.2 * (1 - 0.2 * 1.2))
    assert np.abs(entropy).max() <= 1e-12 * 1e-3
    assert np.allclose(v[0], vdw.sound_speed(1.2, 1.0) * (rho - 1.2) / 1.2, rtol=0, atol=1e-15)


@pytest.mark.parametrize("eos", [IdealGas(1.0, 1.4), VanDerWaals(1.0, 1.4, a=0.3, b=0.2)])
def test_heat_pulse_is_in_pressure_equilibrium(eos):
    grid = Grid((32, 24), (2 * math.pi, 5.0))
    p = dict(P_INITIAL)
    p.pop("pressure")
    rho, v, T = INITIAL["heat_pulse"](grid, eos, p)
    p0 = eos.pressure(1.2, 1.0)
    assert np.abs(eos.pressure(rho, T) - p0).max() <= 1e-13 * p0
    assert T.max() == pytest.approx(1.3, rel=1e-3) and np.all(v == 0)
    assert T[16, 12] == T.max()   # centred


def test_kelvin_helmholtz_has_two_opposite_layers():
    grid = Grid((16, 64), 1.0)
    rho, v, T = INITIAL["kelvin_helmholtz"](grid, IdealGas(), dict(P_INITIAL, thickness=0.02))
    y = grid.coords[1]
    assert v[0][0, np.argmin(abs(y - 0.5))] == pytest.approx(0.5, rel=1e-6)   # between the layers
    assert v[0][0, 0] == pytest.approx(-0.5, rel=1e-6)
    assert abs(v[1].mean()) < 1e-15 and np.abs(v[1]).max() == pytest.approx(0.3 * 0.5, rel=0.05)


def _spectral_gradient(grid, f):
    """∂_a f of a periodic field by numpy's FFT: one array per axis."""
    spec = np.fft.fftn(f)
    out = []
    for a, (n, L) in enumerate(zip(grid.shape, grid.length)):
        shape = [1] * grid.ndim
        shape[a] = n
        k = (2 * math.pi / L * np.fft.fftfreq(n, 1.0 / n)).reshape(shape)
        out.append(np.fft.ifftn(1j * k * spec).real)
    return out


@pytest.mark.parametrize("length", [(4.0, 3.0), (4.0, 3.0, 5.0)])
def test_taylor_green_scales_with_the_box(length):
    """On a box that is not 2π: one cell per box length, ∇·v = 0, and the pressure is the
    incompressible one — 2D a steady Euler flow, (v·∇)v = -∇p/ρ0; 3D the Poisson equation
    ∇²p = -ρ0 ∂_a v_b ∂_b v_a — checked with numpy's spectral derivatives."""
    d = len(length)
    grid = Grid((16,) * d, length)
    eos, rho0, U = IdealGas(1.0, 1.4), 1.2, 0.3
    rho, v, T = INITIAL["taylor_green"](grid, eos, dict(P_INITIAL, amplitude=U))
    p = eos.pressure(rho, T)
    D = [_spectral_gradient(grid, v[b]) for b in range(d)]          # D[b][a] = ∂_a v_b
    assert np.abs(sum(D[a][a] for a in range(d))).max() < 1e-14
    X = grid.mesh(sparse=False)
    assert np.abs(v[0] - U * np.sin(2 * math.pi * X[0] / length[0])
                  * np.prod([np.cos(2 * math.pi * X[a] / length[a]) for a in range(1, d)], axis=0)
                  ).max() < 1e-15
    grad_p = _spectral_gradient(grid, p)
    if d == 2:
        for b in range(2):
            advection = sum(v[a] * D[b][a] for a in range(2))
            assert np.abs(advection + grad_p[b] / rho0).max() < 1e-13
    else:
        laplacian = sum(_spectral_gradient(grid, grad_p[a])[a] for a in range(3))
        source = -rho0 * sum(D[b][a] * D[a][b] for a in range(3) for b in range(3))
        assert np.abs(laplacian - source).max() < 1e-12 * np.abs(source).max()


def test_the_wcsph_taylor_green_case_is_the_sph_benchmark(tmp_path, capsys):
    """cases/taylor_green_wcsph_2d.toml: PySPH's QuinticSpline at h = 0.02 is our quintic spline of
    support r0 = 3h; isothermal (no e), frames at the listed times; the reference's peak speed
    decays as the incompressible vortex's exp(-8π² t/Re) to within Ma² = 0.01, and the integral
    model's more slowly (k_eff = k f̂ < k weakens the viscous damping,
    docs/theory/laws.md#linear-modes)."""
    path = CASES / "taylor_green_wcsph_2d.toml"
    speeds = {}
    for model in ("integral", "navier-stokes"):
        out = tmp_path / f"{model}.nc"
        assert main(["run", str(path), "--quiet", "--out", str(out), "--set", "grid.shape=[32, 32]",
                     "--set", "time.t_end=0.1", "--set", f"model.equations={model}"]) == 0
        with xr.open_dataset(out) as ds:
            assert list(ds.time.values) == [0.0, 0.05, 0.1] and "e" not in ds
            if model == "integral":
                assert ds.attrs["kernel_name"] == "QuinticSpline"
                assert ds.attrs["kernel_r0"] == pytest.approx(0.06, rel=1e-15)
            np.testing.assert_allclose(ds.p, 100.0 * (ds.rho - 1.0), rtol=0, atol=1e-12)
            speeds[model] = float(np.hypot(ds.vx, ds.vy).isel(time=-1).max())
    decay = math.exp(-8 * math.pi**2 / 100 * 0.1)
    assert abs(speeds["navier-stokes"] / decay - 1) < 0.01
    assert speeds["integral"] > speeds["navier-stokes"]


@pytest.mark.parametrize("sets", [[], ["model.dealias=true", "fluid.viscosity_temperature_exponent=0.7"],
                                  ["model.equations=navier-stokes"],
                                  ["model.equations=navier-stokes", "model.energy=false"],
                                  ["model.energy=false", "integral.form=hamiltonian",
                                   "fluid.conductivity=0"]],
                         ids=["integral", "integral-dealiased-varying", "navier-stokes", "ns-isothermal",
                              "integral-hamiltonian"])
def test_every_registered_models_fft_count_is_what_its_rhs_transforms(sets):
    """The FFT count a model's spec registers (ModelSpec.fft_count, as cases.build reads the
    spec) is the transforms' own count of one rhs evaluation, and of one with random fluxes
    where the model folds them in; a spec that has not measured its count says None (the SPH
    forms, whose convolutions the transforms do not count alone)."""
    from inthydro.models.catalog import MODELS, model_spec

    run = build(load(CASES / "taylor_green_2d.toml", ["grid.shape=[16, 12]", *sets])[0])
    spec = model_spec(run.case["model"]["equations"])
    F = run.model.transforms
    F.reset_counts()
    run.model.rhs(run.state)
    assert spec.fft_count(run.model) == F.counts
    if spec.name == "integral":
        from inthydro.fluctuations.noise import RandomFluxes
        from inthydro.fluctuations.stream import generator
        from inthydro.integrators import Equation
        equation = Equation(run.model.rhs, RandomFluxes(run.model, 1e-6), generator(1))
        z = equation.sample()
        F.reset_counts()
        equation.increment(run.state, z, 0.01)            # one rhs with the fluxes folded in
        assert spec.fft_count(run.model, random=True) == F.counts
    assert set(MODELS) == {"integral", "navier-stokes", "sph"}
    assert MODELS["sph"].fft_count(None) is None
