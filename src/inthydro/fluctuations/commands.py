"""``inthydro structure``: the structure factors of a run's file (registered by
:func:`inthydro.cli.build_parser`; docs/theory/fluctuations.md#structure-factors)."""
from __future__ import annotations

import math
import warnings

from .._checks import distinct_outputs, figure_path, require_extension
from .names import ERROR_METHODS


def _expected(text):
    """``rho=0.5,vx=1`` → ``{"rho": 0.5, "vx": 1.0}``."""
    out = {}
    for item in filter(None, (part.strip() for part in (text or "").split(","))):
        name, _, value = item.partition("=")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise ValueError(f"expected={text!r}: expected field=value pairs, comma-separated") from None
        if not (math.isfinite(out[name.strip()]) and out[name.strip()] > 0):
            raise ValueError(f"expected={text!r}: {name.strip()} must be a finite number > 0 "
                             "(a field's S_AA)")
    return out


def _mode(text):
    try:
        return tuple(int(v) for v in text.split(","))
    except ValueError:
        raise ValueError(f"mode={text!r}: expected integers m_x,m_y[,m_z]") from None


def _run_status(path):
    """The ``status`` a run's file records (None for a file without one)."""
    import netCDF4

    with netCDF4.Dataset(path) as ds:
        return getattr(ds, "status", None)


def _cmd_structure(args):
    from .plot import check_expected, plot_structure
    from .structure import dynamic_structure, static_structure

    require_extension("out", args.out, (".nc",), "the structure factors (netCDF)")
    distinct_outputs([("out", args.out, args.overwrite), ("plot", args.plot, args.overwrite)],
             [("file", args.file)])
    if args.plot:
        figure_path("plot", args.plot, args.overwrite)
    expected = _expected(args.expected)
    if expected and not args.plot:
        raise ValueError(f"expected={args.expected!r}: lines on the figure, which needs --plot")
    fields = [f.strip() for f in args.fields.split(",") if f.strip()] if args.fields else None
    if expected:            # checked against the fields the structure factors will have
        from ..io.frames import GridFrames
        from .structure import DEFAULT_FIELDS
        names = fields or [f for f in DEFAULT_FIELDS if f in GridFrames(args.file).names]
        check_expected(expected, names, "dynamic" if args.dynamic else "static")
    if args.dynamic:
        if args.errors is not None:
            raise ValueError(f"errors={args.errors!r}: only without --dynamic (the static "
                             "structure factors' errors)")
        if fields is not None and len(fields) != 1:
            raise ValueError(f"fields={args.fields!r}: --dynamic takes one field")
        modes = [_mode(m) for m in args.mode] or None
        S = dynamic_structure(args.file, fields[0] if fields else "rho", k=modes,
                              window=args.window, segment=args.segment, discard=args.discard)
    else:
        if args.mode or args.segment is not None:
            raise ValueError("mode/segment: only with --dynamic")
        S = static_structure(args.file, fields, args.discard, per_mode=not args.shells_only,
                             errors=args.errors or "auto")
    status = _run_status(args.file)
    if status and status != "completed":
        warnings.warn(f"file={str(args.file)!r}: the run's status is {status!r}; its last "
                      "frames may not be a fluid in equilibrium", UserWarning, stacklevel=2)
    S.attrs["source_file"] = str(args.file)
    S.to_netcdf(args.out)
    if args.plot:
        plot_structure(S, args.plot, expected, overwrite=True)
    if not args.quiet:
        what = "dynamic" if args.dynamic else "static"
        print(f"inthydro: {what} structure factors of {args.file} ({S.attrs['frames']} frames, "
              f"t = {S.attrs['time_first']:.6g} to {S.attrs['time_last']:.6g}) written to "
              f"{args.out}" + (f", figure to {args.plot}" if args.plot else ""))
    return 0


def register(add):
    """Add ``structure`` with ``add(name, help=…)`` (a sub-parser factory)."""
    p = add("structure", help="static (or --dynamic) structure factors of a run's frames")
    p.add_argument("file", help="a run's file (netCDF)")
    p.add_argument("--dynamic", action="store_true", help="S(k, omega) of one field (default rho)")
    p.add_argument("--discard", type=float, default=0.0, metavar="T",
                   help="leave out the frames before t_first + T (the transient)")
    p.add_argument("--fields", metavar="LIST",
                   help="comma-separated fields (default: those of rho, vx, vy, vz, T present)")
    p.add_argument("--mode", action="append", default=[], metavar="MX,MY[,MZ]",
                   help="--dynamic: a mode by its integer labels (repeatable; default: |k| shells); "
                        "a negative first label needs the = form, --mode=-1,2")
    p.add_argument("--window", default="hann", help="--dynamic: the window (scipy's names)")
    p.add_argument("--segment", type=int, metavar="FRAMES",
                   help="--dynamic: frames per segment (default: a quarter of them)")
    p.add_argument("--shells-only", action="store_true", help="no per-wavevector values")
    p.add_argument("--errors", choices=ERROR_METHODS, default=None,
                   help="static: how the shells' errors are estimated (default auto: markov "
                        "where the fields hold the run's state, else Sokal's window)")
    p.add_argument("--expected", metavar="FIELD=VALUE,...",
                   help="horizontal lines on the figure at these S_AA")
    p.add_argument("--out", required=True, metavar="S.nc", help="the structure factors (netCDF)")
    p.add_argument("--plot", metavar="S.png", help="the figure")
    p.add_argument("--overwrite", action="store_true", help="replace existing outputs")
    p.add_argument("--quiet", action="store_true", help="no summary line")
    p.set_defaults(func=_cmd_structure)
