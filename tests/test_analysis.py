"""Each analysis script as it is (the sizes docs/results.md reports): it runs, writes its netCDF
and PNG, and every number results.md prints of it holds at the precision printed."""
import math
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import inthydro

ANALYSIS = Path(__file__).resolve().parent.parent / "analysis"
SCRIPTS = ["eq6_operator", "dispersion", "r0_convergence", "eq45_window", "lattice_vs_continuum",
           "aliasing", "conservation", "structure_factors", "sph_forms"]


def printed(value, text):
    """``value`` rounds to ``text`` at the precision ``text`` is printed with (digits after the
    point, or significant digits in e-notation)."""
    if "e" in text:
        mantissa, exponent = text.split("e")
        digits = len(mantissa.split(".")[1]) if "." in mantissa else 0
        return f"{value:.{digits}e}" == f"{float(text):.{digits}e}"
    digits = len(text.split(".")[1]) if "." in text else 0
    return f"{value:.{digits}f}" == text


#: the scripts' order of launch: the longest first, so that the cores finish together
LONGEST_FIRST = ["r0_convergence", "eq45_window", "aliasing", "structure_factors", "conservation",
                 "sph_forms", "lattice_vs_continuum", "dispersion", "eq6_operator"]


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """Every script run once, as many at a time as the process may use cores, each on one
    thread (their results do not depend on either)."""
    out = tmp_path_factory.mktemp("analysis")
    env = dict(os.environ, INTHYDRO_THREADS="1")

    def run(name):
        return subprocess.run([sys.executable, str(ANALYSIS / f"{name}.py"), "--out", str(out)],
                              capture_output=True, text=True, env=env)

    order = LONGEST_FIRST + [name for name in SCRIPTS if name not in LONGEST_FIRST]
    with ThreadPoolExecutor(max_workers=max(1, len(os.sched_getaffinity(0)))) as pool:
        runs = dict(zip(order, pool.map(run, order)))
    done = {}
    for name in SCRIPTS:
        assert runs[name].returncode == 0, runs[name].stderr
        done[name] = (out / f"{name}.nc", out / f"{name}.png", runs[name].stdout)
    return done


def data(results, name):
    return xr.open_dataset(results[name][0])


def test_printed_compares_at_the_printed_precision():
    assert printed(1.9054, "1.905") and not printed(1.9054, "1.906")
    assert printed(1.443e-6, "1.44e-6") and not printed(1.443e-6, "1.4e-5")
    assert printed(0.9994, "0.999") and printed(2.0, "2")


@pytest.mark.parametrize("name", SCRIPTS)
def test_script_writes_its_dataset_and_figure(results, name):
    nc, png, said = results[name]
    assert f"wrote {nc} and {png}" in said
    assert png.stat().st_size > 10_000
    with xr.open_dataset(nc) as ds:
        assert ds.attrs["title"]


def test_eq6_measured_c2_matches_the_moments(results):
    with data(results, "eq6_operator") as ds:
        assert set(ds.kernel.values) == set(inthydro.kernels()) - {"spectral"}
        rel = np.abs(ds.relative_difference)
        assert printed(float(rel.max()), "1.44e-6")
        assert rel.sel(kernel="exponential", d=1) == rel.max()
        assert float(rel.drop_sel(kernel="exponential").max()) < 1e-9
        listed = {"exponential": ("1", "0.5", "0.3333"), "gaussian": ("0.25",) * 3,
                  "cubic-spline": ("0.04167", "0.03954", "0.0375"),
                  "quintic-spline": ("0.02778", "0.02684", "0.02593"),
                  "wendland-c2": ("0.04762", "0.03472", "0.03333"),
                  "wendland-c4": ("0.03333", "0.02652", "0.02564"),
                  "wendland-c6": ("0.02564", "0.02143", "0.02083")}
        for kernel, values in listed.items():
            for d, text in zip((1, 2, 3), values):
                assert printed(float(ds.c2_measured.sel(kernel=kernel, d=d)), text), (kernel, d)


