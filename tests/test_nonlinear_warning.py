"""The warning of a nonlinear stochastic stepper above the measured cell fluctuation level
(inthydro.cases.build.NONLINEAR_LEVEL, analysis/nonlinear_excess.py): it fires above the level
and not below it, not for the exact linear update nor the reference, and the level's cell rms is
the sum over the evolved modes of the equilibrium covariance that the equilibrium start draws."""
import warnings
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from inthydro.cases import build, load
from inthydro.cases.build import NONLINEAR_LEVEL, CaseWarning, expected_cell_rms
from inthydro.cli import main

ROOT = Path(__file__).resolve().parent.parent
CASE = ROOT / "cases" / "equilibrium_fluctuations_2d.toml"
RK3 = ["time.integrator=rk3-stochastic", "time.t_end=0.5"]


def _kB_at(rms):
    """k_B whose equilibrium cell rms on the shipped case is ``rms`` (it goes as √k_B)."""
    run = build(load(CASE, [])[0])
    kB = run.case["fluctuations"]["boltzmann"]
    return kB * (rms / expected_cell_rms(run.model, run.model.conserved(
        np.ones(run.grid.shape), np.zeros((2,) + run.grid.shape), np.ones(run.grid.shape)), kB)) ** 2


def _warnings(sets):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        build(load(CASE, sets)[0])
    return [str(w.message) for w in caught if issubclass(w.category, CaseWarning)]


def test_the_shipped_case_rms_is_the_sum_of_its_modes_equilibrium_variance():
    """12², ΔV = (2π/12)², 120 evolved modes of 144: var = (120/144) k_B/ΔV for ρ0 = T0 = c_T² = 1."""
    run = build(load(CASE, [])[0])
    y = run.model.conserved(np.ones(run.grid.shape), np.zeros((2,) + run.grid.shape),
                            np.ones(run.grid.shape))
    dV = (2 * np.pi / 12) ** 2
    assert expected_cell_rms(run.model, y, 1e-4) == pytest.approx(np.sqrt(120 / 144 * 1e-4 / dV),
                                                                  rel=1e-12)


@pytest.mark.parametrize("factor, fires", [(1.05, True), (0.95, False)])
def test_rk3_on_the_integral_model_warns_above_the_level_only(factor, fires):
    kB = _kB_at(factor * NONLINEAR_LEVEL)
    messages = _warnings(RK3 + [f"fluctuations.boltzmann={kB!r}"])
    assert len(messages) == int(fires)
    if fires:
        text = messages[0]
        assert f"{100 * NONLINEAR_LEVEL:.3g} %" in text and f"{100 * factor * NONLINEAR_LEVEL:.3g} %" in text
        assert "ornstein-uhlenbeck" in text and "fluctuations.boltzmann below" in text
        assert "\n" not in text


@pytest.mark.parametrize("sets", [[], ["model.equations=navier-stokes", "time.dt=0.1"]],
                         ids=["ornstein-uhlenbeck", "navier-stokes"])
def test_the_exact_update_and_the_reference_do_not_warn(sets):
    kB = _kB_at(2 * NONLINEAR_LEVEL)
    extra = [] if not sets else ["time.integrator=rk3-stochastic"]
    assert _warnings(sets + extra + ["time.t_end=0.5", f"fluctuations.boltzmann={kB!r}"]) == []


def test_the_cli_prints_one_warning_line(tmp_path, capsys):
    kB = _kB_at(1.5 * NONLINEAR_LEVEL)
    sets = [a for s in RK3 + [f"fluctuations.boltzmann={kB!r}"] for a in ("--set", s)]
    assert main(["run", str(CASE), *sets, "--out", str(tmp_path / "f.nc"), "--quiet"]) == 0
    lines = [line for line in capsys.readouterr().err.splitlines() if "warning" in line]
    assert len(lines) == 1 and lines[0].startswith("inthydro: warning: fluctuations.boltzmann=")


def test_the_level_is_the_records_measurement():
    """NONLINEAR_LEVEL is the all-k 1 % level of analysis/records/nonlinear_excess.nc (the
    smallest over ρρ, vv, TT and both steps), rounded down to the 0.1 % it is printed with."""
    with xr.open_dataset(ROOT / "analysis" / "records" / "nonlinear_excess.nc") as ds:
        level = float(ds.attrs["level_all"])
    assert NONLINEAR_LEVEL == pytest.approx(np.floor(1000 * level) / 1000, abs=1e-12)
