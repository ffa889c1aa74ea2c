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
