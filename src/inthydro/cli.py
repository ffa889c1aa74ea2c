"""The ``inthydro`` command: argument parsing, exit codes and wiring, nothing more.

Bad input prints one line naming the argument and the value and exits with status 2; ``--debug``
shows the traceback instead.
"""
from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import warnings

from . import __version__
from .parallel import launched_rank, launched_ranks
from .smoothing import kernel, kernel_names
from .study.names import REFERENCES


def kernel_table(kmax_r0: float = 30.0) -> str:
    """Every kernel in 1, 2, 3 D: σ/r0, c2 (Eq. 6), and the first zero and negative lobe of f̂
    within ``k r0 <= kmax_r0``."""
    head = (f"{'kernel':<15} {'d':>1} {'support':>8} {'sigma/r0':>9} {'c2':>9} "
            f"{'first zero k*r0':>16} {'negative lobe: min fhat at k*r0':>32}")
    lines = [head, "-" * len(head)]
    for name in kernel_names():
        ker = kernel(name, 1.0)
        for d in (1, 2, 3):
            zero, tol, lobe = ker.fhat_zero(d, kmax_r0)
            support = "r0" if ker.support else "inf"
            zero_s = "none" if zero is None else (
                f"{zero:.6f}" if tol < 1e-6 else f"{zero:.{max(0, -math.floor(math.log10(tol)))}f}±{tol:.0e}")
            lobe_s = "none" if lobe is None else f"{lobe[1]:.3e} at {lobe[0]:.3f}"
            lines.append(f"{name:<15} {d:>1} {support:>8} {ker.sigma(d):>9.6f} {ker.c2(d):>9.6f} "
                         f"{zero_s:>16} {lobe_s:>32}")
    lines.append(f"(zeros and lobes searched for k*r0 <= {kmax_r0:g}; "
                 "sigma^2 = <r^2>/d, c2 = M3/(2d(d+2)); "
                 "a zero of high order is fixed only to ± the band where |fhat| < 1e-14)")
    return "\n".join(lines)


#: the farthest ``kernels --kmax`` searches: the search samples f̂ every 0.005 in k r0
KMAX_LIMIT = 100.0
#: the commands that run under ``mpirun`` on several ranks: ``run`` distributed over the grid,
#: ``converge`` its runs split between the ranks; the others read and write files on one
#: process, and under ``mpirun`` rank 0 does their work alone (any run they build is its own:
#: ``build(case, serial=True)``), the other ranks returning at once
ON_RANKS = ("run", "converge")


def _cmd_kernels(args):
    if not (math.isfinite(args.kmax) and 0 < args.kmax <= KMAX_LIMIT):
        raise ValueError(f"kmax={args.kmax!r}: must be a number > 0 and <= {KMAX_LIMIT:g}")
    print(kernel_table(args.kmax))
    return 0


def _once_each(sets):
    """``sets``, with a warning for each key ``--set`` gives more than once (the last one is
    used: a command line may add an override to a base one, but it should not do so unseen)."""
    from .cases.schema import parse_set

    seen = {}
    for item in sets:
        section, key, value = parse_set(item)
        if (section, key) in seen and seen[section, key] != value:
            warnings.warn(f"{section}.{key}: given twice by --set ({seen[section, key]!r}, then "
                          f"{value!r}); the last, {value!r}, is used", UserWarning, stacklevel=2)
        seen[section, key] = value
    return sets


