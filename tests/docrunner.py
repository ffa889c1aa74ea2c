"""Run the code blocks of the project's Markdown documents (README.md, docs/*.md, docs/theory/*.md,
cases/README.md, analysis/README.md).

The rule: every code block in those documents is run by a test, and a number printed in them is
one a test asserts at the precision printed. This module is the format the documents follow;
``tests/test_docs.py`` runs every document with it, ``python tests/docrunner.py FILE.md …`` runs
the given documents and lists every failing block (not only the first).

Code blocks
    Only fenced blocks (three or more backticks) whose info string is exactly one of the languages
    below. A fence without a language, any other language, a ``~~~`` fence, an unclosed fence, and
    an indented (4-space) code block outside a fence and outside a list item are failures
    ("untested code block"), named by file and line.

``console``: shell commands and what a terminal shows
    A line starting with ``$ `` is a command; a trailing ``\\`` continues it onto the next line.
    The lines after a command, up to the next ``$ `` line, are its expected output; no other lines
    may come before the first command. Each command runs through ``bash -c`` with stdout and stderr
    on one pseudo-terminal (120 columns x 40 lines, stdin from /dev/null), so programs that draw
    progress bars on a terminal draw them. Its output is rendered as the terminal shows it: a
    carriage return moves back to the line's start and later text overwrites (``printf
    'abc\\rX\\n'`` shows ``Xbc``), backspace steps back one cell, ``ESC[K`` erases to the end of
    the line, every other ANSI escape (colours, cursor movement) is dropped, and trailing
    whitespace and blank lines are trimmed. The expected output is compared as by doctest with
    ELLIPSIS: ``...`` matches any text, across lines too. A command with no expected lines is only
    required to succeed.
    Every command must exit 0, unless its last line ends in the marker ``# exit N`` (a shell
    comment, so the command still reads as what a user types), e.g.
    ``$ inthydro run missing.toml  # exit 2``: then it must exit N. Each command has a timeout of
    300 s. A failure shows the command, its exit status and the full rendered output.
    Two commands are checked instead of run:
    ``pip install -e SPEC [&& REST]`` (also ``python -m pip …``): SPEC must be ``.`` or
    ``".[EXTRA]"`` (quoted; EXTRA, or several joined by commas, defined in pyproject.toml's
    ``[project.optional-dependencies]``); then REST, if any, runs as the command. Any other ``pip
    install`` is an error. ``pytest`` (alone, or as REST; a trailing ``# comment`` allowed) is
    CI's own command and is not run: pyproject.toml's ``[tool.pytest.ini_options]`` must name
    ``testpaths``, and the command may show no output and no exit marker.

``pycon``: Python sessions
    ``>>> `` / ``... `` lines with their expected outputs, run by the stdlib doctest with ELLIPSIS
    and NORMALIZE_WHITESPACE.

``python``: Python code without outputs
    ``exec``'d; it must not raise. A failure shows the block's first line, its place and the
    traceback (with the document's own line numbers).

``toml``
    Must parse with ``tomllib``; if it has a ``[grid]`` table it is a case and must also resolve
    with ``inthydro.cases.resolve`` (so it must be complete: required keys included).

``text``
    Shown, not run: equations, directory listings, tables whose numbers a test asserts elsewhere.

One run per document
    The blocks of a document run in order, in a fresh working directory that holds symlinks to the
    repository's ``cases/``, ``analysis/`` and ``benchmarks/`` (``inthydro run
    cases/taylor_green_2d.toml`` works and writes ``taylor_green_2d.nc`` there). The ``python``
    and ``pycon`` blocks of a document share one namespace and run in that directory, so a Python
    block sees the names of earlier Python blocks and the files of earlier console blocks. The
    environment of every block: ``PATH`` starts with the directory of the test's Python (its
    ``python`` and ``inthydro``), ``PYTHONPATH`` as the test's (made absolute),
    ``PYTHONUNBUFFERED=1``, ``XDG_CACHE_HOME`` inside the working directory,
    ``INTHYDRO_FFTW_EFFORT=FFTW_ESTIMATE`` and ``MPLBACKEND=Agg`` unless already set,
    ``TERM=xterm``. The run stops at the first failing block.
"""
import contextlib
import doctest
import fcntl
import io
import os
import pty
import re
import select
import shlex
import signal
import struct
import subprocess
import sys
import termios
import time
import tomllib
import traceback
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
LANGUAGES = ("console", "pycon", "python", "toml", "text")
LINKED = ("cases", "analysis", "benchmarks")
TIMEOUT = 300.0
COLUMNS, ROWS = 120, 40


class DocError(AssertionError):
    """A block that failed; the message starts with ``file:line``."""


