"""The CF netCDF output: conventions, metadata on every variable, compression, diagnostics."""
import math
import tomllib

import netCDF4
import numpy as np
import pytest
import xarray as xr

from inthydro.cases import build, parse_set, resolve
from inthydro.cli import main
from inthydro.diagnostics import diagnostics
from inthydro.io import FrameWriter
from inthydro.io.netcdf import units

from test_cases import CASES


@pytest.fixture(scope="module")
def tg_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("out") / "tg.nc"
    assert main(["run", str(CASES / "taylor_green_2d.toml"), "--out", str(out), "--quiet",
                 "--set", "grid.shape=[16, 16]", "--set", "time.t_end=0.5",
                 "--set", "output.diagnostics_every=3"]) == 0
    return out


def test_global_attributes_follow_cf(tg_file):
    with netCDF4.Dataset(tg_file) as ds:
        attrs = ds.__dict__
        assert attrs["Conventions"] == "CF-1.10"
        assert attrs["title"] and attrs["source"].startswith("inthydro ")
        stamp, command = attrs["history"].split(": ", 1)
        assert len(stamp) == 20 and stamp.endswith("Z")
        assert command.startswith("inthydro run ") and "taylor_green_2d.toml" in command
        assert attrs["status"] == "completed"


def test_every_variable_has_units_and_long_name_and_axes_are_marked(tg_file):
    with netCDF4.Dataset(tg_file) as ds:
        for name, var in ds.variables.items():
            assert "units" in var.ncattrs() and "long_name" in var.ncattrs(), name
        for ax in ("x", "y"):
            assert ds[ax].axis == ax.upper()
        assert ds["time"].axis == "T" and ds["time"].standard_name == "time"
        assert ds["time"].units == "1"   # nondimensional case: the case's own units


def test_fields_are_compressed_and_chunked_by_frame(tg_file):
    with netCDF4.Dataset(tg_file) as ds:
        for name in ("rho", "vx", "vy", "T", "p", "e"):
            var = ds[name]
            assert var.filters()["zlib"] and var.filters()["shuffle"], name
            assert var.chunking() == [1, 16, 16], name


def test_si_units_are_udunits_strings():
    assert units("density", 3, "SI") == "kg m-3"
    assert units("mass", 2, "SI") == "kg m-1" and units("energy", 1, "SI") == "J m-2"
    assert units("pressure", 2, "nondimensional") == "1"


def test_fields_are_stored_as_cf_and_xarray_expect(tg_file):
    """(time, y, x): x varies fastest and is the horizontal axis of a plot; the values are
    where the coordinates say (Taylor-Green's v_x = U sin x cos y at t = 0)."""
    with xr.open_dataset(tg_file) as ds:
        assert ds["vx"].dims == ("time", "y", "x")
        first = ds["vx"].isel(time=0)
        for x, y in [(3, 1), (2, 11), (13, 6)]:
            X, Y = float(ds.x[x]), float(ds.y[y])
            assert float(first.isel(x=x, y=y)) == pytest.approx(0.387 * math.sin(X) * math.cos(Y),
                                                                abs=1e-15)
        import matplotlib
        matplotlib.use("Agg")
        mesh = ds["vx"].isel(time=-1).plot()
        assert mesh.axes.get_xlabel().startswith("x") and mesh.axes.get_ylabel().startswith("y")


def test_diagnostics_have_their_own_cadence_and_a_sample_at_every_frame(tg_file):
    with xr.open_dataset(tg_file) as ds:
        steps = ds["diagnostics_step"].values
        frames = set(int(s) for s in ds["step"].values)
        assert list(steps) == sorted(set(range(0, int(ds["step"][-1]) + 1, 3)) | frames)
        assert ds["diagnostics_time"].values[0] == 0.0 and ds["diagnostics_time"].values[-1] == 0.5
        assert np.all(np.diff(ds["diagnostics_time"].values) > 0)
        for name in ("mass", "energy", "momentum_x", "momentum_y"):
            series = ds[name].values
            assert np.all(np.abs(series - series[0]) <= 1e-12 * max(1.0, abs(series[0]))), name


@pytest.mark.parametrize("equations,factor", [("navier-stokes", lambda k: 1.0),
                                              ("integral", lambda k: math.exp(-k**2 * 0.04 / 4))])
def test_diagnostics_of_taylor_green_in_closed_form(equations, factor):
    """t = 0: KE = ρ0 U² π², enstrophy ½∫(2U f̂ sin x sin y)² = 2 U² π² f̂(√2)² (the model's own
    curl: f̂ = 1 for the reference, the gaussian exp(-k² r0²/4) for the integral model),
    min ρ = ρ0, min T = (p0 - ρ0U²/2)/(ρ0 R)."""
    case = resolve({"grid": {"shape": [32, 32]}, "kernel": {"name": "gaussian", "r0": 0.2},
                    "model": {"equations": equations},
                    "initial": {"type": "taylor_green", "amplitude": 0.4, "density": 1.5,
                                "pressure": 2.0}, "time": {"t_end": 1.0}})
    run = build(case)
    got = diagnostics(run.model, run.state)
    U, rho0, p0 = 0.4, 1.5, 2.0
    assert got["kinetic_energy"] == pytest.approx(rho0 * U**2 * math.pi**2, rel=1e-13)
    assert got["enstrophy"] == pytest.approx(2 * U**2 * math.pi**2 * factor(math.sqrt(2)) ** 2,
                                             rel=1e-12)
    assert got["min_rho"] == rho0
    assert got["min_T"] == pytest.approx((p0 - rho0 * U**2 / 2) / rho0, rel=1e-14)
    assert got["mass"] == pytest.approx(rho0 * 4 * math.pi**2, rel=1e-14)
    assert abs(got["momentum_x"]) < 1e-14 and 0 < got["max_mach"] < 1


