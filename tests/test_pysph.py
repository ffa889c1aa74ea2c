"""A real particle code against its scheme's derived continuum limit (docs/particles.md, section 5,
docs/theory/particles.md#sph-limits): PySPH's 2D Taylor–Green (examples/pysph_taylor_green.py,
Gaussian kernel at h = 1/16, Δp = h, h/1.5, h/2, t = 0.1) approaches the inthydro run of
``model.equations = "sph"`` (symmetric pressure, continuity density, Morris viscosity) as its
spacing shrinks, at a measured order, while its error against navier-stokes levels off at the
limit's own distance to navier-stokes; the three distances obey the triangle inequality; the table
printed in docs/particles.md is this one.

Needs PySPH (``pip install -e ".[particles]"`` and ``pip install --no-build-isolation
pysph==1.0b2``): skipped without it, except in CI (``CI=true``), which installs it (.ci/run).
~20 s, plus ~25 s the first time PySPH compiles the equation set (cached in ~/.pysph)."""
import os
import re
from pathlib import Path

import pytest

from helpers import load_example

REPO = Path(__file__).resolve().parent.parent

if os.environ.get("CI") == "true":
    import pysph  # noqa: F401  (CI installs the extra: a missing PySPH fails here, never skips)
else:
    pytest.importorskip("pysph", reason="PySPH is not installed (pip install -e \".[particles]\" "
                                        "and pip install --no-build-isolation pysph==1.0b2)")


def _example():
    return load_example("pysph_taylor_green")


@pytest.fixture(scope="module")
def table(tmp_path_factory):
    return _example().decomposition(tmp_path_factory.mktemp("pysph_tg"))


def test_particle_error_falls_at_fixed_h(table):
    rows = table["rows"]
    assert [r["h_over_spacing"] for r in rows] == pytest.approx([1.0, 1.5, 2.0])
    errors = [r["error_limit"] for r in rows]
    assert errors[0] > errors[1] > errors[2]
    # the measured order, each interval and overall (8.13 and 10.46, 9.10 overall)
    assert min(table["orders"]) > 6.0
    assert table["order"] > 6.0
    # at Δp = h/2 the particle error is a thirtieth of the smoothing error
    assert errors[-1] < rows[-1]["limit_ns"] / 30


def test_error_against_navier_stokes_levels_off_at_the_smoothing_error(table):
    rows = table["rows"]
    for r in rows:
        # the same points, the same weights: the triangle inequality, both ways
        assert abs(r["error_ns"] - r["error_limit"]) <= r["limit_ns"] * (1 + 1e-12)
        assert r["limit_ns"] <= (r["error_ns"] + r["error_limit"]) * (1 + 1e-12)
        assert abs(r["error_ns"] - r["limit_ns"]) <= r["error_limit"] * (1 + 1e-12)
    # the smoothing error does not depend on the particles: the limit's distance to
    # navier-stokes at each particle set is its grid rms, 4.63e-3 (docs/results.md, SPH forms)
    for r in rows:
        assert r["limit_ns"] == pytest.approx(4.63e-3, rel=3e-3)
    # the total error approaches it: within 2% at h/2, from 17 times it at Δp = h
    assert rows[0]["error_ns"] > 17 * rows[0]["limit_ns"]
    assert rows[-1]["error_ns"] == pytest.approx(rows[-1]["limit_ns"], rel=0.02)


NUMBER = re.compile(r"-?\d+\.\d+(?:e[-+]\d+)?")


def _agree(printed, value):
    """``printed`` is ``value`` to its last digit (within 0.6 of a unit there: a rounding that
    another machine's last bits could flip still passes, any other difference fails)."""
    mantissa, _, exponent = printed.partition("e")
    digits = len(mantissa.split(".")[1])
    unit = 10.0 ** (int(exponent or 0) - digits)
    return abs(float(printed) - value) <= 0.6 * unit