@dataclass
class Block:
    name: str          # the document as reported (a path relative to the repository)
    path: Path
    line: int          # 1-based line of the opening fence
    lang: str
    body: list         # the lines between the fences
    problem: str = ""  # why the block is not a runnable one

    @property
    def where(self):
        return f"{self.name}:{self.line}"


def documents(repo=REPO):
    """The documents the rule covers."""
    return [repo / "README.md", *sorted((repo / "docs").glob("*.md")),
            *sorted((repo / "docs" / "theory").glob("*.md")), repo / "cases" / "README.md",
            repo / "analysis" / "README.md"]


# --- reading a document -----------------------------------------------------------------------

FENCE = re.compile(r"^(?P<indent> *)(?P<fence>`{3,}|~{3,})(?P<info>.*)$")
LIST_ITEM = re.compile(r"^ {0,3}([*+-]|\d+[.)])( |$)")


def parse(path, name=None):
    """Every code block of the document at ``path``, in order, runnable or not."""
    path = Path(path)
    name = name or path.name
    lines = path.read_text().splitlines()
    blocks, i, in_list, may_indent = [], 0, False, True
    while i < len(lines):
        line = lines[i]
        fence = FENCE.match(line)
        if fence:
            mark, indent = fence["fence"], len(fence["indent"])
            closing = re.compile(rf"^ *{re.escape(mark[0])}{{{len(mark)},}}\s*$")
            end = next((j for j in range(i + 1, len(lines)) if closing.match(lines[j])), None)
            body = [_dedent(text, indent) for text in lines[i + 1:end]]
            info = fence["info"].strip()
            problem = ("unclosed fence" if end is None
                       else "untested code block: a ~~~ fence (use ```)" if mark[0] == "~"
                       else "untested code block: a fence without a language" if not info
                       else f"untested code block: language {info!r} (one of {', '.join(LANGUAGES)})"
                       if info not in LANGUAGES else "")
            blocks.append(Block(name, path, i + 1, info, body, problem))
            i, may_indent = len(lines) if end is None else end + 1, True
            continue
        if not line.strip():
            i, may_indent = i + 1, True
            continue
        if LIST_ITEM.match(line):
            in_list = True
        elif not line.startswith(" "):
            in_list = False  # text at the margin ends any list
        if line.startswith("    ") and may_indent and not in_list:
            end = i
            while end < len(lines) and (lines[end].startswith("    ") or not lines[end].strip()):
                end += 1
            blocks.append(Block(name, path, i + 1, "", lines[i:end],
                                "untested code block: indented (fence it, with a language)"))
            i, may_indent = end, True
            continue
        i, may_indent = i + 1, line.startswith("#")  # an indented block may follow a heading
    return blocks


def _dedent(text, indent):
    return text[min(indent, len(text) - len(text.lstrip(" "))):]


# --- running a document -----------------------------------------------------------------------

def run_document(path, workdir, repo=REPO, name=None, timeout=TIMEOUT):
    """Run the blocks of ``path`` in order in ``workdir``; return those that ran (not ``text``).

    Raises :class:`DocError` at the first failing block."""
    ran = []
    with contextlib.closing(run_blocks(path, workdir, repo, name, timeout)) as results:
        for block, error in results:
            if error:
                raise DocError(f"{error}\n({len(ran)} block(s) of {block.name} passed before)")
            if block.lang != "text":
                ran.append(block)
    return ran


def run_blocks(path, workdir, repo=REPO, name=None, timeout=TIMEOUT):
    """Yield ``(block, error message or "")`` for every block, going on after a failure."""
    path, workdir, repo = Path(path), Path(workdir).resolve(), Path(repo)
    if name is None:
        name = path.relative_to(repo).as_posix() if path.is_relative_to(repo) else path.name
    for linked in LINKED:
        if (repo / linked).is_dir() and not (workdir / linked).exists():
            (workdir / linked).symlink_to(repo / linked, target_is_directory=True)
    session = Session(workdir, repo, timeout, {"__name__": "__docs__"})
    with _environ(environment(workdir)), contextlib.chdir(workdir):
        for block in parse(path, name):
            try:
                if block.problem:
                    raise DocError(f"{block.where}: {block.problem}")
                RUNNERS[block.lang](block, session)
            except DocError as exc:
                yield block, str(exc)
            else:
                yield block, ""


@dataclass
class Session:
    workdir: Path
    repo: Path
    timeout: float
    namespace: dict


