"""Convergence studies: the sweep, its errors and fitted orders, resuming, the references."""
import math

import numpy as np
import pytest
import xarray as xr

from inthydro import study
from inthydro.cli import main

from test_cases import CASES

SOUND = str(CASES / "sound_wave_1d.toml")


def test_fit_order_recovers_a_power_law_and_its_uncertainty():
    x = np.array([0.4, 0.2, 0.1, 0.05])
    order, stderr = study.fit_order(x, 3.0 * x**2)
    assert order == pytest.approx(2.0, abs=1e-12) and stderr < 1e-12
    noisy = 3.0 * x**2 * np.array([1.1, 0.9, 1.05, 1.0])
    order, stderr = study.fit_order(x, noisy)
    assert abs(order - 2.0) < 0.1 and 0.01 < stderr < 0.2
    assert math.isnan(study.fit_order(x[:2], x[:2] ** 2)[1])          # two points: no stderr
    assert math.isnan(study.fit_order(x, [1.0, np.nan, 0.0, np.nan])[0])


def test_the_printed_orders_never_show_nan():
    """A fit with a standard error shows it; one of two points (no error) shows the order alone
    and says why; a field with no order (fewer than two errors > 0) is named, not shown."""
    from inthydro.study.fit import add_orders, summary
    r0 = np.array([0.4, 0.2, 0.1])
    err = np.array([[[16.0, 4.0, 1.0]], [[16.0, 4.0, 0.0]], [[0.0, 0.0, 1.0]]])  # (field, n, r0)
    ds = xr.Dataset({f"error_l2_{f}": (("n", "r0"), err[i])
                     for i, f in enumerate(("rho", "vx", "T"))}, coords={"n": [32], "r0": r0})
    for name in list(ds.data_vars):
        add_orders(ds, name, "r0", r0, "r0")
    assert summary(ds) == ["order in r0 (32): rho 2.000±0.000, vx 2.000 (vx: 2 points, no "
                           "standard error; no order for T: fewer than 2 errors > 0)"]
    assert summary(ds[["error_l2_vx", "order_r0_l2_vx", "order_r0_l2_vx_stderr"]]) == [
        "order in r0 (32): vx 2.000 (2 points: no standard error)"]
    assert summary(ds[["order_r0_l2_T", "order_r0_l2_T_stderr"]]) == [
        "order in r0 (32): none (fewer than 2 errors > 0)"]


def test_spectral_resampling_is_exact_for_band_limited_fields():
    x64, x24 = (np.arange(n) * 2 * math.pi / n for n in (64, 24))
    f = lambda x: np.sin(3 * x) + 0.5 * np.cos(7 * x)   # noqa: E731
    np.testing.assert_allclose(study.resample(f(x24)[None], (64,))[0], f(x64), atol=1e-13)
    np.testing.assert_allclose(study.resample(f(x64)[None], (24,))[0], f(x24), atol=1e-13)
    X, Y = np.meshgrid(x24, x24, indexing="ij")
    g = np.stack([np.sin(X) * np.cos(2 * Y), np.cos(3 * X + Y)])
    x48 = np.arange(48) * 2 * math.pi / 48
    X2, Y2 = np.meshgrid(x48, x48, indexing="ij")
    np.testing.assert_allclose(study.resample(g, (48, 48)),
                               np.stack([np.sin(X2) * np.cos(2 * Y2), np.cos(3 * X2 + Y2)]), atol=1e-13)


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("study") / "study.nc"
    lines = []
    ds = study.converge(SOUND, [0.4, 0.2, 0.1], ns=[64], kernels=["gaussian"],
                        reference="analytic", overrides=["time.dt=0.01", "time.t_end=2.0"],
                        out=out, log=lines.append)
    return out, ds, lines


