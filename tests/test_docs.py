"""Every code block of README.md, docs/*.md, cases/README.md and analysis/README.md runs, in the format that
tests/docrunner.py states, and shows what it prints."""
import warnings

import pytest

import docrunner

DOCUMENTS = docrunner.documents()


@pytest.mark.parametrize("document", DOCUMENTS,
                         ids=[d.relative_to(docrunner.REPO).as_posix() for d in DOCUMENTS])
def test_document(document, tmp_path, record_property):
    name = document.relative_to(docrunner.REPO).as_posix()
    try:
        ran, failure = docrunner.run_document(document, tmp_path, name=name), None
    except docrunner.DocError as exc:
        failure = str(exc)
    if failure:  # outside the except: the message alone, not the runner's traceback
        pytest.fail(failure, pytrace=False)
    counts = {lang: sum(b.lang == lang for b in ran) for lang in docrunner.LANGUAGES}
    summary = ", ".join(f"{n} {lang}" for lang, n in counts.items() if n) or "nothing"
    record_property("blocks_run", len(ran))
    print(f"{name}: ran {summary} ({', '.join(str(b.line) for b in ran)})")
    # a document without fenced blocks (docs/results.md: its numbers are test_analysis.py's)
    # has nothing to run; one whose blocks exist but none ran would be a runner's fault
    if not ran and "```" in document.read_text():
        warnings.warn(f"{name}: no block of this document runs", stacklevel=1)


def test_citations_name_what_the_repository_holds():
    """The code and docs cite docs/theory.md by section (§N), never the steering notes that the
    repository does not hold, and every section they cite exists."""
    import re
    repo = docrunner.REPO
    theory = (repo / "docs" / "theory.md").read_text()
    sections = {int(n) for n in re.findall(r"^## (\d+)\. ", theory, flags=re.M)}
    assert sections == set(range(1, max(sections) + 1))
    files = [p for top in ("src", "tests", "analysis", "benchmarks", "cases", "docs")
             for p in (repo / top).rglob("*") if p.suffix in (".py", ".md", ".toml")]
    files += [repo / "README.md"]
    cited = set()
    for path in files:
        text = path.read_text()
        for name in ("EQUATIONS" + ".md", "DESIGN" + ".md"):
            assert name not in text, (path, name)
        cited |= {int(n) for n in re.findall(r"theory\.md §(\d+)", text)}
        if path.parent.name == "docs" or path.name == "README.md":
            cited |= {int(n) for n in re.findall(r"§(\d+)", text) if path.name != "theory.md"}
    assert cited and cited <= sections, sorted(cited - sections)