def environment(workdir):
    """The environment of a document's blocks (see the module docstring)."""
    env = dict(os.environ)
    env["PATH"] = os.path.dirname(sys.executable) + os.pathsep + env.get("PATH", "")
    if env.get("PYTHONPATH"):
        env["PYTHONPATH"] = os.pathsep.join(os.path.abspath(p) if p else p
                                            for p in env["PYTHONPATH"].split(os.pathsep))
    env["PYTHONUNBUFFERED"] = "1"
    env["XDG_CACHE_HOME"] = str(Path(workdir) / ".cache")
    env.setdefault("INTHYDRO_FFTW_EFFORT", "FFTW_ESTIMATE")
    env.setdefault("MPLBACKEND", "Agg")
    env["TERM"] = "xterm"
    for sized in ("COLUMNS", "LINES"):  # the terminal's size is the pseudo-terminal's
        env.pop(sized, None)
    return env


@contextlib.contextmanager
def _environ(env):
    saved = dict(os.environ)
    os.environ.clear()
    os.environ.update(env)
    try:
        yield
    finally:
        os.environ.clear()
        os.environ.update(saved)


# --- console ----------------------------------------------------------------------------------

EXIT_MARK = re.compile(r"\s#\s*exit\s+(\d+)\s*$")
PIP = re.compile(r"(?:python3? -m )?pip install\b")
PIP_EDITABLE = re.compile(r"(?:python3? -m )?pip install -e (?P<spec>\S+)(?:\s*&&\s*(?P<rest>.*))?",
                          re.S)


@dataclass
class Command:
    line: int       # of the "$ " line
    text: str       # continuation lines joined with newlines, as bash reads them
    want: list
    status: int = 0


def commands(block):
    """The commands of a console block with their expected outputs and exit statuses."""
    found, lines, i = [], block.body, 0
    while i < len(lines):
        if not lines[i].startswith("$ "):
            if found:
                found[-1].want.append(lines[i])
            elif lines[i].strip():
                raise DocError(f"{block.name}:{block.line + 1 + i}: output before any command")
            i += 1
            continue
        start, text = i, lines[i][2:]
        while text.endswith("\\") and i + 1 < len(lines):
            i += 1
            text += "\n" + lines[i]
        mark = EXIT_MARK.search(text)
        found.append(Command(block.line + 1 + start, text, [], int(mark[1]) if mark else 0))
        i += 1
    return found


def run_console(block, session):
    for command in commands(block):
        where = f"{block.name}:{command.line}: $ {command.text}"
        text = _checked(command, where, session.repo)
        if text is None:
            continue
        status, got = terminal(text, session.workdir, os.environ, session.timeout)
        want = "\n".join(w.rstrip() for w in command.want).rstrip("\n")
        if status is None:
            raise DocError(f"{where}\ntimed out after {session.timeout:g} s; output:\n{got}")
        if status != command.status:
            raise DocError(f"{where}\nexit status {status} (expected {command.status}); "
                           f"output:\n{got}")
        if want and not doctest.OutputChecker().check_output(want + "\n", got + "\n",
                                                             doctest.ELLIPSIS):
            raise DocError(f"{where}\noutput differs (exit status {status})\n--- expected:\n"
                           f"{want}\n--- got:\n{got}")


def _checked(command, where, repo):
    """The shell text of ``command`` to run, after checking its pip and pytest parts; None when
    nothing is left to run."""
    text = command.text
    if PIP.match(text):
        editable = PIP_EDITABLE.fullmatch(text)
        if not editable:
            raise DocError(f"{where}\nonly `pip install -e .` or `pip install -e \".[EXTRA]\"` "
                           "(then `&& COMMAND`) may be shown")
        _check_spec(editable["spec"], where, repo)
        text = editable["rest"]
        if text is None:
            return None
    if EXIT_MARK.sub("", re.sub(r"\s+#.*$", "", text)).strip() == "pytest":
        if command.want or EXIT_MARK.search(text):
            raise DocError(f"{where}\n`pytest` is not run here: show no output or exit status")
        if not _pyproject(repo).get("tool", {}).get("pytest", {}).get("ini_options", {}).get(
                "testpaths"):
            raise DocError(f"{where}\npyproject.toml's [tool.pytest.ini_options] has no testpaths")
        return None
    return text


def _check_spec(spec, where, repo):
    unquoted = shlex.split(spec)[0] if spec[:1] in "'\"" else spec
    if unquoted == ".":
        return
    bracket = re.fullmatch(r"\.\[([\w.,-]+)\]", unquoted)
    if not bracket or unquoted == spec:
        raise DocError(f"{where}\nthe spec {spec!r} must be . or \".[EXTRA]\" (quoted: zsh globs [ ])")
    known = _pyproject(repo).get("project", {}).get("optional-dependencies", {})
    for extra in bracket[1].split(","):
        if extra not in known:
            raise DocError(f"{where}\n{extra!r} is not an extra of pyproject.toml "
                           f"(those are: {', '.join(known) or 'none'})")


