"""The warning of a nonlinear stochastic stepper above the measured cell fluctuation level
(inthydro.models.integral.spec.NONLINEAR_LEVEL, analysis/nonlinear_excess.py): it fires above the level
and not below it, not for the exact linear update nor the reference, and the level's cell rms is
the sum over the evolved modes of the equilibrium covariance that the equilibrium start draws."""
import warnings
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from inthydro.cases import build, load
from inthydro.cases.build import CaseWarning, expected_cell_rms
from inthydro.models.integral.spec import NONLINEAR_LEVEL
from inthydro.cli import main

from helpers import printed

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


def test_what_results_md_and_the_case_say_of_the_record():
    """docs/results.md's nonlinear_excess section and the shipped case's comment, from the record."""
    with xr.open_dataset(ROOT / "analysis" / "records" / "nonlinear_excess.nc") as ds:
        ds = ds.load()
    rows = {"rk3, dt = 0.5": "integral-rk3", "rk3, dt = 0.1": "integral-rk3-dt0.1",
            "ornstein-uhlenbeck": "integral-ou", "navier-stokes, rk3, dt = 0.1": "navier-stokes-rk3"}
    text = (ROOT / "docs" / "results.md").read_text()
    section = text[text.index("— `nonlinear_excess`"):text.index("## SPH forms")]
    table = [line for line in section.splitlines() if line.startswith("| ") and "dt" in line
             or line.startswith("| ornstein")]
    assert len(table) == 8
    for line in table:
        cells = [c.strip() for c in line.strip("|").split("|")]
        run = (ds.series.values == rows[cells[0]]) & np.isclose(ds.boltzmann.values, float(cells[1]))
        assert run.sum() == 1
        r = ds.isel(run=int(np.flatnonzero(run)[0]))
        assert printed(100 * float(r.cell_rms), cells[2])
        for f, lin, ex in (("rho", cells[3], cells[4]), ("T", cells[5], cells[6])):
            assert printed(float(r.linear.sel(field=f, shell=0)), lin)
            value, err = ex.split(" ± ")
            assert printed(100 * float(r.excess.sel(field=f, shell=0)), value.replace("+", ""))
            assert printed(100 * float(r.ratio_stderr.sel(field=f, shell=0)), err)
    a = ds.attrs
    for key, text_value in (("integral-rk3-dt0.1_all_T_b", "38.7"), ("integral-rk3-dt0.1_all_T_b_err", "4.2"),
                            ("integral-rk3-dt0.1_all_rho_b", "22.8"), ("integral-rk3-dt0.1_all_rho_b_err", "3.7"),
                            ("integral-rk3_all_T_b", "31.6"), ("integral-rk3_all_T_b_err", "3.8"),
                            ("integral-rk3_all_rho_b", "17.1"), ("integral-rk3_all_rho_b_err", "2.7")):
        assert printed(float(a[key]), text_value), key
    for key in ("integral-rk3", "integral-rk3-dt0.1"):
        for f in ("rho", "T"):
            assert abs(a[f"{key}_all_{f}_a"]) < 2 * a[f"{key}_all_{f}_a_err"]
    assert printed(100 * float(a["level_all"]), "1.61")
    assert float(a["level_all"]) == a["integral-rk3-dt0.1_all_T_level"]
    assert printed(100 * float(a["integral-rk3_all_T_level"]), "1.78")
    assert printed(100 * float(a["level_worst"]), "1.28")
    assert a["integral-rk3-dt0.1_worst_shell_T"] == 7
    assert printed(100 * NONLINEAR_LEVEL, "1.6")
    # k_B = 1e-4 on the case's grid (its former k_B, which its comment cites; it runs at 1e-6)
    former = ds.isel(run=int(np.flatnonzero((ds.series.values == "integral-rk3")
                                            & np.isclose(ds.boltzmann.values, 1e-4))[0]))
    rms = float(former.cell_rms)
    assert printed(100 * rms, "1.74") and rms > NONLINEAR_LEVEL
    assert printed(1e-4 * (NONLINEAR_LEVEL / rms) ** 2, "8e-5")
    assert printed(100 * (float(former.linear.sel(field="rho", shell=0)) - 1), "-21")
    case = CASE.read_text()
    for phrase in ("1.6 %", "1.74 %", "k_B <= 8e-5", "-21 %"):
        assert phrase in case


def test_a_refused_integrator_gets_its_error_alone(capsys):
    """A deterministic integrator on a fluctuating case is refused without the warning of a
    stochastic stepper's bias first: one line."""
    assert main(["run", str(CASE), "--set", "time.integrator=rk4", "--set", "time.t_end=0.5",
                 "--out", "never.nc"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("inthydro: error: "), err
    assert not Path("never.nc").exists()