def test_dispersion_peaks_zeros_and_lobes(results):
    with data(results, "dispersion") as ds:
        peaks = {"cubic-spline": ("2.13", "3.48"), "quintic-spline": ("2.60", "4.25"),
                 "wendland-c2": ("2.28", "3.73"), "wendland-c4": ("2.61", "4.28"),
                 "wendland-c6": ("2.91", "4.78"), "gaussian": ("0.858", "1.43")}
        for kernel, (height, at) in peaks.items():
            assert printed(float(ds.k_eff_max.sel(kernel=kernel, d=2)), height), kernel
            assert printed(float(ds.k_at_max.sel(kernel=kernel, d=2)), at), kernel
        exp = ds.k_eff.sel(kernel="exponential")
        assert printed(float(exp.sel(d=2)[-1]), "0.999") and printed(float(exp.sel(d=3)[-1]), "1.54")
        assert np.all(np.diff(exp.sel(d=2).values) > 0) and np.all(np.diff(exp.sel(d=3).values) > 0)
        assert float(ds.k_eff_max.sel(kernel="exponential", d=1)) == pytest.approx(0.5, abs=1e-12)
        assert float(ds.k_at_max.sel(kernel="exponential", d=1)) == pytest.approx(1.0, abs=0.0125)
        speed = ds.phase_speed.sel(kernel="gaussian", d=2)
        assert printed(float(speed[0]), "0.9998") and float(speed[-1]) < 1e-90
        zeros = {("cubic-spline", 1): "12.566", ("quintic-spline", 1): "18.850",
                 ("cubic-spline", 2): "11.384", ("quintic-spline", 2): "16.745",
                 ("cubic-spline", 3): "12.566", ("quintic-spline", 3): "18.844"}
        for (kernel, d), text in zeros.items():
            assert printed(float(ds.first_zero.sel(kernel=kernel, d=d)), text), (kernel, d)
        assert float(ds.first_zero.sel(kernel="cubic-spline", d=1)) == pytest.approx(4 * np.pi, abs=1e-3)
        assert printed(float(ds.lobe_min.sel(kernel="cubic-spline", d=2)), "-6.4e-4")
        assert printed(float(ds.lobe_at.sel(kernel="cubic-spline", d=2)), "14.70")
        assert printed(float(ds.lobe_min.sel(kernel="quintic-spline", d=2)), "-2.5e-5")
        assert printed(float(ds.lobe_at.sel(kernel="quintic-spline", d=2)), "22.88")
        positive = ["gaussian", "exponential", "wendland-c2", "wendland-c4", "wendland-c6"]
        assert np.isnan(ds.first_zero.sel(kernel=positive)).all()
        assert np.isnan(ds.lobe_min.sel(kernel=positive)).all()
        frozen = ds.grid_has_frozen_mode
        # none at r0/dx <= 2 but Lucy's in 3D, whose f̂ changes sign at 9.558 < 2√3 π
        assert frozen.drop_sel(kernel="lucy").sel(r0_over_dx=[1.0, 2.0]).sum() == 0
        for d, expected in ((1, [0, 0, 0, 0]), (2, [0, 0, 1, 1]), (3, [0, 1, 1, 1])):
            assert list(frozen.sel(kernel="lucy", d=d).values) == expected, d
        assert printed(float(ds.first_zero.sel(kernel="lucy", d=2)), "15.79")
        assert printed(float(ds.first_zero.sel(kernel="lucy", d=3)), "9.558")
        assert printed(float(ds.lobe_min.sel(kernel="lucy", d=3)), "-1.7e-3")
        assert printed(float(ds.lobe_at.sel(kernel="lucy", d=3)), "10.23")
        assert printed(float(ds.grid_max_kr0.sel(d=3, r0_over_dx=2.0)), "10.88")
        for kernel in ("cubic-spline", "quintic-spline"):
            assert list(frozen.sel(kernel=kernel, d=1).values) == [0, 0, 0, 1]
            for d in (2, 3):
                assert list(frozen.sel(kernel=kernel, d=d).values) == [0, 0, 1, 1]
        assert frozen.sel(kernel=positive).sum() == 0
        assert 11.384 / (np.sqrt(2) * np.pi) == pytest.approx(2.6, abs=0.05)   # the 2D diagonal


