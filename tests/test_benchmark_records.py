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
            "benchmarks/records/profile.txt",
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
    """docs/performance.md's reading of the measured points (Scaling, section 3) holds for the record it
    quotes: at 256² two ranks take 0.69–0.71 of one rank's time and the model is 21–22 % below
    them; at 64³ and 128³ two ranks take 0.85–1.26 of one rank's time and the model gives
    0.43–0.64 of the measured 2-rank time."""
    rows = _rows("benchmarks/records/scaling.txt", "case")
    assert len(rows) == 6
    small, large = [], []
    for model, grid, one, two, modelled, *_ in rows:
        one, two, modelled = float(one), float(two), float(modelled)
        (small if grid == "256x256" else large).append((two / one, modelled / two))
    span = lambda values: (round(min(values), 2), round(max(values), 2))  # noqa: E731
    assert len(small) == 2 and len(large) == 4
    assert span([s for s, _ in small]) == (0.69, 0.71)
    assert span([1 - m for _, m in small]) == (0.21, 0.22)
    assert span([s for s, _ in large]) == (0.85, 1.26)
    assert span([m for _, m in large]) == (0.43, 0.64)


def test_what_readme_says_of_its_records():
    """docs/performance.md's Speed section, read against the records it quotes: 148 and 108 transforms a 3D
    step; a step takes 1.61 to 2.31 times its floor; the pass floor's bound is 1.22 to 1.32, at
    most 0.08 below 1.3 and at or past it for the reference at 256² (0.32 of the floor) and the
    integral model at 64³ (0.30), and a step adds 2.6 to 4.3 times the passes' time to its
    floor; at 128³ the floor takes 0.6 s (reference) and 0.8 s (integral), floor times bound 0.7
    and 1.0 s; one 256² forward transform 0.111 and 0.104 ms; every 256³ run fits in 12 GB
    (10.2–10.7 GB); a fluctuating step costs 1.25 to 1.49 deterministic ones, at most 1.3 in one
    of the six cases (the reference's at 128³), the chunked PCG64 streams 1.09 to 1.23 times the
    counter-based normals' step; the integral model's 23 transforms an evaluation and 6 more for
    its noise make 1.26; Dedalus is 45.6 to 70.0 times slower at equal error, 10 or more at every
    error."""
    rows = _rows("benchmarks/records/step.txt", "grid")
    assert len(rows) == 6
    by = {(row[0], row[1]): row for row in rows}
    assert {row[4] for row in rows if row[0].count("x") == 2} == {"148", "108"}
    assert by["64x64x64", "integral"][4] == "148" and by["64x64x64", "navier-stokes"][4] == "108"
    ratios = [float(row[9]) for row in rows]                       # step/floor (median)
    assert (min(ratios), max(ratios)) == (1.61, 2.31)
    bounds = [float(row[12]) for row in rows]                      # (floor + passes)/floor
    assert (min(bounds), max(bounds)) == (1.22, 1.32)
    assert all(b < r for b, r in zip(bounds, ratios))
    assert max(round(1.3 - b, 2) for b in bounds) == 0.08
    assert [(r[0], r[1], float(r[12])) for r in rows if float(r[12]) >= 1.3] == [
        ("256x256", "navier-stokes", 1.32), ("64x64x64", "integral", 1.30)]
    added = [(float(row[8]) - float(row[7])) / float(row[11]) for row in rows]  # over passes
    assert (round(min(added), 1), round(max(added), 1)) == (2.6, 4.3)
    for row in rows:
        assert row[-1] == ("fits" if row[0].count("x") == 2 else "-"), row
    sizes = [float(row[-2]) for row in rows if row[0].count("x") == 2]    # 256³ GB
    assert (min(sizes), max(sizes)) == (10.2, 10.7)       # docs/api.md's paragraph on the fused kernels
    large = {name: by["128x128x128", name] for name in ("navier-stokes", "integral")}
    assert {n: round(float(r[7]) / 1000, 1) for n, r in large.items()} == {
        "navier-stokes": 0.6, "integral": 0.8}                      # floors, s
    assert {n: round(float(r[7]) * float(r[12]) / 1000, 1) for n, r in large.items()} == {
        "navier-stokes": 0.7, "integral": 1.0}                      # floor × bound, s
    assert (by["256x256", "integral"][5], by["256x256", "navier-stokes"][5]) == ("0.111", "0.104")
    fluctuating = _rows("benchmarks/records/step.txt", "grid", nth=1)
    assert len(fluctuating) == 6
    costs = [float(row[5]) for row in fluctuating]
    assert (min(costs), max(costs)) == (1.25, 1.49)
    assert [(r[0], r[1]) for r in fluctuating if float(r[5]) <= 1.3] == [
        ("128x128x128", "navier-stokes")]
    against = [float(row[7]) for row in fluctuating]                # pcg64/philox
    assert (min(against), max(against)) == (1.09, 1.23)
    per_rhs = int(by["256x256", "integral"][4]) // 4                # RK4: four evaluations
    from inthydro import Grid, Interpolant, kernel
    from inthydro.fluid import IdealGas, Transport
    from inthydro.models.integral import IntegralModel
    model = IntegralModel(Interpolant(Grid((16, 16)), kernel("gaussian", 0.5)),
                          IdealGas(1.0, 5 / 3), Transport(0.01, 0.005, 0.02))  # step.py's fluid
    plain, noisy = model.fft_count(), model.fft_count(random=True)
    noise = sum(noisy.values()) - sum(plain.values())               # d(d+1)/2 + d fwd, I·Q inv
    assert sum(plain.values()) == per_rhs
    assert (per_rhs, noise, round((per_rhs + noise) / per_rhs, 2)) == (23, 6, 1.26)
    dedalus = [float(r[3]) for r in _rows("benchmarks/records/vs_dedalus.txt", "error")]
    assert len(dedalus) == 6 and (min(dedalus), max(dedalus)) == (45.6, 70.0)


