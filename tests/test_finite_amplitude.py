"""Fluctuations at finite amplitude (docs/theory/fluctuations.md#finite-amplitude): the shipped
case at a 5 % cell rms keeps the Gibbs measure of its Hamiltonian form shell by shell, within the
errors of its own frames, where the pair form leaves it; and docs/results.md's numbers from the
record of analysis/finite_amplitude.py."""
import math
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import norm

from inthydro.cases import build, load
from inthydro.cases.build import CaseWarning
from inthydro.fluctuations import dynamic as dy
from inthydro.fluctuations.gibbs import isothermal_cell
from inthydro.fluctuations.structure import static_structure

from helpers import printed

ROOT = Path(__file__).resolve().parent.parent
CASE = ROOT / "cases" / "equilibrium_fluctuations_finite_2d.toml"
#: the shortened run of the test (the case runs to 1000) and its discarded start
T_END, DISCARD = 250.0, 20.0
#: the high shells, |k| >= 15, where f̂ < 0.07 at r0 = Δx: where the pair form's excess grows
HIGH = 15.0


def _measure(form):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        run = build(load(CASE, [f"time.t_end={T_END}", f"integral.form={form}"])[0])
    warned = [w for w in caught if issubclass(w.category, CaseWarning)]
    frames = dy.record(run, ("rho", "vx", "vy"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")       # the slow shells' flag 1: their errors are wider
        st = static_structure(frames, discard=DISCARD, errors="markov", per_mode=False)
    kB = run.case["fluctuations"]["boltzmann"]
    gibbs = isothermal_cell(kB, run.grid.cell_volume, 1.0)
    return st, {"S_rho_rho": gibbs[0] * kB, "S_vx_vx": gibbs[1] * kB, "S_vy_vy": gibbs[1] * kB}, \
        warned


@pytest.fixture(scope="module")
def forms():
    return {form: _measure(form) for form in ("hamiltonian", "pairs")}


def _high(st, name, expected):
    """The modes-weighted mean of S/S_Gibbs − 1 over the high shells and its error (the shells'
    errors independent)."""
    k, m = st.k.values, st.modes.values
    sel = k >= HIGH
    S, e = st[name].values[sel], st[name + "_stderr"].values[sel]
    w = m[sel] / m[sel].sum()
    return float(w @ S) / expected - 1, float(np.sqrt(w ** 2 @ e ** 2)) / expected


def test_the_hamiltonian_form_keeps_the_gibbs_measure_shell_by_shell(forms):
    """Every shell of S_ρρ, S_vxvx, S_vyvy within the family-wise 1 % bound of the Gibbs value
    (its z-score against the frames' own Markov error, 3 × 21 shells: |z| < 3.78), the high
    shells' mean within 3σ, and no nonlinear-stepper warning."""
    st, expected, warned = forms["hamiltonian"]
    assert not warned
    bound = norm.isf(0.01 / (2 * 3 * st.k.size))
    for name, ref in expected.items():
        z = (st[name].values - ref) / st[name + "_stderr"].values
        assert np.all(np.abs(z) < bound), (name, z)
        excess, error = _high(st, name, ref)
        assert abs(excess) < 3 * error, (name, excess, error)
        assert error < 0.05


def test_the_pair_form_leaves_it_on_the_high_shells(forms):
    """The same run in pair form: the high shells' mean more than 5σ and 10 % above the Gibbs
    value in every field, and inthydro run warns of it."""
    st, expected, warned = forms["pairs"]
    assert len(warned) == 1 and "biases the integral model" in str(warned[0].message)
    for name, ref in expected.items():
        excess, error = _high(st, name, ref)
        assert excess > max(5 * error, 0.10), (name, excess, error)


# ---- the record of analysis/finite_amplitude.py and what docs/results.md says of it -----------
RESULTS = ROOT / "docs" / "results.md"


@pytest.fixture(scope="module")
def record():
    import xarray as xr
    with xr.open_dataset(ROOT / "analysis" / "records" / "finite_amplitude.nc") as ds:
        return ds.load()


@pytest.fixture(scope="module")
def section():
    text = RESULTS.read_text()
    return text[text.index("— `finite_amplitude`"):text.index("## SPH forms")]


def _run(ds, series, ratio, level):
    sel = np.flatnonzero((ds.series.values == series) & (ds.ratio.values == ratio)
                         & np.isclose(ds.level.values, level))
    assert sel.size == 1
    return ds.isel(run=int(sel[0]))


def _relative(run, field, gibbs):
    """All-k S over (the linear Δt prediction × the Gibbs value) − 1, and its error, in %."""
    lin = float(run.linear.sel(field=field, shell=0))
    g = float(run.gibbs.sel(gibbs_field=field)) if gibbs else 1.0
    return (100 * (float(run.S.sel(window="all", field=field, shell=0)) / (lin * g) - 1),
            100 * float(run.S_stderr.sel(window="all", field=field, shell=0)) / (lin * g))


def _table(section, header):
    lines = section[section.index(header):].splitlines()[2:]
    return [[c.strip() for c in line.strip("|").split("|")] for line in
            lines[:lines.index("")]]


LEVELS = [0.005, 0.01, 0.02, 0.05, 0.1]


def test_the_tables_are_the_records(record, section):
    rows = _table(section, "| cell rms (%) | pair form ρρ")
    assert [float(r[0]) for r in rows] == [100 * lv for lv in LEVELS]
    for row, level in zip(rows, LEVELS):
        cells = iter(row[1:])
        for series, ratio in (("integral-isothermal", 1), ("hamiltonian", 1),
                              ("navier-stokes-isothermal", 0)):
            run = _run(record, series, ratio, level)
            for field in ("rho", "v"):
                text = next(cells)
                value, err = text.split(" (")[0].split(" ± ")
                got = _relative(run, field, gibbs=True)
                assert printed(got[0], value) and printed(got[1], err), (series, level, text)
                assert ("fails at t = " in text) == (field == "rho" and np.isfinite(float(run.failed)))
    rows = _table(section, "| cell rms (%) | ρρ | TT")
    for row, level in zip(rows, LEVELS):
        cells = iter(row[1:])
        for series, ratio in (("integral", 1), ("navier-stokes", 0)):
            run = _run(record, series, ratio, level)
            for field in ("rho", "T"):
                value, err = next(cells).split(" (")[0].split(" ± ")
                got = _relative(run, field, gibbs=False)
                assert printed(got[0], value) and printed(got[1], err), (series, level)


def test_the_pair_form_leaves_and_the_hamiltonian_form_keeps_the_gibbs_values(record, section):
    """The statements of the section, from the record."""
    pairs5, pairs2 = (_run(record, "integral-isothermal", 1, lv) for lv in (0.05, 0.02))
    assert printed(_relative(pairs2, "rho", True)[0], "1.0")
    assert printed(_relative(pairs5, "rho", True)[0], "8")
    energy5 = _run(record, "integral", 1, 0.05)
    assert printed(_relative(energy5, "rho", False)[0], "10.6")
    assert printed(_relative(energy5, "T", False)[0], "16.0")
    band = (pairs5.S_band - pairs5.linear_band).sel(window="all", field="v").values
    for value, text in zip(band[:3], ("0.7", "2.9", "32")):
        assert printed(100 * value, text)
    np.testing.assert_allclose(pairs5.band_upper.values[:4], [1.0, 0.5, 0.1, 0.01])
    halves = [float(pairs5.S_band.sel(window=w, field="v")[2]) for w in ("first", "second")]
    assert printed(halves[0], "1.32") and printed(halves[1], "1.33")
    for series, texts in (("integral", ("1.71", "5.29")), ("integral-isothermal", ("1.59", "3.87"))):
        run = _run(record, series, 2, 0.05)
        for w, text in zip(("first", "second"), texts):
            assert printed(float(run.S_band.sel(window=w, field="v")[-1]), text)
    # failures: the pair form's 30 runs, the reference's, none of the Hamiltonian form's
    failed = {(str(s), int(r), float(lv)): float(t) for s, r, lv, t in zip(
        record.series.values, record.ratio.values, record.level.values, record.failed.values)
        if np.isfinite(t)}
    assert failed == {("integral-isothermal", 2, 0.05): 178.5, ("integral-isothermal", 4, 0.05): 845.5,
                      ("integral-isothermal", 1, 0.1): 80.0, ("integral-isothermal", 2, 0.1): 45.0,
                      ("integral-isothermal", 4, 0.1): 171.5, ("integral", 2, 0.05): 750.0,
                      ("integral", 2, 0.1): 89.0, ("integral", 4, 0.1): 293.5,
                      ("navier-stokes", 0, 0.1): 318.5}
    assert ((record.series.values == "integral") | (record.series.values
                                                     == "integral-isothermal")).sum() == 30
    ref5 = _run(record, "navier-stokes-isothermal", 0, 0.05)
    assert printed(_relative(ref5, "rho", True)[0], "+0.84")
    assert printed(_relative(_run(record, "navier-stokes-isothermal", 0, 0.1), "rho", True)[0], "+3.1")
    for series in ("navier-stokes", "navier-stokes-isothermal"):
        for level in LEVELS[:4]:
            run = _run(record, series, 0, level)
            for field in ("rho", "v", "T"):
                if field == "T" and series.endswith("isothermal"):
                    continue
                S = float(run.S.sel(window="all", field=field, shell=0))
                assert abs(S / float(run.linear.sel(field=field, shell=0)) - 1) < 0.009
    # the Hamiltonian form at r0 = Δx: all-k within 0.4 % and 1.5 errors, shells within 2.7
    for level in LEVELS:
        run = _run(record, "hamiltonian", 1, level)
        assert not np.isfinite(float(run.failed))
        for field in ("rho", "v"):
            value, err = _relative(run, field, True)
            assert abs(value) < 0.4 and abs(value) < 1.5 * err
            g = float(run.gibbs.sel(gibbs_field=field))
            S = run.S.sel(window="all", field=field).values[1:]
            e = run.S_stderr.sel(window="all", field=field).values[1:]
            assert np.all(np.abs(S / (run.linear.sel(field=field).values[1:] * g) - 1)
                          < 2.7 * e / (run.linear.sel(field=field).values[1:] * g))
        if level == 0.1:
            assert all(abs(_relative(run, f, True)[0]) < 0.3 for f in ("rho", "v"))
            assert printed(100 * (1 - float(run.gibbs.sel(gibbs_field="rho"))), "1.6")
    for ratio in (2, 4):
        assert not np.isfinite(float(_run(record, "hamiltonian", ratio, 0.1).failed))


def test_the_ensemble_of_the_wide_kernels(record, section):
    """Six seeds: the Hamiltonian form's 20 band values within 3.52 errors of the Gibbs values
    (below the family-wise 5 % bound of Student's t with 5 degrees of freedom, 5.6), the pair
    form's slowest band at r0 = 2Δx 13 errors above."""
    from scipy.stats import t
    ens = record.ensemble
    gibbs = _run(record, "hamiltonian", 1, 0.05).gibbs
    n = ens.seed.size
    assert n == 6 and printed(t.isf(0.025 / 20, n - 1), "5.6")
    worst = 0.0
    for field in ("rho", "v"):
        x = ens.sel(ensemble_series="hamiltonian", field=field).values
        z = (x.mean(axis=1) - float(gibbs.sel(gibbs_field=field))) / (
            x.std(axis=1, ddof=1) / math.sqrt(n))
        worst = max(worst, float(np.abs(z).max()))
    assert printed(worst, "3.52") and worst < t.isf(0.025 / 20, n - 1)
    x = ens.sel(ensemble_series="integral-isothermal", ensemble_ratio=2, field="v").values[:, -1]
    mean, err = x.mean(), x.std(ddof=1) / math.sqrt(n)
    assert printed(mean, "3.55") and printed(err, "0.19")
    assert printed((mean - float(gibbs.sel(gibbs_field="v"))) / err, "13")
    assert "within 3.52 of their errors" in section and "3.55 ± 0.19 (13 errors above)" in section


def test_the_mechanism_numbers(record, section):
    a = record.attrs
    assert printed(a["pairs_dH_dt"], "1.0e-03") and printed(a["pairs_divergence"], "-1.1e-04")
    assert abs(a["bracket_dH_dt"]) < 1e-15 and abs(a["bracket_divergence"]) < 1e-9
    assert printed(a["hamiltonian_dH_dt"], "5e-07") and printed(a["hamiltonian_divergence"], "-1e-06")
    for text in ("1.0e-03", "-1.1e-04", "-2e-17", "1e-11", "5e-07", "-1e-06"):
        assert text in section
    flux = _run(record, "integral-isothermal-flux", 2, 0.05)
    assert printed(float(flux.S_band.sel(window="all", field="v")[0]), "1.23")
    assert printed(float(flux.S_band_stderr.sel(window="all", field="v")[0]), "0.03")
    assert printed(float(flux.S.sel(window="all", field="v", shell=0)), "1.28")


def test_the_case_and_the_theory_say_what_the_record_and_the_kernel_give(record):
    """The case's comment: its k_B gives a 5.0 % cell rms, the pair form's all-k 1.07 and 1.09
    (ρρ, vv, r0 = Δx, 5 %), f̂ = 0.5 at |k| = 8.5."""
    from inthydro.fluctuations.modes import LinearFluctuations, cell_rms
    run = build(load(CASE, ["time.t_end=0.5"])[0])
    kB = run.case["fluctuations"]["boltzmann"]
    rms = cell_rms(LinearFluctuations(run.model, kB, 1.0, 1.0), run.grid)
    assert printed(100 * rms, "5.0")
    pairs = _run(record, "integral-isothermal", 1, 0.05)
    assert math.isclose(float(pairs.boltzmann), kB, rel_tol=1e-3)
    values = [float(pairs.S.sel(window="all", field=f, shell=0)) for f in ("rho", "v")]
    assert printed(values[0], "1.07") and printed(values[1], "1.09")
    r0 = run.case["kernel"]["r0"]
    assert printed(2 * math.sqrt(math.log(2)) / r0, "8.5")
    assert float(run.model.interp.kernel.fhat(np.array(8.48), 2)) == pytest.approx(0.5, abs=2e-3)
    text = CASE.read_text()
    for phrase in ("5.0 %", "0.9960 and 1.0027", "1.07 and 1.09", "|k| = 8.5"):
        assert phrase in text


def test_the_sound_lines_and_what_results_md_says_of_them():
    """analysis/finite_dynamics.py's record: at 0.5 % the Hamiltonian form's lines within 2.2
    errors of the linear ones (frequencies within 0.81 %, widths 1.51 errors), the reference's
    frequencies at k = 3-6 1.4-4.0 % low within 2.8 errors; from 0.5 % to 5 % (paired jackknife)
    the Hamiltonian form's ω_B up 0.30-0.42 % (8.4 errors at k = 4), its b up 1.40 ± 0.28 % at
    k = 6, the pair form's and the reference's ω_B by 0.14 % at most; the sum rule's 0.20 %."""
    import sys
    import xarray as xr
    sys.path.insert(0, str(ROOT / "analysis"))
    try:
        from finite_dynamics import PAIRS, change
    finally:
        sys.path.remove(str(ROOT / "analysis"))
    with xr.open_dataset(ROOT / "analysis" / "records" / "finite_dynamics.nc") as ds:
        ds = ds.load()
    assert list(ds.form.values) == ["hamiltonian", "hamiltonian", "pairs", "navier-stokes",
                                    "navier-stokes"]
    z = {n: ds[n].values / ds[n + "_err"].values for n in ("frequency_shift", "width_shift")}
    assert np.abs(z["frequency_shift"][0]).max() < 2.2 and np.abs(z["width_shift"][0]).max() < 1.51
    assert printed(100 * np.abs(ds.frequency_shift.values[0]).max(), "0.81")
    low = -100 * ds.frequency_shift.values[3, 2:]
    assert printed(low.min(), "1.4") and printed(low.max(), "4.0")
    assert np.abs(z["frequency_shift"][3]).max() < 2.8
    d, e = change(ds, "frequency_shift", *PAIRS["hamiltonian"])
    assert printed(100 * d.min(), "0.30") and printed(100 * d.max(), "0.42")
    assert printed((d / e)[3], "8.4")
    d, e = change(ds, "width_shift", *PAIRS["hamiltonian"])
    assert printed(100 * d[-1], "1.40") and printed(100 * e[-1], "0.28")
    for form in ("pairs", "navier-stokes"):
        d, _ = change(ds, "frequency_shift", *PAIRS[form])
        assert 100 * np.abs(d).max() < 0.145
    kB = float(ds.boltzmann.values[1])
    S = isothermal_cell(kB, (2 * math.pi / 32) ** 2, 1.0)[0]
    assert printed(S, "0.9960") and printed(100 * (1 / math.sqrt(S) - 1), "0.20")
    np.testing.assert_allclose(ds.m.values[0] / ds.k.values, [0.99, 0.96, 0.92, 0.86, 0.71],
                               atol=0.006)
    section = RESULTS.read_text()
    section = section[section.index("— `finite_dynamics`"):section.index("## SPH forms")]
    for phrase in ("0.30 to 0.42 %", "8.4 errors", "1.40 ± 0.28 %", "0.14 % at most", "0.20 %",
                   "within 0.81 %", "1.4 to 4.0 %", "within 2.8 errors", "within 2.2 of"):
        assert phrase in section, phrase


def test_the_shipped_case_is_flat_in_k_over_eight_seeds():
    """analysis/finite_flatness.py's record: all-k −0.12 ± 0.12 % (ρρ), −0.09 ± 0.08 % (vv) of
    the Gibbs values; every shell within 2.7 errors (median 0.30 %, the t₇ family-wise 5 % bound
    5.2); the fitted change across k +0.35 ± 0.30 % and +0.24 ± 0.32 %, 3σ below 1 %."""
    import xarray as xr
    from scipy.stats import t
    with xr.open_dataset(ROOT / "analysis" / "records" / "finite_flatness.nc") as ds:
        ds = ds.load()
    n = ds.seed.size
    values = ds.excess.values
    np.testing.assert_allclose(ds["mean"].values, values.mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(ds.stderr.values, values.std(axis=0, ddof=1) / math.sqrt(n),
                               rtol=1e-12)
    mean, err = 100 * ds["mean"].values, 100 * ds.stderr.values
    for i, (m, e) in enumerate((("-0.12", "0.12"), ("-0.09", "0.08"))):
        assert printed(mean[i, 0], m) and printed(err[i, 0], e)
    z = ds["mean"].values[:, 1:] / ds.stderr.values[:, 1:]
    bound = t.isf(0.025 / z.size, n - 1)
    assert np.abs(z).max() < 2.7 < bound and printed(bound, "5.2") and n == 8
    assert printed(np.median(err[:, 1:]), "0.30")
    for f, (c, e) in (("rho", ("+0.35", "0.30")), ("v", ("+0.24", "0.32"))):
        change, error = 100 * ds.attrs[f + "_change"], 100 * ds.attrs[f + "_change_err"]
        assert printed(change, c) and printed(error, e)
        assert abs(change) < 3 * error < 1.0           # consistent with flat, resolved to 1 %
    section = RESULTS.read_text()
    for phrase in ("−0.12 ± 0.12 %", "−0.09 ± 0.08 %", "within 2.7 of its", "median error 0.30 %",
                   "+0.35 ± 0.30 %", "+0.24 ± 0.32 %", "at 5.2"):
        assert phrase in section, phrase