def test_docs_table_is_this_table(table):
    """docs/particles.md prints the table that format_table writes, number by number, and its
    prose the table's numbers."""
    text = (REPO / "docs" / "particles.md").read_text()
    printed = _example().format_table(table)
    header = printed.splitlines()[0]
    start = text.index(header)
    docs = text[start:text.index("```", start)].strip()
    rows = table["rows"]
    values = ([[table["h"], table["t_end"]], []]
              + [[r["spacing"], r["h_over_spacing"], r["dt"], r["error_limit"], r["error_ns"],
                  r["limit_ns"]] for r in rows]
              + [table["orders"] + [table["order"]]])
    assert len(docs.splitlines()) == len(printed.splitlines()) == len(values)
    for got, want, raw in zip(docs.splitlines(), printed.splitlines(), values):
        assert NUMBER.sub("#", got) == NUMBER.sub("#", want), (got, want)
        shown = NUMBER.findall(got)
        assert len(shown) == len(raw) and all(map(_agree, shown, raw)), (got, raw)
    prose = re.search(r"<!-- pysph-numbers -->(.*?)<!-- /pysph-numbers -->", text, re.S)[1]
    shown = NUMBER.findall(prose)
    for value in (rows[0]["error_limit"], rows[1]["error_limit"], rows[2]["error_limit"],
                  rows[2]["error_ns"], rows[2]["limit_ns"], table["order"]):
        assert any(_agree(a, value) for a in shown), value


# ---- PySPH's own example, scheme by scheme (examples/pysph_schemes.py, docs/particles.md §6) ------
RECORD = REPO / "examples" / "records" / "pysph_schemes.json"


def _schemes():
    return load_example("pysph_schemes")


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    """The cheapest two schemes, wcsph and tvf, at h/Δp = 1.5 and 2 at PySPH's own dt and at
    h/Δp = 2 at dt/2, run here (PySPH's example itself, unchanged) against their limits; and the
    tvf particles at dt against the limit without the shift (τ = 0)."""
    ex = _schemes()
    work = tmp_path_factory.mktemp("schemes")
    rows = []
    for scheme in ("wcsph", "tvf"):
        rows += ex.table(scheme, work, sides=(24, 32), factors=(1.0,))
        rows += ex.table(scheme, work, sides=(32,), factors=(0.5,))
    unshifted = ex.continuum("tvf", work, ex.DT, shift=0.0)
    snapshot = sorted((work / "tvf_32_1").glob("taylor_green_*.hdf5"))[-1]
    ns = work / "tvf_ns.nc"
    no_shift = ex.budget(unshifted, ns, snapshot, work / "tvf_no_shift.nc")[0]
    started = ex.table("tvf", work, sides=(32,), factors=(1.0,), started=True)[0]["particle"]
    return rows, no_shift, started


def _row(rows, scheme, n, factor):
    (row,) = [r for r in rows if (r["scheme"], r["particles_per_side"], r["dt_factor"])
              == (scheme, n, factor)]
    return row


def test_pysphs_schemes_converge_to_their_limits_at_their_time_step(live):
    """At the example's dt the particle error of wcsph and tvf is below a tenth of the smoothing
    error at h/Δp = 1.5 and 2 (the limit is the target a finer PySPH run approaches, not
    navier-stokes); what is left at h/2 is PySPH's time error: halving dt lowers it at least 3
    and at most 6 times for wcsph (its PEC midpoint rule, second order: measured 4.7) and 1.7 to
    2.5 times for tvf (first order: measured 2.0); the tvf particles are 3 times
    farther from the limit without the shift (τ = 0) than from the limit with τ = dt/2; with its
    transport velocity started at v instead of 0 tvf comes closer to its limit; the three distances
    of each row obey the triangle inequality."""
    rows, no_shift, started = live
    for r in rows:
        assert abs(r["total"] - r["particle"]) <= r["smoothing"] * (1 + 1e-12)
        assert r["smoothing"] <= (r["total"] + r["particle"]) * (1 + 1e-12)
        if r["dt_factor"] == 1.0:
            assert r["particle"] < r["smoothing"] / 10
    for scheme, (lo, hi) in (("wcsph", (3.0, 6.0)), ("tvf", (1.7, 2.5))):
        gain = _row(rows, scheme, 32, 1.0)["particle"] / _row(rows, scheme, 32, 0.5)["particle"]
        assert lo < gain < hi, (scheme, gain)
    assert no_shift > 3 * _row(rows, "tvf", 32, 1.0)["particle"]
    # tvf's transport velocity started at v (PySPH's example leaves it at 0): the spurious first
    # kick gone, its error at h/2 is less than 0.8 of the example's (measured 0.69; 0.45 at h/3)
    assert started < 0.8 * _row(rows, "tvf", 32, 1.0)["particle"]


