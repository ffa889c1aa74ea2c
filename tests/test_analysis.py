"""Each analysis script at its reduced size: it runs, writes its netCDF and PNG, and its numbers
say what the script claims."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import inthydro

ANALYSIS = Path(__file__).resolve().parent.parent / "analysis"
SCRIPTS = ["eq6_operator", "dispersion", "r0_convergence", "lattice_vs_continuum", "conservation"]


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    out = tmp_path_factory.mktemp("analysis")
    done = {}
    for name in SCRIPTS:
        run = subprocess.run([sys.executable, str(ANALYSIS / f"{name}.py"), "--out", str(out), "--quick"],
                             capture_output=True, text=True)
        assert run.returncode == 0, run.stderr
        done[name] = (out / f"{name}.nc", out / f"{name}.png", run.stdout)
    return done


@pytest.mark.parametrize("name", SCRIPTS)
def test_script_writes_its_dataset_and_figure(results, name):
    nc, png, said = results[name]
    assert f"wrote {nc} and {png}" in said
    assert png.stat().st_size > 10_000
    with xr.open_dataset(nc) as ds:
        assert ds.attrs["title"]


def test_eq6_measured_c2_matches_the_moments(results):
    with xr.open_dataset(results["eq6_operator"][0]) as ds:
        assert set(ds.kernel.values) == set(inthydro.kernels()) - {"spectral"}
        assert float(np.abs(ds.relative_difference).max()) < 1e-5


def test_dispersion_knows_the_zeros_and_the_exponential_limit(results):
    with xr.open_dataset(results["dispersion"][0]) as ds:
        zero = ds.first_zero.sel(kernel="cubic-spline", d=1)
        assert float(zero) == pytest.approx(4 * np.pi, abs=1e-3)       # sinc^4
        assert np.isnan(ds.first_zero.sel(kernel="wendland-c2")).all()  # positive definite
        k = ds.k_eff.sel(kernel="exponential", d=2)
        assert float(k[-1]) == pytest.approx(1.0, abs=0.01)             # k/sqrt(1+k²) -> 1/r0
        frozen = ds.grid_has_frozen_mode
        assert frozen.sel(kernel="cubic-spline", d=2, r0_over_dx=4.0) == 1      # 11.38 < 4√2 π
        assert frozen.sel(kernel="cubic-spline", r0_over_dx=2.0).sum() == 0
        assert frozen.sel(kernel="wendland-c4").sum() == 0
        speed = ds.phase_speed.sel(kernel="gaussian", d=2)
        assert float(speed[0]) == pytest.approx(1.0, abs=1e-3) and float(speed[-1]) < 1e-6


def test_r0_convergence_is_second_order(results):
    with xr.open_dataset(results["r0_convergence"][0]) as ds:
        orders = ds["order_r0_l2_vx"].values
        assert np.all(np.abs(orders - 2.0) < 0.2), orders
        scaled = ds["scaled_error"].isel(r0_index=-1).values     # error / (c2 r0²) at the smallest r0
        assert np.all(scaled.max(axis=1) / scaled.min(axis=1) < 1.3), scaled


def test_lattice_map_orders_follow_the_kernel_smoothness(results):
    """(Δx/r0)^(α+d) in 2D, |x|^α the non-analytic term of f: exponential (f ∝ e^(-r)/r, α = -1:
    order 1), Wendland C4 (α = 5: order 7),
    gaussian spectral."""
    with xr.open_dataset(results["lattice_vs_continuum"][0]) as ds:
        order = ds.quadrature_order
        assert float(order.sel(kernel="exponential")) == pytest.approx(1.0, abs=0.15)
        assert float(order.sel(kernel="wendland-c4")) == pytest.approx(7.0, abs=0.5)
        assert float(order.sel(kernel="gaussian")) > 12
        total = ds.total_error.sel(kernel="gaussian")
        # Eq. 45: small only where both dx/r0 and r0/l are small
        assert float(total.isel(dx_over_r0=0, r0_over_l=0)) < 1e-3
        assert float(total.isel(dx_over_r0=-1, r0_over_l=0)) > 0.1
        assert float(total.isel(dx_over_r0=0, r0_over_l=-1)) > 0.1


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


def test_conservation_drift_is_round_off(results):
    with xr.open_dataset(results["conservation"][0]) as ds:
        assert float(ds.max_drift.max()) < 1e-14
        assert list(ds.quadrature.values) == ["continuum", "lattice"]
