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

from helpers import printed

ANALYSIS = Path(__file__).resolve().parent.parent / "analysis"
SCRIPTS = ["eq6_operator", "dispersion", "r0_convergence", "eq45_window", "lattice_vs_continuum",
           "aliasing", "conservation", "structure_factors", "sph_forms"]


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
                  "quartic-spline": ("0.03333", "0.03198", "0.03067"),
                  "quintic-spline": ("0.02778", "0.02684", "0.02593"),
                  "wendland-c2": ("0.04762", "0.03472", "0.03333"),
                  "wendland-c4": ("0.03333", "0.02652", "0.02564"),
                  "wendland-c6": ("0.02564", "0.02143", "0.02083")}
        for kernel, values in listed.items():
            for d, text in zip((1, 2, 3), values):
                assert printed(float(ds.c2_measured.sel(kernel=kernel, d=d)), text), (kernel, d)


def test_dispersion_peaks_zeros_and_lobes(results):
    with data(results, "dispersion") as ds:
        peaks = {"cubic-spline": ("2.13", "3.48"), "quartic-spline": ("2.37", "3.88"),
                 "quintic-spline": ("2.60", "4.25"),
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
                 ("cubic-spline", 3): "12.566", ("quintic-spline", 3): "18.850",
                 ("quartic-spline", 1): "15.708", ("quartic-spline", 2): "20.891",
                 ("quartic-spline", 3): "15.708"}
        for (kernel, d), text in zeros.items():
            assert printed(float(ds.first_zero.sel(kernel=kernel, d=d)), text), (kernel, d)
        assert float(ds.first_zero.sel(kernel="cubic-spline", d=1)) == pytest.approx(4 * np.pi, abs=1e-3)
        assert printed(float(ds.lobe_min.sel(kernel="cubic-spline", d=2)), "-6.4e-4")
        assert printed(float(ds.lobe_at.sel(kernel="cubic-spline", d=2)), "14.70")
        assert printed(float(ds.lobe_min.sel(kernel="quintic-spline", d=2)), "-2.5e-5")
        assert printed(float(ds.lobe_at.sel(kernel="quintic-spline", d=2)), "22.88")
        # sinc⁵ changes sign in 1D (5π), sinc⁴ and sinc⁶ only touch zero there
        assert float(ds.first_zero.sel(kernel="quartic-spline", d=1)) == pytest.approx(5 * np.pi, abs=1e-3)
        assert printed(float(ds.lobe_min.sel(kernel="quartic-spline", d=1)), "-4.8e-4")
        assert printed(float(ds.lobe_at.sel(kernel="quartic-spline", d=1)), "22.465")
        assert np.isnan(ds.lobe_min.sel(kernel=["cubic-spline", "quintic-spline"], d=1)).all()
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
        for d, expected in ((1, [0, 0, 0, 1]), (2, [0, 0, 0, 1]), (3, [0, 0, 1, 1])):
            assert list(frozen.sel(kernel="quartic-spline", d=d).values) == expected, d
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
        assert len(kh.kernel) == 9    # "all nine kernels"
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
        assert printed(largest, "3.09")
        assert printed(1 - (1 - math.erfc(largest / math.sqrt(2))) ** 276, "0.42")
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
        assert printed(float(np.abs(ds.z_hydrodynamic).max()), "1.7")
        width_and_place = ds.z_unsmoothed.sel(line=["thermal", "frequency", "damping"])
        assert printed(float(np.abs(width_and_place).min()), "19")
        assert int(np.argmin(np.abs(width_and_place.values))) == 0         # the central width, |k|² = 5
        position = np.abs(ds.z_unsmoothed.sel(line="frequency"))
        assert printed(float(position.min()), "227") and printed(float(position.max()), "2154")
        diff = ds.exact - ds.hydrodynamic
        assert printed(float(100 * np.abs(diff / ds.hydrodynamic).sel(line="frequency").max()), "0.17")
        widths = np.abs(diff / ds.fitted_stderr).sel(line=["thermal", "damping"])
        assert float(widths.max()) < 0.05
        assert printed(float(np.abs(diff / ds.fitted_stderr).sel(line="ratio").max()), "0.45")
        assert printed(float(ds.exact.sel(line="S")[0]), "1e-6")   # k_B: S_rho_rho = rho0 k_B T0/c_T^2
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