def test_the_recorded_table_is_what_this_code_computes(live):
    """examples/records/pysph_schemes.json (the example's full table, every scheme, spacing and
    dt) holds the rows run here to 1e-6 (PySPH and inthydro are deterministic on one thread)."""
    import json

    record = json.loads(RECORD.read_text())
    rows = live[0]
    for r in rows:
        want = _row(record, r["scheme"], r["particles_per_side"], r["dt_factor"])
        for key in ("particle", "smoothing", "total", "dt"):
            assert r[key] == pytest.approx(want[key], rel=1e-6), (r, key)


@pytest.fixture(scope="module")
def live_gtvf(tmp_path_factory):
    """PySPH's GTVF at h/Δp = 2 at its dt0 and dt0/2, run here against the limits of those dts,
    and its dt0/2 particles against the dt0 limit."""
    ex = _schemes()
    work = tmp_path_factory.mktemp("gtvf")
    rows = ex.table("gtvf", work, sides=(32,), factors=(1.0, 0.5))
    snapshot = sorted((work / "gtvf_32_0.5").glob("taylor_green_*.hdf5"))[-1]
    other = ex.budget(ex.continuum("gtvf", work, ex.DT), work / "gtvf_ns.nc", snapshot,
                      work / "gtvf_other.nc")[0]
    return rows, other


def test_pysphs_gtvf_follows_the_limit_of_its_own_dt(live_gtvf):
    """PySPH's GTVF at h/2: below a quarter of the smoothing error from the limit of its dt, at dt0
    and at dt0/2; the dt0/2 run is more than twice as far from the dt0 limit as from its own (the
    limit moves with dt: docs/theory/particles.md#gtvf); the rows are the record's to 1e-6."""
    import json

    rows, other = live_gtvf
    for r in rows:
        assert r["particle"] < r["smoothing"] / 4
    assert other > 2 * _row(rows, "gtvf", 32, 0.5)["particle"]
    record = json.loads(RECORD.read_text())
    for r in rows:
        want = _row(record, "gtvf", 32, r["dt_factor"])
        for key in ("particle", "smoothing", "total", "dt"):
            assert r[key] == pytest.approx(want[key], rel=1e-6), (r, key)