def test_a_tiny_sweep_measures_order_two_against_the_analytic_mode(sweep):
    """Sound wave, gaussian kernel, reference exp(M t) with k (not k_eff): order 2 in r0."""
    out, ds, _ = sweep
    assert dict(ds.sizes) == {"kernel": 1, "quadrature": 1, "r0": 3, "n": 1}
    for f in ("rho", "vx", "T"):
        order = float(ds[f"order_r0_l2_{f}"].squeeze())
        stderr = float(ds[f"order_r0_l2_{f}_stderr"].squeeze())
        assert abs(order - 2.0) < 0.06 and stderr < 0.02, (f, order, stderr)
    err = ds["error_l2_rho"].squeeze().values
    assert np.all(np.diff(err) < 0)                   # smaller r0, smaller error
    assert np.all(ds["run_time"].values > 0)
    with xr.open_dataset(out) as back:
        assert back.attrs["reference"] == "analytic"
        np.testing.assert_array_equal(back["error_l2_rho"].values, ds["error_l2_rho"].values)


def test_a_study_run_again_resumes_from_its_finished_runs_only_when_asked(sweep):
    out, ds, lines = sweep
    assert lines[0] == f"3 runs: 0 from {out}.runs, 3 to do"
    again = []
    args = dict(ns=[64], kernels=["gaussian"], reference="analytic",
                overrides=["time.dt=0.01", "time.t_end=2.0"], out=out, log=again.append)
    before = out.read_bytes()
    with pytest.raises(ValueError, match=r"^out='.*study.nc': file exists \(pass --resume"):
        study.converge(SOUND, [0.4, 0.2, 0.1], **args)
    assert out.read_bytes() == before and again == []
    ds2 = study.converge(SOUND, [0.4, 0.2, 0.1], resume=True, **args)
    assert again == [f"3 runs: 3 from {out}.runs, 0 to do"]
    xr.testing.assert_identical(ds, ds2)