def test_what_docs_say_of_the_profile_of_a_step():
    """docs/performance.md's profile, read against its record: step/bound 1.31 to 1.87, nearest
    at 128³; the transforms in a step at their floor (−0.05 to 0.12 of the bound), the pointwise
    passes 0.29 to 0.91; the kernels 1.3 to 3.2 times their own least traffic, the assembly 2.2
    to 2.8, ns_flux 3.0 to 3.2; the passes as made move 1.65 to 1.84 times the bound's least
    traffic; step/(floor + own) 1.15 to 1.65, 1.15 at 128³."""
    rows = [r for r in _rows("benchmarks/records/profile.txt", "grid") if "x" in r[0]]
    assert len(rows) == 6
    span = lambda values: (min(values), max(values))  # noqa: E731
    ratio = {(r[0], r[1]): float(r[4]) for r in rows}
    assert span(ratio.values()) == (1.31, 1.87)
    assert min(ratio, key=ratio.get)[0] == "128x128x128"
    assert span([float(r[14]) for r in rows]) == (-0.05, 0.12)       # fft excess / bound
    assert span([float(r[15]) for r in rows]) == (0.29, 0.91)        # pointwise excess / bound
    kernels = [(name, float(x.strip("()x"))) for r in rows
               for name, x in zip(r[16::2], r[17::2])]
    assert span([x for _, x in kernels]) == (1.3, 3.2)
    assert span([x for n, x in kernels if n.startswith("integral_assemble=")]) == (2.2, 2.8)
    assert span([x for n, x in kernels if n.startswith("ns_flux=")]) == (3.0, 3.2)
    own = [float(r[12]) / float(r[11]) for r in rows]                 # own / passes
    assert (round(min(own), 2), round(max(own), 2)) == (1.65, 1.84)
    against = {(r[0], r[1]): float(r[13]) for r in rows}              # step / (floor + own)
    assert span(against.values()) == (1.15, 1.65)
    assert [k for k, v in against.items() if v <= 1.15] == [
        ("128x128x128", "integral"), ("128x128x128", "navier-stokes")]

def test_what_docs_say_of_threads_and_start_up():
    """docs/performance.md's Threads and Start-up, read against their records: every core took
    1.50-1.67 times one thread's step at 32² and 0.93-1.22 at 64² and 128², where the rule takes
    one thread; the rule's two threads take 0.58-0.88 of one thread's time from 192² and 32³ up;
    no grid is slower by default than on one thread (the benchmark's own count); --help 0.253 s,
    a 32² run's first frame 0.420 s after its start, its first step 0.980 s (medians)."""
    rows = _rows("benchmarks/records/threads.txt", "grid")
    assert len(rows) == 18
    median = lambda row, column: float(row[column])  # noqa: E731  (default/1: 6, all/1: 8)
    small = {r[0]: [] for r in rows}
    for row in rows:
        small[row[0]].append(row)
    span = lambda values: (min(values), max(values))  # noqa: E731
    assert span([median(r, 8) for r in small["32x32"]]) == (1.50, 1.67)
    assert span([median(r, 8) for g in ("64x64", "128x128") for r in small[g]]) == (0.93, 1.22)
    assert all(r[2] == "1" for g in ("32x32", "64x64", "128x128") for r in small[g])
    two = [r for r in rows if r[2] == "2"]
    assert len(two) == 12 and span([median(r, 6) for r in two]) == (0.58, 0.88)
    text = (REPO / "benchmarks/records/threads.txt").read_text()
    assert "0 grid(s) slower by default than on one thread" in text
    startup = {line[:28].strip(): line[28:].split()
               for line in (REPO / "benchmarks/records/startup.txt").read_text().splitlines()
               if not line.startswith("#") and len(line) > 28}
    assert startup["inthydro --help"][0] == "0.253"
    assert startup["… to its first frame"][0] == "0.420"
    assert startup["… its first step"][0] == "0.980"
