"""What README and docs quote from a benchmark is what the benchmark printed: every fenced block
after a ``<!-- record: benchmarks/records/NAME.txt -->`` line holds the record's date and
machine lines (benchmarks/record.py writes them) and then a run of the record's output, line for
line, contiguous.  Timings cannot be asserted; that they are quoted as measured, and when and
where, can."""
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
MARK = re.compile(r"^<!-- record: (benchmarks/records/[\w.-]+\.txt) -->\n```text\n(.*?)\n```",
                  re.M | re.S)
DOCUMENTS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]


def quotes():
    found = []
    for doc in DOCUMENTS:
        for m in MARK.finditer(doc.read_text()):
            found.append((doc.relative_to(REPO).as_posix(), m[1], m[2].splitlines()))
    return found


def test_records_are_quoted():
    """The speed section quotes the records it names (a marker that matched nothing would make
    the other test vacuous)."""
    named = {record for _, record, _ in quotes()}
    assert {"benchmarks/records/step.txt", "benchmarks/records/stiff.txt",
            "benchmarks/records/vs_dedalus.txt"} <= named


@pytest.mark.parametrize("doc, record, lines", quotes(), ids=lambda x: x if isinstance(x, str) else "")
def test_quote_is_the_record(doc, record, lines):
    text = (REPO / record).read_text().splitlines()
    header = [line for line in text if line.startswith("# ")]
    output = [line for line in text if not line.startswith("# ")]
    assert any(line.startswith("# date: ") for line in header), record
    assert any(line.startswith("# machine: ") for line in header), record
    quoted_header = [line for line in lines if line.startswith("# ")]
    body = [line for line in lines if not line.startswith("# ")]
    assert {line.split(":")[0] for line in quoted_header} >= {"# date", "# machine"}, \
        f"{doc}: a quote of {record} names its date and machine"
    for line in quoted_header:
        assert line in header, (doc, line)
    assert body, (doc, record)
    starts = [i for i, line in enumerate(output) if line == body[0]]
    assert any(output[i:i + len(body)] == body for i in starts), \
        f"{doc}: the block quoting {record} is not a run of its lines"


def _rows(record, first_word_of_header, nth=0):
    """The rows, split in words, of the ``nth`` table of ``record`` whose header line starts
    with that word (up to a blank, ``#``, WARNING or "N warning(s)" line)."""
    text = (REPO / record).read_text().splitlines()
    start = [i for i, line in enumerate(text) if line.split()[:1] == [first_word_of_header]][nth]
    rows = []
    for line in text[start + 1:]:
        if not line.strip() or line.startswith(("WARNING", "#")) or "warning(s)" in line:
            break
        rows.append(line.split())
    return rows


def test_what_docs_scaling_says_of_its_record():
    """docs/scaling.md's reading of the measured points (section 3) holds for the record it
    quotes: at 256² and 64³ two ranks take 0.45–0.7 of one rank's time and the model is within
    25 % of them; at 128³ the model gives 0.45–0.65 of the measured 2-rank time."""
    rows = _rows("benchmarks/records/scaling.txt", "case")
    assert len(rows) == 6
    for model, grid, one, two, modelled, *_ in rows:
        one, two, modelled = float(one), float(two), float(modelled)
        if grid == "128x128x128":
            assert 0.45 <= modelled / two <= 0.65, (model, grid)
        else:
            assert 0.45 <= two / one <= 0.7, (model, grid)
            assert abs(modelled / two - 1) <= 0.25, (model, grid)


def test_what_readme_says_of_its_records():
    """README's Speed section, read against the records it quotes: a step takes 1.48 to 2.09
    times its floor; the pass floor's bound is 1.21 to 1.43 (beyond 1.3 for the integral model
    at 256² and 64³, within 0.1 of it elsewhere), and a step adds 2.2 to 3.7 times the passes'
    time to its floor; at 128³ the floor takes 1.2–1.4 s; every 256³ run fits in 12 GB; a
    fluctuating step costs 1.22 to 1.62 deterministic ones, at most 1.5 in four of the six
    cases; Dedalus is 45.8 to 74.1 times slower at equal error, 10 or more at every error."""
    rows = _rows("benchmarks/records/step.txt", "grid")
    assert len(rows) == 6
    ratios = [float(row[9]) for row in rows]                       # step/floor (median)
    assert (min(ratios), max(ratios)) == (1.48, 2.09)
    bounds = [float(row[12]) for row in rows]                      # (floor + passes)/floor
    assert (min(bounds), max(bounds)) == (1.21, 1.43)
    assert all(b < r for b, r in zip(bounds, ratios))
    beyond = {(row[0], row[1]) for row in rows if float(row[12]) > 1.3}
    assert beyond == {("256x256", "integral"), ("64x64x64", "integral")}
    assert all(1.3 - float(row[12]) < 0.1 for row in rows)
    added = [(float(row[8]) - float(row[7])) / float(row[11]) for row in rows]  # over passes
    assert (round(min(added), 1), round(max(added), 1)) == (2.2, 3.7)
    for row in rows:
        assert row[-1] == ("fits" if row[0].count("x") == 2 else "-"), row
    floors = {round(float(row[7]) / 1000, 1) for row in rows if row[0] == "128x128x128"}
    assert floors == {1.2, 1.4}                                     # s
    fluctuating = _rows("benchmarks/records/step.txt", "grid", nth=1)
    assert len(fluctuating) == 6
    costs = [float(row[5]) for row in fluctuating]
    assert (min(costs), max(costs)) == (1.22, 1.62)
    assert sum(cost <= 1.5 for cost in costs) == 4
    dedalus = [float(r[3]) for r in _rows("benchmarks/records/vs_dedalus.txt", "error")]
    assert len(dedalus) == 6 and (min(dedalus), max(dedalus)) == (45.8, 74.1)