def test_r0_convergence_orders_and_the_c2_constant(results):
    with data(results, "r0_convergence") as ds:
        tg, kh = ds.sel(flow="taylor_green"), ds.sel(flow="kelvin_helmholtz")
        orders = dict(zip(tg.kernel.values, tg["order_r0_l2_vx"].values))
        assert printed(orders["exponential"], "1.905") and printed(orders["gaussian"], "1.996")
        for kernel in ("cubic-spline", "quintic-spline", "wendland-c2", "wendland-c4", "wendland-c6",
                       "lucy"):
            assert printed(orders[kernel], "2.001"), kernel
        q = tg["cells_per_r0"].values
        assert printed(q[0], "1.02") and printed(q[-1], "0.13")
        scaled = tg["scaled_error"].isel(r0_index=-1).values
        assert printed(scaled.min(), "0.0742") and printed(scaled.max(), "0.0745")
        assert scaled.max() / scaled.min() - 1 < 0.003 + 0.0005
        kh_orders = kh["order_r0_l2_vx"].values
        assert printed(kh_orders.min(), "1.945") and printed(kh_orders.max(), "1.990")
        assert kh.kernel.values[kh_orders.argmin()] == "exponential"
        assert kh.kernel.values[kh_orders.argmax()] == "lucy"
        assert len(kh.kernel) == 8    # "all eight kernels"
        q = kh["cells_per_r0"].values
        assert printed(q[0], "0.64") and printed(q[-1], "0.08")
        at = kh["scaled_error"].isel(r0_index=2).values
        assert printed(at.min(), "37.72") and printed(at.max(), "38.13")
        assert printed(100 * (at.max() / at.min() - 1), "1.1")
        compact = [k for k in kh.kernel.values if k not in ("exponential", "gaussian")]
        last = kh["scaled_error"].sel(kernel=compact)
        rise = 100 * (last.isel(r0_index=-1) / last.isel(r0_index=-2) - 1)
        assert printed(float(rise.max()), "8.4") and float(rise.min()) > 0
        small = kh["error_l2_vx"].sel(kernel=compact).isel(r0_index=-1)
        assert printed(float(small.min()), "1.4e-6")


def test_eq45_window_orders(results):
    with data(results, "eq45_window") as ds:
        r0 = ds.r0.values
        assert printed(r0.max(), "0.79") and printed(r0.min(), "0.098")
        table = {"gaussian": ("1.85", "1.70", "1.85", "1.70"),
                 "wendland-c4": ("2.00", "1.98", "0.06", "1.87"),
                 "exponential": ("1.53", "1.19", "0.45", "0.91")}
        for kernel, texts in table.items():
            got = [float(ds.order.sel(kernel=kernel, quadrature=q, cells_per_r0=c))
                   for q in ("continuum", "lattice") for c in (2.0, 4.0)]
            assert all(printed(g, t) for g, t in zip(got, texts)), (kernel, got)
        floor = ds.error_l2_vx.sel(kernel="wendland-c4", quadrature="lattice", cells_per_r0=2.0)
        assert all(printed(float(e), "2e-3") for e in floor)
        gauss = ds.error_l2_vx.sel(kernel="gaussian")
        np.testing.assert_allclose(gauss.sel(quadrature="lattice"), gauss.sel(quadrature="continuum"),
                                   rtol=1e-3)


def test_lattice_map_orders_follow_the_kernel_smoothness(results):
    """(Δx/r0)^(α+d) in 2D, |x|^α the non-analytic term of f: exponential (f ∝ e^(-r)/r, α = -1:
    order 1), Wendland C4 (α = 5: order 7), gaussian faster than any power."""
    with data(results, "lattice_vs_continuum") as ds:
        order = ds.quadrature_order
        assert printed(float(order.sel(kernel="exponential")), "1.00")
        assert printed(float(order.sel(kernel="wendland-c4")), "6.81")
        assert printed(float(order.sel(kernel="gaussian")), "37.5")
        total = ds.total_error.sel(kernel="gaussian")
        assert printed(float(total.isel(dx_over_r0=0, r0_over_l=0)), "9.9e-4")
        i = int(np.argmin(np.abs(ds.r0_over_l.values - 0.034)))
        assert printed(float(ds.r0_over_l[i]), "0.034")
        assert printed(float(total.isel(dx_over_r0=0, r0_over_l=i)), "1.1e-2")
        assert float(total.isel(dx_over_r0=-1, r0_over_l=0)) > 0.1
        assert float(total.isel(dx_over_r0=0, r0_over_l=-1)) > 0.1
        quad = ds.quadrature_error.sel(kernel="gaussian")
        inside = quad.isel(dx_over_r0=np.nonzero(ds.dx_over_r0.values < 0.5)[0],
                           r0_over_l=np.nonzero(ds.r0_over_l.values < 0.5)[0])
        assert float(inside.max()) < 1e-8
        exp = ds.quadrature_error.sel(kernel="exponential").isel(r0_over_l=0) / ds.dx_over_r0
        assert printed(float(exp.isel(dx_over_r0=0)), "0.31")


