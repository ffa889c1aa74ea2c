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
import importlib.util
import os
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent

if os.environ.get("CI") == "true":
    import pysph  # noqa: F401  (CI installs the extra: a missing PySPH fails here, never skips)
else:
    pytest.importorskip("pysph", reason="PySPH is not installed (pip install -e \".[particles]\" "
                                        "and pip install --no-build-isolation pysph==1.0b2)")


def _example():
    spec = importlib.util.spec_from_file_location("pysph_taylor_green",
                                                  REPO / "examples" / "pysph_taylor_green.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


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