#: the units every field of every model is in, SI (independent of the writer's table)
SI_FIELDS = {"rho": "kg m-3", "sigma": "kg m-3", "vx": "m s-1", "vy": "m s-1", "vz": "m s-1",
             "T": "K", "p": "Pa", "e": "J m-3"}


@pytest.mark.parametrize("system", ["SI", "nondimensional"])
@pytest.mark.parametrize("sets", [
    ["model.equations=integral"], ["model.equations=integral", "model.energy=false"],
    ["model.equations=navier-stokes"], ["model.equations=navier-stokes", "model.energy=false"],
    ["model.equations=sph", "model.energy=false", "fluid.eos=linear", "sph.density=continuity"],
    ["model.equations=sph", "model.energy=false", "fluid.eos=linear", "sph.density=summation",
     "sph.viscosity=morris"],
])
@pytest.mark.parametrize("shape", ["[8]", "[8, 6]", "[6, 4, 4]"])
def test_every_field_of_every_model_has_its_own_long_name_and_units(tmp_path, sets, system, shape):
    """No field is labelled as another (the SPH form's sigma had read "velocity, i component"):
    each variable's long_name names it, its units are its quantity's."""
    case = resolve({"grid": {"shape": tomllib.loads(f"v = {shape}")["v"]}, "kernel": {"r0": 0.5},
                    "initial": {"type": "uniform"}, "time": {"t_end": 0.1}, "output": {"units": system}},
                   [parse_set(s) for s in sets])
    run = build(case)
    out = tmp_path / "f.nc"
    with FrameWriter(out, run.model, case) as writer:
        writer.write(0.0, run.state, 0)
    names = run.model.field_names()
    assert ("sigma" in names) == ("model.equations=sph" in sets)
    with netCDF4.Dataset(out) as ds:
        for name in names:
            var = ds[name]
            assert var.units == (SI_FIELDS[name] if system == "SI" else "1"), name
            words = var.long_name
            if name.startswith("v"):
                assert words == f"velocity, {name[1]} component", name
            else:
                assert "velocity" not in words, name
            assert {"rho": "mass density", "sigma": "particle mass density", "T": "temperature",
                    "p": "pressure", "e": "energy density"}.get(name, "velocity") in words, name
        assert len({ds[n].long_name for n in names}) == len(names)


def test_a_field_without_a_long_name_is_refused_before_a_file_is_made(tmp_path, monkeypatch):
    from inthydro.io import netcdf

    case = resolve({"grid": {"shape": [8]}, "kernel": {"r0": 0.5}, "initial": {"type": "uniform"},
                    "time": {"t_end": 0.1}})
    run = build(case)
    monkeypatch.delitem(netcdf.FIELDS, "p")
    with pytest.raises(KeyError, match="field 'p': no long_name and units"):
        FrameWriter(tmp_path / "f.nc", run.model, case)
    assert list(tmp_path.iterdir()) == []


def test_an_interrupt_during_a_frame_waits_for_the_whole_frame(tmp_path, monkeypatch):
    """Ctrl-C (or SIGTERM) arriving while a frame is written is raised once the frame, its
    fields and its diagnostics are all on disk: the file never holds a frame's time and step
    without the rest of it."""
    import os
    import signal

    from inthydro.io import netcdf

    case = resolve({"grid": {"shape": [8]}, "kernel": {"r0": 0.5}, "initial": {"type": "uniform"},
                    "time": {"t_end": 0.1}})
    run = build(case)
    out = tmp_path / "f.nc"
    original = netcdf.FrameWriter._write_samples

    def interrupted(self):          # the signal comes after the fields, before the diagnostics
        os.kill(os.getpid(), signal.SIGINT)
        original(self)

    # Ctrl-C as Python has it in a terminal, whatever this process inherited: a shell without
    # job control starts a background job with SIGINT ignored, which a frame rightly keeps
    inherited = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            with FrameWriter(out, run.model, case) as writer:
                writer.sample(0.0, 0, diagnostics(run.model, run.state))
                writer.write(0.0, run.state, 0)
                monkeypatch.setattr(netcdf.FrameWriter, "_write_samples", interrupted)
                writer.sample(0.1, 7, diagnostics(run.model, run.state))
                writer.write(0.1, run.state, 7)
                raise AssertionError("the interrupt was not raised after the frame")
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, inherited)
    with netCDF4.Dataset(out) as ds:
        assert ds.status == "interrupted" and list(ds["step"][:]) == [0, 7]
        assert list(ds["diagnostics_step"][:]) == [0, 7]
        assert np.array_equal(ds["rho"][1], run.model.fields(run.state)["rho"].T)