def test_the_records_statements_hold():
    """docs/particles.md §6's statements on the record: at h/1.5 and finer the particle error of
    wcsph and tvf is below a tenth of the smoothing error at every dt; EDAC's smoothing error is
    9 to 11 times smaller than wcsph's; at dt0 from h/2 to h/3 the error falls by less than 12%
    for every scheme; at h/3 halving dt divides it by 3 to 5 for wcsph (second order) and by 1.7
    to 2.3 for tvf and edac (first order); at Δp = h the particle error exceeds the smoothing
    error; PySPH's ISPH moves away from its limit as Δp shrinks at a fixed dt and towards it as dt
    falls; the prose's numbers are the record's."""
    import json

    record = json.loads(RECORD.read_text())
    for r in record:
        if r["scheme"] in ("wcsph", "tvf") and r["h_over_spacing"] >= 1.5:
            assert r["particle"] < r["smoothing"] / 10, r
        if r["particles_per_side"] == 16:
            assert r["particle"] > r["smoothing"], r
    edac, wcsph = (_row(record, s, 48, 1.0)["smoothing"] for s in ("edac", "wcsph"))
    assert 9 < wcsph / edac < 11
    for scheme, (lo, hi) in (("wcsph", (3, 5)), ("tvf", (1.7, 2.3)), ("edac", (1.7, 2.3))):
        assert _row(record, scheme, 32, 1.0)["particle"] < 1.12 * _row(record, scheme, 48, 1.0)[
            "particle"]
        e = [_row(record, scheme, 48, f)["particle"] for f in (1.0, 0.5, 0.25)]
        assert all(lo < a / b < hi for a, b in zip(e, e[1:])), (scheme, e)
    # PySPH's ISPH: at every dt its error at h/3 is more than five times that at h/1.5, and
    # halving dt divides it by 1.3 to 2.3 at every spacing from h/1.5 (about first order)
    for f in (1.0, 0.5, 0.25):
        assert _row(record, "isph", 48, f)["particle"] > 5 * _row(record, "isph", 24, f)["particle"]
    for n in (24, 32, 48):
        e = [_row(record, "isph", n, f)["particle"] for f in (1.0, 0.5, 0.25)]
        assert all(1.3 < a / b < 2.3 for a, b in zip(e, e[1:])), (n, e)
    text = (REPO / "docs" / "particles.md").read_text()
    prose = re.search(r"<!-- scheme-numbers -->(.*?)<!-- /scheme-numbers -->", text, re.S)[1]
    values = [r["particle"] for r in record]
    for shown in (n for n in NUMBER.findall(prose) if "e" in n):    # not h/1.5
        assert any(_agree(shown, v) for v in values), shown


def test_docs_print_the_recorded_scheme_table():
    """docs/particles.md, section 6, prints format_table of the record, number by number."""
    import json

    text = (REPO / "docs" / "particles.md").read_text()
    record = json.loads(RECORD.read_text())
    printed = _schemes().format_table(record)
    header = printed.splitlines()[0]
    start = text.index(header)
    docs = text[start:text.index("```", start)].strip()
    assert len(docs.splitlines()) == len(printed.splitlines())
    values = [[_schemes().H, _schemes().T_END], []] + [
        [r["h_over_spacing"], r["dt_factor"], r["particle"], r["smoothing"], r["total"]]
        for r in record]
    for got, want, raw in zip(docs.splitlines(), printed.splitlines(), values):
        assert NUMBER.sub("#", got) == NUMBER.sub("#", want), (got, want)
        shown = NUMBER.findall(got)
        assert len(shown) == len(raw) and all(map(_agree, shown, raw)), (got, raw)


# ---- PySPH's other incompressible schemes (examples/records/pysph_incompressible.json) ---------
FAMILY = REPO / "examples" / "records" / "pysph_incompressible.json"