def test_lattice_sum_agrees_with_the_interpolants_lattice_multiplier(results):
    """The script's direct infinite-lattice sum against the package's FFT path on a box much
    larger than the gaussian's reach."""
    sys.path.insert(0, str(ANALYSIS))
    from lattice_vs_continuum import lattice_multiplier

    grid = inthydro.Grid((96, 96), 24.0)            # Δx = 0.25 = r0 / 4, box 24 r0
    I = inthydro.Interpolant(grid, inthydro.kernel("gaussian", 1.0), "lattice")
    m = I.multiplier[0].imag[3, 0]                  # k = 2π·3/24 along x
    k = 2 * np.pi * 3 / 24
    assert lattice_multiplier(inthydro.kernel("gaussian", 1.0), 0.25, np.array([k]))[0] == \
        pytest.approx(m, rel=1e-12)


def test_aliasing_residuals(results):
    with data(results, "aliasing") as ds:
        band = ds.band_residual
        assert band.sizes["seed"] == 8
        for a, low, high in ((0.1, "0.35", "0.43"), (0.3, "0.76", "1.23")):
            row = 100 * band.sel(amplitude=a)
            assert printed(float(row.min()), low) and printed(float(row.max()), high), a
        residual = ds.case_residual
        assert float(residual.sel(case=["sound_wave_1d", "vdw_sound_wave_1d", "shear_wave_2d"]).max()) < 1e-10
        assert float(residual.sel(case="taylor_green_2d", dealias=False)) < 1e-10
        listed = {"taylor_green_2d": (None, "1.1e-9"), "taylor_green_3d": ("2.7e-9", "1.0e-7"),
                  "heat_pulse_2d": ("6.3e-9", "4.2e-7"), "kelvin_helmholtz_2d": ("4.8e-3", "1.0e-2")}
        for case, texts in listed.items():
            for dealias, text in zip((False, True), texts):
                got = float(residual.sel(case=case, dealias=dealias))
                assert text is None or printed(got, text), (case, dealias, got)
        resolved = ["taylor_green_2d", "taylor_green_3d", "heat_pulse_2d"]
        assert np.all(ds.case_residual.sel(case=resolved, dealias=True).values >
                      ds.case_residual.sel(case=resolved, dealias=False).values)


def test_conservation_drift_is_round_off(results):
    with data(results, "conservation") as ds:
        assert ds.sizes["step"] == 101 and int(ds.step[-1]) == 3000
        assert float(ds.max_drift.max()) < 1e-15
        eps = np.finfo(float).eps
        assert np.all(ds.drift.max(("quadrature", "quantity")).values[1:]
                      <= eps * np.sqrt(ds.step.values[1:]))
        assert list(ds.quadrature.values) == ["continuum", "lattice"]
        assert math.isfinite(float(ds.max_drift.min()))