def _cmd_run(args):
    from .driver import run_case
    from .progress import Progress
    from .simulation import RunFailure

    root = launched_rank() == 0             # only rank 0 of an mpirun job prints
    from .models import fused
    from .progress import FIRST_STEP, WARMING

    progress = Progress(quiet=args.quiet or not root,
                        warming=FIRST_STEP if fused.cached() else WARMING)
    history = " ".join(["inthydro"] + list(args.argv))
    try:
        out, steps = run_case(args.case, _once_each(args.set), args.out, args.overwrite,
                              restart=args.restart,
                              progress=progress, history=history)
    except RunFailure as failure:
        progress.close()
        if root:
            print(f"inthydro: run failed: {failure}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as stop:
        progress.close()
        print(f"inthydro: interrupted ({_signal_name(stop)}); the finished frames are kept",
              file=sys.stderr)
        return _interrupted_status(stop)
    if not args.quiet and root:
        took = progress.timings()
        print(f"inthydro: {args.case}: {steps} step{'' if steps == 1 else 's'}, written to {out}"
              + (f" ({took})" if took else ""))
    return 0


def _cmd_plot(args):
    from .io.plot import plot_file
    from .study.plot import draw_study_file

    if args.time is not None and not math.isfinite(args.time):
        raise ValueError(f"time={args.time!r}: must be a finite number")
    what, t = plot_file(args.file, args.out, args.var, args.time, args.overwrite,
                        study=draw_study_file)
    print(f"inthydro: {what}" + ("" if t is None else f" at t = {t:.6g}") + f" drawn in {args.out}")
    return 0


def _list(kind, name):
    def parse(text):
        items = [item.strip() for item in text.split(",") if item.strip()]
        try:
            return [kind(item) for item in items]
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}={text!r}: expected a comma-separated list") from None
    return parse


def _cmd_converge(args):
    from .study import converge
    from .study.fit import summary

    log = None if args.quiet else (lambda line: print(line, file=sys.stderr, flush=True))
    ds = converge(args.case, args.r0, args.n, args.kernel, args.quadrature, args.reference,
                  _once_each(args.set), args.out, plot=args.plot, resume=args.resume,
                  overwrite=args.overwrite, log=log)
    if not args.quiet and launched_rank() == 0:      # under mpirun, rank 0 tells
        for line in summary(ds):
            print(line)
        print(f"inthydro: study written to {args.out}" + (f", plot to {args.plot}" if args.plot else ""))
    return 0


class Interrupted(KeyboardInterrupt):
    """A signal that ends a command as Ctrl-C does: SIGTERM, what cluster schedulers send."""

    def __init__(self, signum):
        super().__init__(signum)
        self.signum = signum


def _on_signal(signum, frame):
    raise Interrupted(signum)


def _signal_name(stop):
    return signal.Signals(getattr(stop, "signum", signal.SIGINT)).name


def _interrupted_status(stop):
    """128 + the signal's number, as a shell reports a command a signal ended: 130, 143."""
    return 128 + getattr(stop, "signum", signal.SIGINT)


class _Parser(argparse.ArgumentParser):
    """argparse's parser with the one-line error every other bad input gets (its default prints
    the whole usage block first); ``--help`` shows the usage."""

    def error(self, message):
        self.exit(2, f"inthydro: error: {message} (see {self.prog} --help)\n")


