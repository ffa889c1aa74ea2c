"""Every code block of README.md, docs/*.md and cases/README.md runs, in the format that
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
    if not ran:
        warnings.warn(f"{name}: no block of this document runs", stacklevel=1)