def _pyproject(repo):
    return tomllib.loads((Path(repo) / "pyproject.toml").read_text())


def terminal(command, cwd, env, timeout):
    """Run ``bash -c command`` on a pseudo-terminal: ``(exit status or None on timeout, the
    rendered output)``."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", ROWS, COLUMNS, 0, 0))
    try:
        proc = subprocess.Popen(["bash", "-c", command], stdin=subprocess.DEVNULL, stdout=slave,
                                stderr=slave, cwd=cwd, env=env, start_new_session=True)
    finally:
        os.close(slave)
    chunks, deadline = [], time.monotonic() + timeout
    try:
        while (left := deadline - time.monotonic()) > 0:
            if not select.select([master], [], [], min(left, 0.2))[0]:
                if proc.poll() is not None:
                    break  # done, and quiet (a child of its own may still hold the terminal)
                continue
            try:
                data = os.read(master, 65536)
            except OSError:  # EIO: nothing holds the terminal open any more
                break
            if not data:
                break
            chunks.append(data)
        try:
            status = proc.wait(timeout=max(deadline - time.monotonic(), 0.01))
        except subprocess.TimeoutExpired:
            status = None
    finally:
        os.close(master)
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)  # its own session: the command and its children
            proc.wait()
    return status, render(b"".join(chunks).decode("utf-8", "replace"))


CONTROL = re.compile(r"\r|\x08|\x1b(?:\[[0-?]*[ -/]*[@-~]|\][^\x07\x1b]*(?:\x07|\x1b\\)|[@-Z\\-_])")


def render(raw):
    """What a terminal shows for ``raw`` (see the module docstring), trailing space trimmed."""
    return "\n".join(_render_line(line) for line in raw.split("\n")).rstrip()


def _render_line(text):
    cells, col, pos = [], 0, 0
    for control in [*CONTROL.finditer(text), None]:
        written = text[pos:control.start() if control else len(text)]
        cells[col:col + len(written)] = written
        col += len(written)
        if control is None:
            break
        pos, code = control.end(), control.group()
        if code == "\r":
            col = 0
        elif code == "\x08":
            col = max(col - 1, 0)
        elif code in ("\x1b[K", "\x1b[0K"):
            del cells[col:]
        elif code == "\x1b[2K":
            cells = [" "] * col
    return "".join(cells).rstrip()


# --- python, pycon, toml, text ----------------------------------------------------------------

def run_pycon(block, session):
    test = doctest.DocTestParser().get_doctest("\n".join(block.body) + "\n", {}, block.where,
                                               str(block.path), block.line)
    if not test.examples:
        raise DocError(f"{block.where}: a pycon block without a >>> line")
    test.globs = session.namespace  # shared, not doctest's copy
    report = io.StringIO()
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    if runner.run(test, out=report.write, clear_globs=False).failed:
        raise DocError(f"{block.where}: pycon block failed\n{report.getvalue()}")


def run_python(block, session):
    # padded so that tracebacks give the document's line numbers
    code = compile("\n" * block.line + "\n".join(block.body), str(block.path), "exec")
    try:
        exec(code, session.namespace)
    except (Exception, SystemExit) as exc:
        shown = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__.tb_next))
        first = next((b for b in block.body if b.strip()), "")
        raise DocError(f"{block.where}: python block `{first.strip()}` raised\n{shown}") from None


def run_toml(block, session):
    text = "\n".join(block.body)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise DocError(f"{block.where}: not valid TOML ({exc}; lines count from the block's "
                       "first line)") from None
    if "grid" in data:
        from inthydro.cases import resolve
        try:
            resolve(data)
        except ValueError as exc:
            raise DocError(f"{block.where}: a case that does not resolve: {exc}") from None


RUNNERS = {"console": run_console, "pycon": run_pycon, "python": run_python, "toml": run_toml,
           "text": lambda block, session: None}


def main(argv):
    """Run each document in a temporary directory, listing every failing block; status 1 if any."""
    import tempfile

    failed = False
    for doc in argv or documents():
        with tempfile.TemporaryDirectory() as workdir:
            ran = errors = 0
            with contextlib.closing(run_blocks(Path(doc).resolve(), workdir)) as results:
                for block, error in results:
                    ran += not block.problem and block.lang != "text"
                    errors += bool(error)
                    if error:
                        lines = error.splitlines()
                        short = lines if len(lines) <= 30 else [lines[0], "[…]", *lines[-25:]]
                        print("\n".join(short), "\n")
            print(f"== {doc}: {ran} runnable block(s), {errors} failure(s)\n")
            failed |= bool(errors)
    return int(failed)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