def build_parser():
    """The ``inthydro`` argument parser, with every subcommand."""
    parser = _Parser(
        prog="inthydro",
        description="Integral hydrodynamics (Romero-Rochin & Rubi 1998) on periodic grids.")
    parser.add_argument("--version", action="version", version=f"inthydro {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    # --debug also after the command; SUPPRESS keeps an earlier --debug from being reset
    common = _Parser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", required=True)
    add = lambda name, **kw: sub.add_parser(name, parents=[common], **kw)  # noqa: E731
    p = add("kernels", help="table of every kernel: sigma, c2, zeros of fhat")
    p.add_argument("--kmax", type=float, default=30.0, metavar="KR0",
                   help=f"search zeros and negative lobes of fhat up to k*r0 = KR0 (default 30, "
                        f"at most {KMAX_LIMIT:g})")
    p.set_defaults(func=_cmd_kernels)
    p = add("run", help="run a case file and write a netCDF file")
    p.add_argument("case", help="the case file (TOML), e.g. cases/taylor_green_2d.toml")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override a case key; VALUE is read as TOML, else as a string (repeatable)")
    p.add_argument("--out", metavar="FILE.nc", help="output file (default: the case name + .nc)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing output file")
    p.add_argument("--restart", metavar="FILE.nc",
                   help="continue from this file's last frame (appended to it, or to --out)")
    p.add_argument("--quiet", action="store_true", help="no progress and no summary")
    p.set_defaults(func=_cmd_run)
    p = add("plot", help="draw a field or the diagnostics of a run's file")
    p.add_argument("file", help="a file written by inthydro run or inthydro converge")
    p.add_argument("--var", help="a field (default rho), a diagnostic, or 'diagnostics' for all; "
                                 "for a study, the field whose errors to draw (default: all)")
    p.add_argument("--time", type=float, help="draw the frame nearest this time (default: last)")
    p.add_argument("--out", required=True, metavar="FIG.png", help="the image to write")
    p.add_argument("--overwrite", action="store_true", help="replace an existing image")
    p.set_defaults(func=_cmd_plot)
    p = add("converge", help="a convergence study in r0, n, kernel and quadrature")
    p.add_argument("case", help="the case file (TOML)")
    p.add_argument("--r0", type=_list(float, "r0"), required=True, metavar="LIST",
                   help="kernel widths, comma-separated")
    p.add_argument("--n", type=_list(int, "n"), metavar="LIST", help="cells per axis (default: the case's)")
    p.add_argument("--kernel", type=_list(str, "kernel"), metavar="LIST", help="kernels (default: the case's)")
    p.add_argument("--quadrature", type=_list(str, "quadrature"), metavar="LIST",
                   help="continuum and/or lattice (default continuum)")
    p.add_argument("--reference", default="navier-stokes", choices=REFERENCES)
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override a case key (repeatable)")
    p.add_argument("--out", required=True, metavar="STUDY.nc", help="the study's Dataset")
    p.add_argument("--plot", metavar="STUDY.png", help="a log-log figure with fitted slopes")
    again = p.add_mutually_exclusive_group()
    again.add_argument("--resume", action="store_true",
                       help="continue the study of --out: re-use its finished runs (cached in "
                            "STUDY.nc.runs/) and write the study and its figure again")
    again.add_argument("--overwrite", action="store_true",
                       help="start afresh: clear the cached runs and replace --out and --plot")
    p.add_argument("--quiet", action="store_true", help="no progress and no summary")
    p.set_defaults(func=_cmd_converge)
    from .particles.commands import register
    register(add)
    from .fluctuations.commands import register as register_fluctuations
    register_fluctuations(add)
    return parser


def _warn(message, category, filename, lineno, file=None, line=None):
    print(f"inthydro: warning: {message}", file=sys.stderr)


def main(argv=None):
    """``inthydro`` on ``argv`` (default ``sys.argv[1:]``): run the command, return its exit status."""
    # HDF5 locks a file open for writing against every reader; without the lock, xarray or ncview
    # can open a run's file while the run goes on (each frame is flushed as it completes).  Read
    # once by HDF5 when it loads, so set before netCDF4 is first imported.
    os.environ.setdefault("HDF5_USE_FILE_LOCKING", "FALSE")
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser.parse_args(argv)
    args.argv = argv
    warnings.showwarning = _warn
    root = launched_rank() == 0
    if not root:            # rank 0 alone prints, under mpirun: the others' would repeat it
        warnings.simplefilter("ignore")
    previous = signal.signal(signal.SIGTERM, _on_signal)
    try:
        if launched_ranks() > 1 and args.command not in ON_RANKS and not root:
            return 0                # the command's work is one process's: rank 0 does it
        return args.func(args)
    except (ValueError, OSError) as exc:
        if args.debug:
            raise
        if root:
            print(f"inthydro: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as stop:
        print(f"inthydro: interrupted ({_signal_name(stop)})", file=sys.stderr)
        return _interrupted_status(stop)
    finally:
        signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