def test_structure_factors_static_flat_and_the_smoothed_lines(results):
    with data(results, "structure_factors") as ds:
        relaxed = ds.relaxed.values.astype(bool)
        used = np.broadcast_to(relaxed[:, None, :], ds.static_z.shape)
        assert int(used.sum()) == 276
        largest = float(np.abs(ds.static_z.values[used]).max())
        assert printed(largest, "3.36")
        assert printed(1 - (1 - math.erfc(largest / math.sqrt(2))) ** 276, "0.19")
        assert printed(float(ds.static_ratio.values[used].mean()), "0.9989")
        gauss = ds.relaxed.sel(model="gaussian").values.astype(bool)
        assert int((~gauss).sum()) == 15 and printed(float(ds.k.values[gauss].max()), "6.09")
        assert not np.any(gauss[np.argmin(gauss):])           # the unrelaxed ones are the last
        assert relaxed[[0, 2, 3]].all()
        assert printed(float(inthydro.kernel("gaussian", 0.42).fhat(np.array([20.0]), 2)[0]), "2e-8")
        assert [printed(float(f), t) for f, t in zip(ds.fhat.values, ("0.80", "0.64", "0.33"))] == [True] * 3
        table = {5: ("2.311", "0.003", "2.316", "2.887", "0.139", "0.002", "0.139", "0.217",
                     "0.127", "0.004", "0.129", "0.200", "0.66", "0.02"),
                 10: ("2.629", "0.003", "2.627", "4.082", "0.178", "0.003", "0.179", "0.433",
                      "0.175", "0.006", "0.166", "0.400", "0.67", "0.02"),
                 25: ("2.140", "0.002", "2.143", "6.455", "0.121", "0.002", "0.119", "1.083",
                      "0.109", "0.004", "0.110", "1.000", "0.68", "0.02")}
        for k2, texts in table.items():
            row = ds.sel(k2=k2)
            got = []
            for line in ("frequency", "damping", "thermal"):
                got += [row.fitted.sel(line=line), row.fitted_stderr.sel(line=line),
                        row.hydrodynamic.sel(line=line), row.unsmoothed.sel(line=line)]
            got += [row.fitted.sel(line="ratio"), row.fitted_stderr.sel(line="ratio")]
            assert all(printed(float(g), t) for g, t in zip(got, texts)), (k2, got)
            assert printed(float(row.hydrodynamic.sel(line="ratio")), "0.667")
        assert printed(float(np.abs(ds.z_hydrodynamic).max()), "1.8")
        width_and_place = ds.z_unsmoothed.sel(line=["thermal", "frequency", "damping"])
        assert printed(float(np.abs(width_and_place).min()), "19")
        assert int(np.argmin(np.abs(width_and_place.values))) == 0         # the central width, |k|² = 5
        position = np.abs(ds.z_unsmoothed.sel(line="frequency"))
        assert printed(float(position.min()), "227") and printed(float(position.max()), "2155")
        diff = ds.exact - ds.hydrodynamic
        assert printed(float(100 * np.abs(diff / ds.hydrodynamic).sel(line="frequency").max()), "0.17")
        widths = np.abs(diff / ds.fitted_stderr).sel(line=["thermal", "damping"])
        assert float(widths.max()) < 0.05
        assert printed(float(np.abs(diff / ds.fitted_stderr).sel(line="ratio").max()), "0.45")
        assert printed(float(ds.exact.sel(line="S")[0]), "1e-4")
def test_sph_forms_orders_constants_and_the_monaghan_limit(results):
    with data(results, "sph_forms") as ds:
        tg, kh = ds.sel(flow="taylor_green"), ds.sel(flow="kelvin_helmholtz")
        ns = lambda s, form, i: float(s.error_ns.sel(form=form).isel(r0=i))  # noqa: E731
        assert printed(ns(tg, "sym-cont-morris", 0), "4.63e-3")
        assert printed(ns(tg, "paper", 0), "7.67e-3")
        assert printed(float(tg.error_paper.sel(form="sym-cont-morris").isel(r0=0)), "5.89e-3")
        assert printed(abs(ns(tg, "sop-cont-morris", 0) - ns(tg, "sym-cont-morris", 0)), "1.5e-6")
        assert printed(ns(tg, "sym-sum-morris", 0), "7.56e-3")
        assert printed(float(tg.order.sel(form="sym-cont-morris")), "2.05")
        assert printed(float(tg.constant.sel(form="sym-cont-morris")), "0.757")
        assert printed(float(tg.order.sel(form="paper")), "1.96")
        assert printed(float(tg.constant.sel(form="paper")), "2.10")
        assert printed(float(tg.error_limit.sel(form="sym-cont-morris")), "2.15e-5")
        for i, text in enumerate(("2.69e-2", "3.74e-2", "4.84e-2")):
            assert printed(ns(tg, "sym-cont-monaghan", i), text)
        assert printed(float(tg.error_inviscid), "5.36e-2")
        assert printed(ns(tg, "sym-cont-monaghan", 0) / float(tg.error_inviscid), "0.5")
        assert printed(ns(kh, "sym-cont-morris", 0), "1.09e-4")
        assert printed(ns(kh, "paper", 0), "9.26e-4")
        assert printed(ns(kh, "paper", 0) / ns(kh, "sym-cont-morris", 0), "8.5")
        assert printed(float(kh.order.sel(form="sym-cont-morris")), "2.02")
        assert printed(float(kh.error_own.sel(form="sym-cont-morris").isel(r0=2)), "6.02e-6")
        assert printed(ns(kh, "sym-cont-morris", 2), "1.15e-5")
        assert printed(float(kh.error_limit.sel(form="sym-cont-morris")), "9.75e-6")