def _coverage(ds, slow_k=(1.21, 6.03, 7.07)):
    """Per group of shell values (all, the slow shells, the others): the z-scores' variance and
    the exact-error z-scores' (with sampling errors over the seeds: a seed's 28 values are not
    independent), their paired difference, the Student expectation 1 + 4u², the error's own
    relative scatter over the seeds against its mean 4u² (per value, averaged), the coverage at 1 and 2 errors and the share flagged."""
    z2, zx2 = ds.z.values ** 2, ds.z_exact.values ** 2
    slow = np.broadcast_to(np.isin(np.round(ds.k.values, 2), slow_k), z2.shape[1:])
    q = (ds.stderr.values / ds.stderr_exact.values[None]) ** 2
    u4 = 4 * ds.u.values ** 2
    out = {}
    for name, sel in (("all", np.ones_like(slow)), ("slow", slow), ("other", ~slow)):
        seeds = z2.shape[0]
        per, perx = z2[:, sel].mean(axis=1), zx2[:, sel].mean(axis=1)
        out[name] = dict(
            z=(per.mean(), per.std() / math.sqrt(seeds)),
            z_exact=(perx.mean(), perx.std() / math.sqrt(seeds)),
            diff=((per - perx).mean(), (per - perx).std() / math.sqrt(seeds)),
            expected=(1 + u4[:, sel]).mean(),
            scatter=(q[:, sel].var(axis=0) / u4[:, sel].mean(axis=0)).mean(),
            cover1=(np.abs(ds.z.values[:, sel]) < 1).mean(),
            cover2=(np.abs(ds.z.values[:, sel]) < 2).mean(),
            flagged=(ds.flag.values[:, sel] > 0).mean(),
            run=(float(ds.run_over_tau.values[sel].min()), float(ds.run_over_tau.values[sel].max())))
    return out


