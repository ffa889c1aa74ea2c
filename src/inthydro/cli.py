"""The ``inthydro`` command: argument parsing, exit codes and wiring, nothing more.

Bad input prints one line naming the argument and the value and exits with status 2; ``--debug``
shows the traceback instead.
"""
from __future__ import annotations

import argparse
import math
import sys

from . import __version__
from .smoothing import kernel, kernel_names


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
                 "an even-order zero is fixed only to ± the band where |fhat| < 1e-14)")
    return "\n".join(lines)


def _cmd_kernels(args):
    if not (math.isfinite(args.kmax) and args.kmax > 0):
        raise ValueError(f"kmax={args.kmax!r}: must be a finite number > 0")
    print(kernel_table(args.kmax))
    return 0


def _cmd_run(args):
    from .driver import run_case
    from .simulation import RunFailure

    try:
        out, steps = run_case(args.case, args.set, args.out, args.overwrite)
    except RunFailure as failure:
        print(f"inthydro: run failed: {failure}", file=sys.stderr)
        return 1
    print(f"inthydro: {args.case}: {steps} steps, written to {out}")
    return 0


def build_parser():
    parser = argparse.ArgumentParser(
        prog="inthydro",
        description="Integral hydrodynamics (Romero-Rochin & Rubi 1998) on periodic grids.")
    parser.add_argument("--version", action="version", version=f"inthydro {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("kernels", help="table of every kernel: sigma, c2, zeros of fhat")
    p.add_argument("--kmax", type=float, default=30.0, metavar="KR0",
                   help="search zeros and negative lobes of fhat up to k*r0 = KR0 (default 30)")
    p.set_defaults(func=_cmd_kernels)
    p = sub.add_parser("run", help="run a case file and write a netCDF file")
    p.add_argument("case", help="the case file (TOML), e.g. cases/taylor_green_2d.toml")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override a case key; VALUE is read as TOML, else as a string (repeatable)")
    p.add_argument("--out", metavar="FILE.nc", help="output file (default: the case name + .nc)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing output file")
    p.set_defaults(func=_cmd_run)
    return parser


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (ValueError, OSError) as exc:
        if args.debug:
            raise
        print(f"inthydro: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
