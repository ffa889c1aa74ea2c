"""Every code block of README.md, docs/*.md, docs/theory/*.md, cases/README.md and
analysis/README.md runs, in the format that tests/docrunner.py states, and shows what it prints."""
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
    # a document without fenced blocks (docs/results.md: its numbers are test_analysis.py's) or
    # with only `text` ones (docs/parallel.md's MPI commands) has nothing to run; one whose
    # runnable blocks exist but none ran would be a runner's fault
    if not ran and any(block.lang != "text" for block in docrunner.parse(document)):
        warnings.warn(f"{name}: no block of this document runs", stacklevel=1)


def test_citations_name_what_the_repository_holds():
    """The code and docs cite the theory by its pages' named anchors
    (``docs/theory/laws.md#nyquist``, in the docs a link ``theory/laws.md#nyquist`` or ``#nyquist``
    on the same page), never by the section numbers (§N) of the single page it was, nor the steering
    notes that the repository does not hold; every page and anchor cited exists."""
    import re
    repo = docrunner.REPO
    pages = {p.name: p.read_text() for p in (repo / "docs" / "theory").glob("*.md")}
    anchors = {name: set(re.findall(r'^<a id="([\w-]+)"></a>$', text, flags=re.M))
               for name, text in pages.items()}
    assert sum(map(len, anchors.values())) >= 15 and all(anchors.values()), anchors
    files = [p for top in ("src", "tests", "analysis", "benchmarks", "cases", "docs", "examples")
             for p in (repo / top).rglob("*") if p.suffix in (".py", ".md", ".toml")
             and "__pycache__" not in p.parts]
    files += [repo / "README.md", repo / "pyproject.toml"]
    cited, wrong = set(), []
    section = re.compile(r"(?<![\w.§])§([1-9]|1[0-5])(?![\d]|\.\d)")   # a number of the old page
    for path in files:
        text = path.read_text()
        rel = path.relative_to(repo).as_posix()
        for name in ("EQUATIONS" + ".md", "DESIGN" + ".md"):
            assert name not in text, (path, name)
        assert "theory.md " + "§" not in text, f"{rel}: cites docs/theory.md by section number"
        if path.suffix == ".md":
            wrong += [f"{rel}: {m[0]!r}" for m in section.finditer(text)]
        for page, anchor in re.findall(r"theory/([\w-]+\.md)(?:#([\w-]+))?", text):
            cited.add((rel, page, anchor))
        if path.parent == repo / "docs" / "theory":
            for page, anchor in re.findall(r"\]\(([\w-]+\.md)?#([\w-]+)\)", text):
                cited.add((rel, page or path.name, anchor))
    assert not wrong, f"theory cited by section number, not anchor: {wrong}"
    missing = [f"{rel}: {page}#{anchor}" for rel, page, anchor in sorted(cited)
               if page not in anchors or (anchor and anchor not in anchors[page])]
    assert len(cited) > 100 and not missing, missing


def test_no_file_cites_a_work_tracker_number():
    """A reader of the repository cannot see the work tracker the project was built with: no
    file of the tree cites one of its numbered items (an issue, a stop, a ticket, a pull
    request, a bare ``#N``) or names a scheme or a test after an issue; each says what it
    means instead."""
    import re
    repo = docrunner.REPO
    numbered = re.compile(r"\b(?:issue|stop|ticket)s?\s*(?:#|no\.?)?\s*\d+|\bthe\s+issue's|"
                          r"\bissue\s*#|(?<![\w&#/])#\d+\b", re.I)
    pull = re.compile(r"\bPRs?\s*#?\s*\d+")
    files = [p for top in ("src", "tests", "docs", "examples", "analysis", "benchmarks", "cases",
                           ".ci") if (repo / top).is_dir()
             for p in (repo / top).rglob("*") if p.is_file()
             and (p.suffix in (".py", ".md", ".toml", ".txt", ".in", ".json") or p.name == "run")]
    files += [repo / name for name in ("README.md", "pyproject.toml") if (repo / name).exists()]
    assert len(files) > 100
    cited = []
    for path in files:
        text = path.read_text(errors="replace")
        for match in (*numbered.finditer(text), *pull.finditer(text)):
            line = text.count("\n", 0, match.start()) + 1
            cited.append(f"{path.relative_to(repo)}:{line}: {match.group(0)!r}")
    assert not cited, "\n".join(cited)


def test_every_command_the_documents_name_is_one_the_cli_has():
    """``inthydro X`` in a console block's command or an inline code span, and each one-word
    code span X after the word "command(s)" in its sentence (every command other than `run`
    (`converge`, ...)), in README.md, docs/*.md, cases/README.md and analysis/README.md, is a
    subcommand of ``inthydro``: not one a reader would type and be told does not exist."""
    import argparse
    import re

    from inthydro.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    commands = set(sub.choices)
    fence = re.compile(r"^(`{3,})(\w*)[^\n]*\n(.*?)^\1[ \t]*$", re.S | re.M)
    named = re.compile(r"(?:^|[\s;&|(])inthydro[ \t]+([a-z][\w-]*)")
    listed = re.compile(r"\bcommands?\b((?:[^.:;`]|`[^`]*`)*)")
    unknown, seen = [], set()
    for document in DOCUMENTS:
        text = document.read_text()
        found = [c for m in fence.finditer(text) if m.group(2) == "console"
                 for line in m.group(3).splitlines() if line.startswith("$ ")
                 for c in named.findall(line[2:])]
        prose = fence.sub("", text)
        found += [c for span in re.findall(r"`([^`\n]+)`", prose) for c in named.findall(span)]
        found += [c for m in listed.finditer(prose)
                  for c in re.findall(r"`([a-z][a-z-]*)`", m.group(1))]
        seen |= set(found)
        name = document.relative_to(docrunner.REPO).as_posix()
        unknown += [f"{name}: inthydro {c}" for c in dict.fromkeys(found) if c not in commands]
    assert not unknown, f"not commands of inthydro ({', '.join(sorted(commands))}): {unknown}"
    assert {"run", "sample", "structure"} <= seen         # the search finds what is there
