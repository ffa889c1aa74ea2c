"""The documents' runner (tests/docrunner.py) on small documents written here."""
import os
import textwrap

import pytest

import docrunner

PYPROJECT = """\
[project]
name = "demo"
[project.optional-dependencies]
test = ["pytest"]
plot = ["matplotlib"]
[tool.pytest.ini_options]
testpaths = ["tests"]
"""


@pytest.fixture
def repo(tmp_path):
    """A repository of one pyproject.toml and a cases/ folder."""
    root = tmp_path / "repo"
    (root / "cases").mkdir(parents=True)
    (root / "cases" / "note.txt").write_text("from the repository\n")
    (root / "pyproject.toml").write_text(PYPROJECT)
    return root


def run(tmp_path, repo, markdown, **options):
    """Run ``markdown`` as a document of ``repo``; the blocks that ran."""
    doc = tmp_path / "doc.md"
    doc.write_text(textwrap.dedent(markdown).lstrip("\n"))
    work = tmp_path / "work"
    work.mkdir(exist_ok=True)
    return docrunner.run_document(doc, work, repo=repo, name="doc.md", **options)


def fails(tmp_path, repo, markdown, *fragments, **options):
    """Assert that the document fails with a message holding every fragment; the message."""
    with pytest.raises(docrunner.DocError) as caught:
        run(tmp_path, repo, markdown, **options)
    message = str(caught.value)
    for fragment in fragments:
        assert fragment in message, message
    return message


# --- console ----------------------------------------------------------------------------------

def test_console_passes_and_counts(tmp_path, repo):
    ran = run(tmp_path, repo, """
        Some text.

        ```console
        $ echo hello
        hello
        $ echo ignored
        $ cat cases/note.txt
        from the repository
        ```
        """)
    assert [(b.lang, b.line) for b in ran] == [("console", 3)]


def test_console_wrong_output_fails(tmp_path, repo):
    message = fails(tmp_path, repo, """
        ```console
        $ echo first
        first
        $ echo hello
        goodbye
        ```
        """, "doc.md:4: $ echo hello", "--- expected:\ngoodbye", "--- got:\nhello")
    assert "exit status 0" in message


def test_console_exit_status(tmp_path, repo):
    fails(tmp_path, repo, """
        ```console
        $ echo partial; exit 3
        partial
        ```
        """, "doc.md:2: $ echo partial; exit 3", "exit status 3 (expected 0)", "output:\npartial")
    run(tmp_path, repo, """
        ```console
        $ echo bad input >&2; exit 2  # exit 2
        bad input
        ```
        """)
    fails(tmp_path, repo, """
        ```console
        $ true  # exit 2
        ```
        """, "exit status 0 (expected 2)")


def test_console_stops_at_the_first_failure(tmp_path, repo):
    fails(tmp_path, repo, """
        ```console
        $ false
        ```

        ```console
        $ touch after
        ```
        """, "doc.md:2: $ false", "0 block(s) of doc.md passed before")
    assert not (tmp_path / "work" / "after").exists()


def test_ellipsis_spans_lines(tmp_path, repo):
    run(tmp_path, repo, """
        ```console
        $ printf 'a\\nb\\nc 1.234567\\nd\\n'
        a
        ...
        c 1.23...
        d
        ```
        """)
    fails(tmp_path, repo, """
        ```console
        $ printf 'a\\nb\\nc\\n'
        a
        ...
        z
        ```
        """, "output differs")


def test_continuation_lines(tmp_path, repo):
    run(tmp_path, repo, """
        ```console
        $ echo one \\
            two
        one two
        ```
        """)


def test_carriage_returns_render_as_the_terminal_shows(tmp_path, repo):
    run(tmp_path, repo, """
        ```console
        $ printf 'a\\rbb\\n'
        bb
        $ printf '[#   ] 25%%\\r[####] 100%%\\nwritten\\n'
        [####] 100%
        written
        $ printf 'abc\\rX\\n'
        Xbc
        ```
        """)
    fails(tmp_path, repo, """
        ```console
        $ printf 'a\\rbb\\n'
        a
        ```
        """, "--- got:\nbb")


def test_render():
    assert docrunner.render("10%\r50%\r100%\r\ndone\r\n") == "100%\ndone"
    assert docrunner.render("abcdef\rxy\x1b[K\n") == "xy"
    assert docrunner.render("\x1b[1;31mred\x1b[0m  \n\n") == "red"
    assert docrunner.render("ab\x08X\n") == "aX"


def test_commands_see_a_terminal_with_stderr_merged(tmp_path, repo):
    run(tmp_path, repo, """
        ```console
        $ python -c 'import sys; print(sys.stdout.isatty(), sys.stderr.isatty())'
        True True
        $ echo out; echo err >&2; echo out again
        out
        err
        out again
        $ python -c 'import shutil; print(shutil.get_terminal_size())'
        os.terminal_size(columns=120, lines=40)
        ```
        """)


def test_environment(tmp_path, repo, monkeypatch):
    monkeypatch.setenv("PYTHONPATH", "relative")
    run(tmp_path, repo, """
        ```console
        $ python -c 'import sys; print(sys.prefix)'
        {prefix}
        $ echo $PYTHONUNBUFFERED $PYTHONPATH $XDG_CACHE_HOME
        1 {cwd}/relative {work}/.cache
        ```
        """.format(prefix=docrunner.sys.prefix, cwd=os.getcwd(),
                   work=(tmp_path / "work").resolve()))