RECORDS = ANALYSIS / "records"


def test_structure_errors_record_and_what_results_md_says_of_it():
    """The committed record of analysis/structure_errors.py (200 seeds of the shipped case): the
    numbers docs/results.md prints of it, and two of its seeds re-derived bit for bit (the script
    as it is, on this code)."""
    sys.path.insert(0, str(ANALYSIS))
    try:
        import structure_errors
    finally:
        sys.path.remove(str(ANALYSIS))
    with xr.open_dataset(RECORDS / "structure_errors.nc") as ds:
        ds = ds.load()
    for seed in (100, 257):
        values, _ = structure_errors.seed_values(seed)
        row = ds.sel(seed=seed)
        for v, name in zip(values, ("S", "stderr", "tau", "window", "flag")):
            np.testing.assert_allclose(v, row[name].values, rtol=1e-12, atol=0, err_msg=name)
    r, z2, flagged = ds.run_over_tau.values, ds.z.values ** 2, ds.flag.values > 0
    assert ds.seed.size == 200 and int(ds.attrs["frames"]) == 1001
    assert printed(float(ds.tau_exact.min()), "2.1") and printed(float(ds.tau_exact.max()), "17.9")
    assert printed(float(r.min()), "56") and printed(float(r.max()), "471")
    ratio = ds.tau_ratio_median.values
    mean_ratio = ds.tau.mean("seed").values / ds.tau_exact.values
    u2 = ds.u.values ** 2
    student = (1 / (2 * u2)) / (1 / (2 * u2) - 2)
    zu2 = ds.z_uncorrected.values ** 2
    assert [int(m) for m in ds.independent_modes.values] == [4, 6, 8, 16, 14, 10, 2]
    for sel, count, zvar, err, expected, uncorr, share, tau_lo, tau_hi in (
            (r >= 250, 11, "1.06", "0.03", "1.01", "1.11", "0", "0.95", "1.00"),
            (r < 170, 11, "1.35", "0.05", "1.15", "1.56", "11", "0.81", "0.93")):
        m = np.broadcast_to(sel, z2.shape)
        assert int(sel.sum()) == count
        assert printed(float(z2[m].mean()), zvar)
        assert printed(float(z2[m].std() / math.sqrt(z2[m].size)), err)
        assert printed(float(student[m].mean()), expected)
        assert printed(float(zu2[m].mean()), uncorr)
        assert printed(100 * float(flagged[m].mean()), share)
        assert printed(float(ratio[sel].min()), tau_lo) and printed(float(ratio[sel].max()), tau_hi)
    well = np.broadcast_to(r >= 250, z2.shape)
    above = z2[well] - student[well]
    assert printed(float(above.mean() / (above.std() / math.sqrt(above.size))), "1.4")
    assert printed(float(zu2[well].std() / math.sqrt(zu2[well].size)), "0.03")
    slow = np.broadcast_to(r < 170, z2.shape)
    excess = z2[slow] - student[slow]
    assert printed(float(excess.mean()), "0.20") and printed(float(excess.std() / math.sqrt(excess.size)), "0.05")
    assert printed(float(zu2[slow].std() / math.sqrt(zu2[slow].size)), "0.06")
    assert printed(float(mean_ratio[r < 170].min()), "0.94") and printed(float(mean_ratio[r < 170].max()), "1.03")
    assert printed(float(z2[slow & ~flagged].mean()), "1.44")
    for j, kk, zvar, err, expected, lo, hi in ((6, "7.07", "1.58", "0.11", "1.31", "56", "74"),
                                              (0, "1.21", "1.32", "0.07", "1.09", "85", "143")):
        assert printed(float(ds.k.values[j]), kk)
        assert printed(float(z2[:, :, j].mean()), zvar)
        assert printed(float(z2[:, :, j].std() / math.sqrt(z2[:, :, j].size)), err)
        assert printed(float(student[:, :, j].mean()), expected)
        assert printed(float(r[:, j].min()), lo) and printed(float(r[:, j].max()), hi)
    corr = [np.corrcoef(ds.S.values[:, i, j], ds.stderr.values[:, i, j])[0, 1]
            for i in range(ds.field.size) for j in range(ds.k.size)]
    assert printed(min(corr), "0.42") and printed(max(corr), "0.62")
    assert sorted({round(float(k), 2) for k in ds.k.values[(r < 170).any(axis=0)]}) == [1.21, 6.03, 7.07]
    # the errors judged as relative, with the exact error, and the error's own scatter
    ratio2 = (ds.stderr_exact.values[None] / ds.stderr.values) ** 2
    rel = ds.stderr.values / ds.stderr_exact.values[None]
    zl2, zx2, zz = ds.z_log.values ** 2, ds.z_exact.values ** 2, np.abs(ds.z.values)
    for sel, zlog, zex, q2, corr_q, scatter, low, cover1, cover2 in (
            (well, ("1.05", "0.03"), ("1.01", "0.03"), "1.03", "0.07", "2.18", "0.7", ("68.0", "1.0"), ("94.4", "0.5")),
            (slow, ("1.31", "0.05"), ("1.09", "0.04"), "1.27", "-0.02", "2.91", "0.9", ("65.5", "1.0"), ("92.1", "0.6"))):
        size = math.sqrt(sel.sum())
        assert printed(float(zl2[sel].mean()), zlog[0]) and printed(float(zl2[sel].std() / size), zlog[1])
        assert printed(float(zx2[sel].mean()), zex[0]) and printed(float(zx2[sel].std() / size), zex[1])
        assert printed(float(ratio2[sel].mean()), q2)
        assert printed(float(np.corrcoef(zx2[sel], ratio2[sel])[0, 1]), corr_q)
        assert printed(float(rel[sel].var() / u2[sel].mean()), scatter)
        assert printed(100 * (1 - float(rel[sel].mean())), low)
        for c, (pct, err) in ((1, cover1), (2, cover2)):
            p = float((zz[sel] < c).mean())
            assert printed(100 * p, pct) and printed(100 * math.sqrt(p * (1 - p) / sel.sum()), err)
    assert printed(100 * math.erf(1 / math.sqrt(2)), "68.3") and printed(100 * math.erf(math.sqrt(2)), "95.4")
    assert printed(math.sqrt(2.18), "1.5") and printed(math.sqrt(2.91), "1.7")
    assert printed(math.sqrt(float(z2[slow].mean())), "1.16")
    assert printed(100 * (1 - 1 / math.sqrt(float(z2[slow].mean()))), "14")
    share = (ds.flag.values > 0).mean(axis=0)
    assert printed(float(share[:, 6].min()), "0.25") and printed(float(share[:, 6].max()), "0.40")
    assert float(share[:, :6].max()) <= 0.01
    with xr.open_dataset(RECORDS / "structure_errors_t2000.nc") as long:
        long = long.load()
    assert long.seed.size == 50 and int(long.attrs["frames"]) == 4001 and float(long.attrs["t_end"]) == 2000
    slow_k = np.isin(np.round(long.k.values, 2), [1.21, 6.03, 7.07])
    rl = long.run_over_tau.values[:, slow_k]
    assert printed(float(rl.min()), "224") and printed(float(rl.max()), "682")
    on = np.broadcast_to(slow_k, long.z.shape)
    q_long = ((long.stderr_exact.values[None] / long.stderr.values) ** 2)[on]
    assert printed(float(q_long.mean()), "1.085") and printed(float(q_long.std() / math.sqrt(q_long.size)), "0.013")
    assert not (long.flag.values[on] > 0).any()
    zl = long.z.values[on] ** 2
    assert printed(float(zl.mean()), "1.24") and printed(float(zl.std() / math.sqrt(zl.size)), "0.09")
    excess, excess_long, excess_well = ratio2[slow].mean() - 1, q_long.mean() - 1, ratio2[well].mean() - 1
    assert printed(float(excess / excess_long), "3.1") and printed(float(excess_well), "0.033")
    t_same = 2000 * excess_long / excess_well
    assert printed(t_same / 100, "51") and printed((2 * t_same + 1) / 1e4, "1")
    assert printed(float((2 * t_same + 1) / ds.tau_exact.values.max()) / 10, "57")