def test_the_incompressible_familys_record_says_what_the_docs_say():
    """The record of IISPH, PCISPH and SISPH against the ISPH limit (dt0 … dt0/8, Δp = h … h/3):
    SISPH runs everywhere, its error at h/2 falls by 1.7 to 2.5 at every halving of dt and at
    h/1.5 and h/3 is within a tenth of h/2's; IISPH runs at Δp = h, is more than 100 at h/1.5
    (growing as dt falls) and stops from h/2 on; PCISPH runs only at Δp = h and dt0;
    docs/particles.md prints the record's table and quotes its numbers."""
    import json

    rows = {(r["scheme"], r["particles_per_side"], r["dt_factor"]): r
            for r in json.loads(FAMILY.read_text())}
    factors = (1.0, 0.5, 0.25, 0.125)
    ran = {key for key, r in rows.items() if "failure" not in r}
    assert ran == ({("sisph", n, f) for n in (16, 24, 32, 48) for f in factors}
                   | {("iisph", n, f) for n in (16, 24) for f in factors}
                   | {("pcisph", 16, 1.0)})
    sisph = [rows["sisph", 32, f]["particle"] for f in factors]
    assert all(1.7 < a / b < 2.5 for a, b in zip(sisph, sisph[1:])), sisph
    for f, e in zip(factors, sisph):
        for n in (24, 48):
            assert abs(rows["sisph", n, f]["particle"] - e) < 0.1 * e
    blown = [rows["iisph", 24, f]["particle"] for f in factors]
    assert blown[0] > 100 and all(a < b for a, b in zip(blown, blown[1:])), blown
    text = (REPO / "docs" / "particles.md").read_text()
    printed = _schemes().format_family(list(rows.values()))
    start = text.index(printed.splitlines()[0])
    assert text[start:text.index("```", start)].strip() == printed.strip()
    prose = re.search(r"<!-- family-numbers -->(.*?)<!-- /family-numbers -->", text, re.S)[1]
    values = [r["particle"] for r in rows.values() if "failure" not in r]
    for shown in (n for n in NUMBER.findall(prose) if "e" in n):
        assert any(_agree(shown, v) for v in values), shown


def test_pysphs_sisph_is_the_recorded_one():
    """SISPH at h/1.5 and dt0, run here (PySPH's example itself) against the ISPH limit: the
    record's row to 1e-6 (its solve is deterministic: two runs gave the same bits)."""
    import json
    import tempfile

    with tempfile.TemporaryDirectory() as work:
        (row,) = _schemes().incompressible_family(work, sides=(24,), factors=(1.0,),
                                                  schemes=("sisph",))
    (want,) = [r for r in json.loads(FAMILY.read_text())
               if (r["scheme"], r["particles_per_side"], r["dt_factor"]) == ("sisph", 24, 1.0)]
    for key in ("particle", "smoothing", "total"):
        assert row[key] == pytest.approx(want[key], rel=1e-6), key


# ---- the floor finer than h/2 (docs/particles.md §5, examples/records/pysph_gaussian_floor.json) --
FLOOR = REPO / "examples" / "records" / "pysph_gaussian_floor.json"


def test_the_floor_is_the_cut_and_pysphs_time_step():
    """The recorded floor study: at h/3 halving PySPH's dt lowers the error against the
    untruncated limit by less than 1.4 (the cut holds it) and against the cut limit by more than
    1.6, which is below the other at every row; the h/3 row at dt/2 against the cut limit,
    recomputed here, is the record's to 1e-6; docs/particles.md prints the record."""
    import json

    record = json.loads(FLOOR.read_text())
    sides, cfls, e = record["sides"], record["cfls"], record["errors"]
    i = sides.index(48)
    full, cut = e["untruncated"], e["cut"]
    assert full[cfls[0]][i] / full[cfls[1]][i] < 1.4
    assert cut[cfls[0]][i] / cut[cfls[1]][i] > 1.6
    assert all(c < f for cfl in cfls for c, f in zip(cut[cfl], full[cfl]))
    ex = _example()
    import tempfile
    with tempfile.TemporaryDirectory() as work:
        t = ex.decomposition(work, sides=(48,), cfl=float(cfls[1]), cut=True)
    assert t["rows"][0]["error_limit"] == pytest.approx(cut[cfls[1]][i], rel=1e-6)
    text = (REPO / "docs" / "particles.md").read_text()
    block = re.search(r"<!-- floor-numbers -->(.*?)<!-- /floor-numbers -->", text, re.S)[1]
    lines = [line for line in block.strip().splitlines()[2:]]
    want = [(n, c) for n in sides for c in cfls]
    assert len(lines) == len(want)
    for line, (n, c) in zip(lines, want):
        shown = NUMBER.findall(line)
        j = sides.index(n)
        assert _agree(shown[0], full[c][j]) and _agree(shown[1], cut[c][j]), line