def test_a_study_never_replaces_what_it_did_not_write(tmp_path, capsys):
    """--out an existing run's file or README: refused, with --resume too (it is not a study);
    a figure likewise, unless it is the one the resumed study drew; an image path needs an
    image's extension (matplotlib would add .png to one without); all before any run."""
    precious = tmp_path / "README.md"
    precious.write_text("mine")
    fig = tmp_path / "fig.png"
    fig.write_bytes(b"also mine")
    base = ["converge", SOUND, "--r0", "0.4,0.2", "--reference", "analytic", "--set",
            "time.t_end=0.1", "--set", "grid.shape=[16]", "--quiet"]

    def refused(argv, message):
        assert main(base + argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("inthydro: error: ") and message in err and err.count("\n") == 1, err

    for again in ([], ["--resume"]):
        refused(["--out", str(precious), *again],
                "README.md': not a study written by inthydro converge; refusing to replace it")
    assert precious.read_text() == "mine"
    out = tmp_path / "s.nc"
    refused(["--out", str(out), "--plot", str(fig)], f"plot='{fig}': file exists")
    refused(["--out", str(out), "--plot", str(tmp_path / "fig")],
            "fig': an image needs one of the extensions .png, .pdf")
    refused(["--out", str(out), "--plot", str(tmp_path / "fig.xyz")], "fig.xyz': an image needs")
    refused(["--out", str(tmp_path / "missing" / "s.nc")], "missing' does not exist")
    assert fig.read_bytes() == b"also mine" and not out.exists()
    assert not (tmp_path / "s.nc.runs").exists()               # refused before any run
    drawn = tmp_path / "new.png"
    assert main(base + ["--out", str(out), "--plot", str(drawn)]) == 0
    refused(["--out", str(out)], "s.nc': file exists (pass --resume to continue this study")
    # the study's own figure is drawn again on --resume; another existing image is not its own
    assert main(base + ["--out", str(out), "--plot", str(drawn), "--resume"]) == 0
    refused(["--out", str(out), "--plot", str(fig), "--resume"], f"plot='{fig}': file exists")
    assert fig.read_bytes() == b"also mine"
    out.unlink()
    refused(["--out", str(out)], "2 finished runs of an earlier study are cached in")
    stale = tmp_path / "s.nc.runs" / "0123456789abcdef.npz"
    stale.write_bytes(b"")
    assert main(base + ["--out", str(out), "--overwrite"]) == 0   # afresh: the cache cleared
    assert out.exists() and not stale.exists()
    assert len(list((tmp_path / "s.nc.runs").glob("*.npz"))) == 2
    assert main(base + ["--out", str(precious), "--overwrite"]) == 0   # asked for: replaced
    assert study.is_study(precious)


def test_a_finest_reference_needs_something_finer(tmp_path):
    with pytest.raises(ValueError, match="^reference='finest': the study has one run per kernel"):
        study.converge(SOUND, [0.4], reference="finest", out=tmp_path / "f.nc")


def test_interrupting_a_study_stops_its_workers_and_keeps_what_finished(tmp_path):
    """SIGTERM to a study: exit 143 within seconds (the pool's workers are terminated, not
    waited for), and the runs that finished are in the cache for --resume."""
    import os
    import signal
    import subprocess
    import sys
    import time
    out = tmp_path / "s.nc"
    cmd = [sys.executable, "-m", "inthydro.cli", "converge", str(CASES / "taylor_green_2d.toml"),
           "--r0", ",".join(f"{0.3 / 1.2**k:.4f}" for k in range(12)), "--set", "time.dt=0.002",
           "--set", "time.t_end=1", "--set", "grid.shape=[48, 48]", "--out", str(out)]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"))
    for line in proc.stderr:
        if line.startswith("run 1/"):
            break
    t0 = time.perf_counter()
    proc.send_signal(signal.SIGTERM)
    rest = proc.stderr.read()
    proc.wait()
    assert proc.returncode == 143 and time.perf_counter() - t0 < 10, rest
    assert "inthydro: interrupted (SIGTERM)" in rest and "Traceback" not in rest
    assert 1 <= len(list((tmp_path / "s.nc.runs").glob("*.npz"))) < 13 and not out.exists()


def test_analytic_reference_needs_a_wave_case_and_says_so_before_running(tmp_path):
    with pytest.raises(ValueError, match="^reference='analytic': no closed form for initial.type='taylor_green'"):
        study.converge(str(CASES / "taylor_green_2d.toml"), [0.2], reference="analytic",
                       overrides=["grid.shape=[8, 8]", "time.t_end=1e3"], out=tmp_path / "a.nc")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("kwargs,message", [
    (dict(overrides=["model.equations=navier-stokes"]), "--set model.equations: set by the study itself"),
    (dict(overrides=["kernel.r0=0.3"]), "--set kernel.r0: set by the study itself (--r0)"),
    (dict(kernels=["gaussian"], overrides=["kernel.name=exponential"]), "--set kernel.name: set by the study itself (--kernel)"),
    (dict(ns=[16], overrides=["grid.shape=[32]"]), "--set grid.shape: set by the study itself (--n)"),
    (dict(r0s=[0.1, 0.2, 0.1]), "r0=[0.1, 0.2, 0.1]: 0.1 is given twice"),
    (dict(ns=[16, 16]), "n=[16, 16]: 16 is given twice"),
    (dict(kernels=["gaussian", "gaussian"]), "kernel=['gaussian', 'gaussian']: 'gaussian' is given twice"),
    (dict(reference="exact"), "reference='exact': must be one of"),
])
def test_a_sweep_that_would_be_silently_wrong_is_refused(tmp_path, kwargs, message):
    args = dict(r0s=[0.4, 0.2], reference="analytic", out=tmp_path / "s.nc")
    args.update(kwargs)
    with pytest.raises(ValueError) as info:
        study.converge(SOUND, args.pop("r0s"), **args)
    assert str(info.value).startswith(message)
    assert list(tmp_path.iterdir()) == []


def test_a_fluctuating_case_has_no_order_and_is_refused(tmp_path, capsys):
    """A fluctuating run's final state is one random sample: its error against a reference does
    not fall with r0 or n, and a slope fitted to it means nothing.  Refused before any run."""
    argv = ["converge", str(CASES / "equilibrium_fluctuations_2d.toml"), "--r0", "0.42,0.3",
            "--set", "time.t_end=1", "--out", str(tmp_path / "s.nc")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("inthydro: error: fluctuations.enabled=true: ") and err.count("\n") == 1
    assert "fluctuations.enabled=false" in err
    assert list(tmp_path.iterdir()) == []
    assert main(argv + ["--set", "fluctuations.enabled=false", "--set", "time.integrator=rk4",
                        "--quiet"]) == 0                                    # deterministic


def test_a_study_of_an_sph_form_reads_each_run_by_its_own_model(tmp_path):
    """``model.equations = "sph"``: the navier-stokes reference is the same fluid without the form (it
    has none), and each run's fields are its own model's — with summation density ρ_SPH is
    f * σ, not the state's σ — against the reference's, or against the finest run's read by
    the finest run's model."""
    from inthydro.cases import build, load
    wcsph = str(CASES / "taylor_green_wcsph_2d.toml")
    common = ["grid.shape=[16, 16]", "time.t_end=0.02", "time.dt=0.002", "output.times=[]"]
    form = ["model.equations=sph", "sph.viscosity=morris", "sph.density=summation"]
    by_ns = study.converge(wcsph, [0.12, 0.08], kernels=["gaussian"], overrides=form + common,
                           out=tmp_path / "ns.nc", workers=1)
    by_finest = study.converge(wcsph, [0.12, 0.08], kernels=["gaussian"], reference="finest",
                               overrides=form + common, out=tmp_path / "finest.nc", workers=1)

    def final(sets):
        run = build(load(wcsph, sets)[0])
        return run.model.fields(study.run_final_state(run.case)[0])

    sph = {r0: final(form + common + ['kernel.convention=inthydro', "kernel.name=gaussian",
                                      f"kernel.r0={r0}"]) for r0 in (0.12, 0.08)}
    ns = final(common + ["model.equations=navier-stokes"])
    l2 = lambda a, b: float(np.sqrt(np.mean((a - b) ** 2)))      # noqa: E731
    for f in ("rho", "vx", "p"):
        for r0 in (0.12, 0.08):
            assert by_ns[f"error_l2_{f}"].sel(r0=r0).item() == pytest.approx(
                l2(sph[r0][f], ns[f]), rel=1e-9), (f, r0)
        assert by_finest[f"error_l2_{f}"].sel(r0=0.12).item() == pytest.approx(
            l2(sph[0.12][f], sph[0.08][f]), rel=1e-9), f
    assert by_finest["error_l2_sigma"].sel(r0=0.12).item() > 0    # the form's own field too
    assert "error_l2_sigma" not in by_ns                        # navier-stokes has no σ


def test_the_cases_own_grid_kernel_and_quadrature_are_the_defaults(tmp_path):
    """Without --n, --kernel, --quadrature the study uses the case's (a non-square grid too)."""
    ds = study.converge(str(CASES / "shear_wave_2d.toml"), [1.2, 1.0], reference="analytic",
                        overrides=["grid.shape=[24, 8]", "kernel.quadrature=lattice",
                                   "kernel.name=gaussian", "time.t_end=0.2"], out=tmp_path / "s.nc")
    assert list(ds.n.values) == [24] and list(ds.quadrature.values) == ["lattice"]
    assert list(ds.kernel.values) == ["gaussian"]


def test_converge_command_writes_study_and_plot(tmp_path, capsys):
    out, fig = tmp_path / "s.nc", tmp_path / "s.png"
    assert main(["converge", SOUND, "--r0", "0.4,0.2", "--kernel", "gaussian", "--quadrature",
                 "continuum,lattice", "--reference", "analytic", "--set", "time.t_end=0.5",
                 "--out", str(out), "--plot", str(fig)]) == 0
    said = capsys.readouterr()
    # two r0: a line through two points, whose slope has no standard error; no 'nan' shown
    lines = [line for line in said.out.splitlines() if line.startswith("order in r0")]
    assert len(lines) == 2 and "nan" not in said.out and "±" not in said.out, said.out
    assert lines[0].startswith("order in r0 (gaussian/continuum/64): rho ")
    assert lines[0].endswith(" (2 points: no standard error)")
    assert fig.stat().st_size > 0
    with xr.open_dataset(out) as ds:
        assert list(ds.quadrature.values) == ["continuum", "lattice"]
        assert [v for v in ds.data_vars if "order" in v]
        stderr = ds["order_r0_l2_rho_stderr"]
        assert np.isnan(stderr).all() and "two points" in stderr.attrs["comment"]
    with pytest.raises(SystemExit) as bad:   # argparse: usage and one error line
        main(["converge", SOUND, "--r0", "0.4,x", "--out", str(out)])
    assert bad.value.code == 2
    assert "r0='0.4,x': expected a comma-separated list" in capsys.readouterr().err


def test_workers_are_as_many_as_the_memory_allows(tmp_path, monkeypatch):
    from inthydro.study import sweep
    monkeypatch.setattr(sweep, "available_memory", lambda: 1.5e4)   # one 16-cell run fits
    lines = []
    study.converge(SOUND, [0.4, 0.2], reference="analytic", out=tmp_path / "s.nc", workers=2,
                   overrides=["time.t_end=0.1", "grid.shape=[16]"], log=lines.append)
    assert lines[0].startswith("1 worker(s): a run needs about ") and lines[0].endswith(
        "15 kB available")



class TwoRanks:
    """A :class:`~inthydro.parallel.World` of two ranks as rank ``rank`` sees it, without MPI:
    at ``allgather`` the other rank's work is done (``other_work()``) and its value is
    ``other``."""

    def __init__(self, rank, other=None, other_work=lambda: None):
        self.rank, self.size, self.other, self.other_work = rank, 2, other, other_work
        self.is_root = rank == 0

    def share(self, items):
        return list(items)[self.rank::2]

    def barrier(self):
        pass

    def allgather(self, value):
        self.other_work()
        return [value, self.other] if self.rank == 0 else [self.other, value]


def test_the_ranks_share_a_studys_runs_and_every_rank_raises_a_ranks_failure(tmp_path,
                                                                             monkeypatch):
    """``run_all`` on rank r of 2 runs the to-do runs ``r, r + 2, …`` of the list (the cached
    ones not at all), takes the other rank's from the cache, and raises on every rank when any
    rank failed — the failing rank named — so that no rank waits for one that stopped."""
    from inthydro.study import runs
    cases = [{"grid": {"n": i}} for i in range(5)]
    cache = runs.RunCache(tmp_path / "cache")
    state = lambda n: (np.full(3, float(n)), 0.1)  # noqa: E731
    ran = []

    def run(case):
        ran.append(case["grid"]["n"])
        return state(case["grid"]["n"])
    monkeypatch.setattr(runs, "run_final_state", run)
    cache.put(cases[2], *state(2))                      # cached: runs 0, 1, 3, 4 to do
    other = lambda: [cache.put(cases[n], *state(n)) for n in (1, 4)]  # noqa: E731
    results = runs.run_all(cases, cache, 1, world=TwoRanks(0, other_work=other))
    assert ran == [0, 3]                                 # rank 0's share of [0, 1, 3, 4]
    assert [float(y[0]) for y, _ in results] == [0.0, 1.0, 2.0, 3.0, 4.0]
    cache.clear()
    ran.clear()
    with pytest.raises(ValueError, match=r"^rank 1 of the study failed: ValueError: boom$"):
        runs.run_all(cases, cache, 1, world=TwoRanks(0, other="ValueError: boom"))
    assert ran == [0, 2, 4]                              # its own share, then the raise

    def fails(case):
        raise ValueError(f"run {case['grid']['n']} blew up")
    monkeypatch.setattr(runs, "run_final_state", fails)
    cache.clear()
    with pytest.raises(ValueError, match=r"^run 1 blew up$"):   # its own error, as it was
        runs.run_all(cases, cache, 1, world=TwoRanks(1))