def test_structure_errors_record_and_what_results_md_says_of_it():
    """The committed records of analysis/structure_errors.py (800 seeds of the shipped case at
    t = 2000, and at t = 500; and at the case's former k_B = 1e-4 with the Markov errors and
    with Sokal's window, t = 2000 and 500): the numbers docs/results.md prints of them, and two
    of the shipped record's seeds re-derived bit for bit (the script as it is, on this code)."""
    sys.path.insert(0, str(ANALYSIS))
    try:
        import structure_errors
    finally:
        sys.path.remove(str(ANALYSIS))
    with xr.open_dataset(RECORDS / "structure_errors.nc") as ds:
        ds = ds.load()
    with xr.open_dataset(RECORDS / "structure_errors_t500.nc") as short:
        short = short.load()
    for seed in (100, 857):
        values, _ = structure_errors.seed_values(seed)
        row = ds.sel(seed=seed)
        for v, name in zip(values, ("S", "stderr", "tau", "window", "flag", "u")):
            np.testing.assert_allclose(v, row[name].values, rtol=1e-12, atol=0, err_msg=name)
    assert ds.seed.size == short.seed.size == 800
    assert int(ds.attrs["frames"]) == 4001 and int(short.attrs["frames"]) == 1001
    assert [int(m) for m in ds.independent_modes.values] == [4, 6, 8, 16, 14, 10, 2]
    assert printed(float(ds.tau_exact.min()), "2.1") and printed(float(ds.tau_exact.max()), "17.9")
    assert ds.attrs["errors"] == short.attrs["errors"] == "markov"
    assert float(ds.attrs["boltzmann"]) == float(short.attrs["boltzmann"]) == 1e-6
    long, brief = _coverage(ds), _coverage(short)
    a, slow, other = long["all"], long["slow"], long["other"]
    # the shipped case (k_B = 1e-6, Markov errors): z variance 1 within its sampling error
    assert printed(a["z"][0], "1.014") and printed(a["z"][1], "0.013")
    assert abs(a["z"][0] - 1) < 2 * a["z"][1]
    assert printed(a["z_exact"][0], "1.004") and printed(a["z_exact"][1], "0.013")
    assert printed(a["diff"][0], "0.010") and printed(a["diff"][1], "0.004")
    assert printed(a["expected"] - 1, "0.011") and printed(a["scatter"], "1.05")
    assert printed(100 * a["cover1"], "68.6") and printed(100 * a["cover2"], "95.3")
    assert printed(100 * math.erf(1 / math.sqrt(2)), "68.3") and printed(100 * math.erf(math.sqrt(2)), "95.4")
    assert printed(100 * a["flagged"], "0.01")
    assert (ds.flag.values > 0).sum() == (ds.flag.values[:, :, 6] > 0).sum() > 0   # |k| = 7.07 only
    assert printed(float(ds.k.values[6]), "7.07")
    assert printed(slow["run"][0], "224") and printed(slow["run"][1], "682")
    assert printed(float(ds.run_over_tau.max()), "1882")
    assert printed(slow["z"][0], "1.020") and printed(slow["z"][1], "0.021")
    assert abs(slow["z"][0] - 1) < 2 * slow["z"][1]
    assert printed(slow["z_exact"][0], "0.998") and printed(slow["z_exact"][1], "0.020")
    assert printed(slow["diff"][0], "0.023") and printed(slow["diff"][1], "0.009")
    assert printed(slow["expected"] - 1, "0.023") and printed(slow["scatter"], "1.10")
    assert printed(other["z"][0], "1.010") and printed(other["z"][1], "0.016")
    per_field = (ds.z.values ** 2).mean(axis=2)                    # (seed, field)
    fields = list(ds.field.values)
    T, rho = fields.index("T"), fields.index("rho")
    assert printed(float(per_field[:, T].mean()), "1.033")
    assert printed(float(per_field[:, T].std() / math.sqrt(800)), "0.021")
    r2 = (ds.stderr.values / ds.stderr_exact.values[None]) ** 2
    assert printed(100 * (r2.mean() - 1), "0.6")
    # the case's former k_B = 1e-4, Markov and Sokal's window on the same seeds
    former = xr.open_dataset(RECORDS / "structure_errors_kB0.0001.nc").load()
    window = xr.open_dataset(RECORDS / "structure_errors_kB0.0001_window.nc").load()
    window_t500 = xr.open_dataset(RECORDS / "structure_errors_kB0.0001_t500_window.nc").load()
    assert (former.seed.values == ds.seed.values).all() and (window.seed.values == ds.seed.values).all()
    fa, wa = _coverage(former), _coverage(window)
    assert printed(fa["all"]["z"][0], "1.028") and printed(wa["all"]["z"][0], "1.043")
    assert printed(wa["all"]["z"][1], "0.014") and printed(wa["slow"]["z"][0], "1.048")
    assert printed(wa["slow"]["z"][1], "0.022") and printed(fa["slow"]["z"][0], "1.026")
    wr2 = (window.stderr.values / window.stderr_exact.values[None]) ** 2
    assert printed(100 * (wr2.mean() - 1), "-1.0")
    rho_rows = 100 * (wr2[:, rho].mean(axis=0) - 1)
    assert printed(rho_rows.min(), "-4.5") and printed(rho_rows.max(), "-2.2")
    fr2 = (former.stderr.values / former.stderr_exact.values[None]) ** 2
    assert printed(100 * (fr2.mean() - 1), "0.4")
    # the temperature's nonlinearity: its z variance, paired over the same seeds
    fT = (former.z.values[:, T] ** 2).mean(axis=1) - per_field[:, T]
    assert printed(float((former.z.values[:, T] ** 2).mean()), "1.067")
    assert printed(float(fT.mean()), "0.034") and printed(float(fT.std() / math.sqrt(800)), "0.005")
    fx = (former.z_exact.values[:, T] ** 2).mean(axis=1) - (ds.z_exact.values[:, T] ** 2).mean(axis=1)
    assert printed(float(fx.mean()), "0.045") and printed(float(fx.std() / math.sqrt(800)), "0.005")
    assert printed(float(former.z_exact.values[:, T].mean()), "0.096")
    assert printed(float(ds.z_exact.values[:, T].mean()), "0.002")
    # the shorter run
    bs, bo = brief["slow"], brief["other"]
    assert printed(bs["run"][0], "56") and printed(float(short.run_over_tau.max()), "471")
    assert printed(bs["z"][0], "1.065") and printed(bs["z"][1], "0.025")
    assert printed(bs["z_exact"][0], "1.023") and printed(bs["z_exact"][1], "0.021")
    assert printed(bs["expected"] - 1, "0.080") and printed(bs["scatter"], "1.50")
    assert printed(100 * bs["flagged"], "78") and printed(100 * bo["flagged"], "0.00")
    assert printed(bo["run"][0], "193") and printed(bo["run"][1], "471")
    assert printed(bo["z"][0], "1.024") and printed(bo["z"][1], "0.016")
    sr2 = (short.stderr.values / short.stderr_exact.values[None]) ** 2
    slow_k = np.isin(np.round(short.k.values, 2), (1.21, 6.03, 7.07))
    assert printed(100 * (sr2[:, :, slow_k].mean() - 1), "6.8")
    wb = _coverage(window_t500)["slow"]
    assert printed(wb["z"][0], "1.116") and printed(wb["z"][1], "0.026")