def test_timeout(tmp_path, repo):
    fails(tmp_path, repo, """
        ```console
        $ echo started; sleep 20
        ```
        """, "timed out after 0.5 s; output:\nstarted", timeout=0.5)


def test_output_before_a_command(tmp_path, repo):
    fails(tmp_path, repo, """
        ```console
        hello
        $ echo hello
        ```
        """, "doc.md:2: output before any command")


# --- pip and pytest ---------------------------------------------------------------------------

def test_pip_install_is_checked_not_run(tmp_path, repo):
    run(tmp_path, repo, """
        ```console
        $ pip install -e . && echo installed   # then a command
        installed
        $ pip install -e ".[test]" && pytest
        $ python -m pip install -e '.[test,plot]'
        $ pytest
        ```
        """)  # pytest, if it ran here, would exit 5: no tests in the working directory


@pytest.mark.parametrize("command, fragment", [
    ('pip install -e ".[docs]" && echo x', "'docs' is not an extra of pyproject.toml "
                                           "(those are: test, plot)"),
    ("pip install -e .[test]", "must be . or"),
    ("pip install -e ../other && echo x", "must be . or"),
    ("pip install numpy", "only `pip install -e .`"),
    ("pytest  # exit 1", "`pytest` is not run here"),
])
def test_pip_and_pytest_rejected(tmp_path, repo, command, fragment):
    fails(tmp_path, repo, f"""
        ```console
        $ {command}
        ```
        """, f"doc.md:2: $ {command}", fragment)


def test_pytest_needs_testpaths(tmp_path, repo):
    (repo / "pyproject.toml").write_text(PYPROJECT.replace('testpaths = ["tests"]', ""))
    fails(tmp_path, repo, """
        ```console
        $ pip install -e ".[test]" && pytest
        ```
        """, "has no testpaths")


# --- python and pycon -------------------------------------------------------------------------

def test_pycon(tmp_path, repo):
    run(tmp_path, repo, """
        ```pycon
        >>> 1 + 1
        2
        >>> print("a   b")
        a b
        >>> list(range(20))
        [0, 1, ..., 19]
        ```
        """)
    fails(tmp_path, repo, """
        Text.

        ```pycon
        >>> 1 + 1
        3
        ```
        """, "doc.md:3: pycon block failed", "line 4", "Expected:\n    3\nGot:\n    2")


def test_shared_namespace_and_files(tmp_path, repo):
    ran = run(tmp_path, repo, """
        ```console
        $ echo 42 > answer.txt
        ```

        ```python
        answer = int(open("answer.txt").read())
        ```

        ```pycon
        >>> answer + 1
        43
        >>> doubled = 2 * answer
        ```

        ```python
        assert doubled == 84
        ```
        """)
    assert [b.lang for b in ran] == ["console", "python", "pycon", "python"]


def test_python_failure_names_its_place(tmp_path, repo):
    fails(tmp_path, repo, """
        ```python
        x = 1

        y = x / 0
        ```
        """, "doc.md:1: python block `x = 1` raised", 'doc.md", line 4', "ZeroDivisionError")


def test_state_is_restored(tmp_path, repo):
    cwd, env = os.getcwd(), dict(os.environ)
    with pytest.raises(docrunner.DocError):
        run(tmp_path, repo, """
            ```python
            import os
            assert os.environ["PYTHONUNBUFFERED"] == "1"
            raise SystemExit(1)
            ```
            """)
    assert os.getcwd() == cwd and dict(os.environ) == env


# --- toml, text and blocks that are not run ---------------------------------------------------

CASE = """\
[grid]
shape = [16]
[kernel]
r0 = 0.3
[initial]
type = "sound_wave"
[time]
t_end = 0.1
"""


def test_toml(tmp_path, repo):
    run(tmp_path, repo, "```toml\ntitle = 'not a case'\n```\n\n```toml\n" + CASE + "```\n")
    fails(tmp_path, repo, "```toml\nkey = \n```\n", "doc.md:1: not valid TOML")
    fails(tmp_path, repo, "```toml\n" + CASE.replace("r0", "rr0") + "```\n",
          "doc.md:1: a case that does not resolve: kernel.rr0: unknown key")


def test_text_is_shown_not_run(tmp_path, repo):
    assert run(tmp_path, repo, "```text\n$ false\n>>> 1/0\n```\n") == []


@pytest.mark.parametrize("markdown, fragment", [
    ("Text.\n\n```\n$ echo hi\n```\n", "doc.md:3: untested code block: a fence without a language"),
    ("```bash\necho hi\n```\n", "doc.md:1: untested code block: language 'bash'"),
    ("```console extra\n$ echo hi\n```\n", "language 'console extra'"),
    ("~~~console\n$ echo hi\n~~~\n", "doc.md:1: untested code block: a ~~~ fence"),
    ("Text.\n\n    $ echo hi\n\nMore.\n", "doc.md:3: untested code block: indented"),
    ("## Heading\n    $ echo hi\n", "doc.md:2: untested code block: indented"),
    ("```text\nx\n```\n    $ echo hi\n", "doc.md:4: untested code block: indented"),
    ("```console\n$ echo hi\n", "doc.md:1: unclosed fence"),
])
def test_untested_blocks_are_failures(tmp_path, repo, markdown, fragment):
    fails(tmp_path, repo, markdown, fragment)


def test_indented_text_that_is_no_code_block(tmp_path, repo):
    assert run(tmp_path, repo, """
        * a list item
          continued

              indented in the item
        * another
        1. numbered

               also in the item

        A paragraph
            with an indented continuation line.
        """) == []
