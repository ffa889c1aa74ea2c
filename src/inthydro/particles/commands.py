"""``inthydro sample | compare | particles``: the particle commands' arguments and wiring
(registered by :func:`inthydro.cli.build_parser`)."""
from __future__ import annotations

import math
import os
import warnings

from .._checks import did_you_mean, distinct_outputs, require_extension

#: which kernel convention ``particles`` writes h in, by output format (the format's code)
FORMAT_CONVENTIONS = {"pysph": "pysph", "pysph-npz": "pysph", "lammps": "lammps-sdpd",
                      "sphinxsys": "sphinxsys"}


def _columns(text):
    """``ours=theirs,…`` → ``{"ours": "theirs"}``."""
    mapping = {}
    for item in filter(None, (part.strip() for part in text.split(","))):
        if "=" not in item:
            raise ValueError(f"columns={text!r}: expected ours=theirs pairs, comma-separated")
        ours, theirs = (s.strip() for s in item.split("=", 1))
        mapping[ours] = theirs
    return mapping


def _snapshot_options(p):
    p.add_argument("--format", help="the snapshot's format (default: from its extension or content)")
    p.add_argument("--columns", type=str, metavar="OURS=THEIRS,...",
                   help="read the snapshot's column THEIRS as our OURS (e.g. vx=u,rho=density)")
    p.add_argument("--array", help="the particle array of a PySPH file (default: fluid)")
    p.add_argument("--step", type=int, help="the snapshot of a LAMMPS dump by its timestep "
                                            "(default: the last)")
    p.add_argument("--allow-pickle", action="store_true",
                   help="read a PySPH .npz, which holds pickled objects: only for files you trust")
    p.add_argument("--time", type=float, help="the time of the points (default: the snapshot's "
                                              "own; required when it records none)")
    p.add_argument("--interpolate", choices=("linear", "cubic"),
                   help="between frames: linear (order 2) or cubic (order 4) in time")


def _read_points(args):
    from .formats import read_snapshot
    return read_snapshot(args.points, args.format, columns=_columns(args.columns or ""),
                         allow_pickle=args.allow_pickle, array=args.array, step=args.step)


def _time(args):
    if args.time is not None and not math.isfinite(args.time):
        raise ValueError(f"time={args.time!r}: must be a finite number")
    return args.time


def _cmd_sample(args):
    from .formats import write_snapshot
    from .sampling import sample

    require_extension("out", args.out, (".nc", ".csv"), "the values (netCDF or CSV)")
    distinct_outputs([("out", args.out, args.overwrite)], [("file", args.file), ("points", args.points)])
    ext = os.path.splitext(args.out)[1].lower()
    variables = [v.strip() for v in args.var.split(",")] if args.var else None
    values = sample(args.file, _read_points(args), _time(args), variables=variables,
                    interpolate=args.interpolate)
    if ext == ".nc":
        values.to_netcdf(args.out)
    else:
        write_snapshot(values, args.out, "csv", overwrite=True)
    print(f"inthydro: {values.sizes['particle']} points at t = {values.attrs['time']:.9g} "
          f"({values.attrs['method']}), written to {args.out}")
    return 0


def _cmd_compare(args):
    from ..io.plot import comparison_field, plot_comparison
    from .compare import compare
    from .._checks import figure_path

    require_extension("out", args.out, (".nc",), "the errors' file (netCDF)")
    distinct_outputs([("out", args.out, args.overwrite), ("plot", args.plot, args.overwrite)],
             [("file", args.file), ("snapshot", args.points)]
             + ([("reference", args.reference)] if args.reference else []))
    if args.plot:
        figure_path("plot", args.plot, args.overwrite)
    elif args.field is not None:
        raise ValueError(f"field={args.field!r}: the field of the figure, which needs --plot")
    errors = compare(args.file, _read_points(args), _time(args), weight=args.weight,
                     interpolate=args.interpolate, reference=args.reference)
    if args.plot:           # every option checked before anything is written
        comparison_field(errors, args.field)
    errors.to_netcdf(args.out)
    if args.plot:
        plot_comparison(errors, args.file, args.plot, args.field, overwrite=True)
    if not args.quiet:
        print(summary(errors))
        print(f"inthydro: errors written to {args.out}" + (f", figure to {args.plot}" if args.plot else ""))
    return 0


def summary(errors):
    """The error table ``compare`` prints."""
    lines = [f"t = {errors.attrs['time']:.9g}, {errors.attrs['particles']} particles, "
             f"{errors.attrs['weight']}-weighted",
             f"{'field':<6} {'L1':>11} {'L2':>11} {'Linf':>11} {'rel L2':>11}"]
    for i, f in enumerate(errors["field"].values):
        lines.append(f"{f:<6} " + " ".join(f"{float(errors[k][i]):11.4e}"
                                           for k in ("l1", "l2", "linf", "rel_l2")))
    sph = [f"{k} {float(errors[k]):.4e}" for k in ("speed_l1", "speed_linf", "p_l1") if k in errors]
    if sph:
        lines.append("SPH Taylor-Green metrics (equal weights): " + ", ".join(sph))
    if "budget_total" in errors:
        lines += budget(errors)
    missing = errors.attrs.get("not_compared", "")
    if missing:
        lines.append(f"not in the snapshot, not compared: {missing} (read a column of another "
                     "name with --columns, e.g. vx=u)")
    return "\n".join(lines)


def budget(errors):
    """The error budget's lines (``compare --reference``): L2 per field and of the velocity."""
    lines = [f"error budget against {errors.attrs['reference']} (L2): particle = snapshot - run, "
             "smoothing = run - reference, total = snapshot - reference",
             f"{'field':<8} {'particle':>11} {'smoothing':>11} {'total':>11}"]
    for i, f in enumerate(errors["field"].values):
        lines.append(f"{f:<8} " + " ".join(f"{float(errors[k][i]):11.4e}"
                                           for k in ("budget_particle", "budget_smoothing",
                                                     "budget_total")))
    if "velocity_total" in errors:
        lines.append(f"{'velocity':<8} " + " ".join(
            f"{float(errors[k]):11.4e}" for k in ("velocity_particle", "velocity_smoothing",
                                                   "velocity_total")))
    return lines


def _cmd_particles(args):
    from ..cases import build, load
    from .formats import FORMATS, write_snapshot
    from .initial import check_size, particle_state

    if args.format not in FORMATS:
        raise ValueError(f"format={args.format!r}: must be one of {', '.join(FORMATS)}"
                         f"{did_you_mean(args.format, FORMATS)}")
    require_extension("out", args.out, FORMATS[args.format].extensions, f"format {args.format!r}")
    if args.h is not None and not (math.isfinite(args.h) and args.h > 0):
        raise ValueError(f"h={args.h!r}: must be a number > 0")
    distinct_outputs([("out", args.out, args.overwrite)], [("case", args.case)])
    case, _ = load(args.case, args.set)
    run = build(case, serial=True)          # this process's alone, also under mpirun
    check_size(run.grid, args.spacing, args.out)
    h = args.h if args.h is not None else _smoothing_length(case, args)
    state = particle_state(run, args.spacing, args.layout, args.jitter, args.seed, h)
    state.attrs["case"] = os.fspath(args.case)
    write_snapshot(state, args.out, args.format, overwrite=args.overwrite)
    print(f"inthydro: {state.sizes['particle']} particles of {args.case} (spacing "
          f"{args.spacing:g}" + ("" if h is None else f", h = {h:.6g}") + f"), written to {args.out}")
    return 0


def _smoothing_length(case, args):
    """h of the case's kernel in the convention of ``--convention``, else of the output format's
    code, else of the case's own: an error when that code has no such kernel (give ``--h``); None,
    with a warning, for a run without a kernel (navier-stokes)."""
    from ..models.catalog import model_spec
    from ..smoothing.conventions import entry, smoothing_length

    kc, d = case["kernel"], len(case["grid"]["shape"])
    name = case["model"]["equations"]
    if not model_spec(name).uses_kernel or "r0" not in kc:
        warnings.warn(f"model.equations={name!r} has no kernel: no h written (give --h)",
                      stacklevel=2)
        return None
    ours = entry(kc["convention"], kc["name"], d).kernel
    convention = args.convention or FORMAT_CONVENTIONS.get(args.format) or kc["convention"]
    try:
        return smoothing_length(convention, ours, kc["r0"], d)
    except ValueError as exc:
        raise ValueError(f"{exc}; the file needs h in {convention}'s convention: give --h, or "
                         "--convention inthydro for h = r0") from None


def _run_and_points(p, points, out, out_help, **points_kw):
    """The two inputs of ``sample`` and ``compare`` (a run's file, the points) and ``--out``."""
    p.add_argument("file", help="a run's file (netCDF)")
    p.add_argument("points", help=points, **points_kw)
    p.add_argument("--out", required=True, metavar=out, help=out_help)


def register(add):
    """Add the particle commands with ``add(name, help=…)`` (a sub-parser factory)."""
    p = add("sample", help="the fields of a run at points (a CSV of x, y[, z] or a particle snapshot)")
    _run_and_points(p, "the points: CSV with x, y[, z] columns, or a particle snapshot",
                    "VALUES.nc|.csv", "the values at the points")
    p.add_argument("--var", metavar="LIST", help="the fields to sample, comma-separated (default: all)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing output file")
    _snapshot_options(p)
    p.set_defaults(func=_cmd_sample)

    p = add("compare", help="a particle snapshot's errors against a run at the particles' positions")
    _run_and_points(p, "the particle snapshot", "ERRORS.nc", "the errors (netCDF)", metavar="snapshot")
    p.add_argument("--reference", metavar="REF.nc",
                   help="a second run (e.g. navier-stokes beside the limit of the particle "
                        "code's scheme): print and store the error budget, particle (snapshot - "
                        "run), smoothing (run - reference) and total (snapshot - reference)")
    p.add_argument("--plot", metavar="FIG.png", help="particles coloured by error over the reference")
    p.add_argument("--field", help="the field of the figure (default: the speed)")
    p.add_argument("--weight", default="volume", choices=("volume", "mass", "count"),
                   help="average over particles weighted by volume m/rho (default), mass, or "
                        "equally (as PySPH's Taylor-Green metrics)")
    p.add_argument("--overwrite", action="store_true", help="replace existing outputs")
    p.add_argument("--quiet", action="store_true", help="no table")
    _snapshot_options(p)
    p.set_defaults(func=_cmd_compare)

    p = add("particles", help="particle initial conditions sampled from a case's initial state")
    p.add_argument("case", help="the case file (TOML)")
    p.add_argument("--spacing", type=float, required=True, metavar="DP",
                   help="the lattice spacing; it must divide the box lengths")
    p.add_argument("--layout", default="lattice", choices=("lattice", "perturbed"))
    p.add_argument("--jitter", type=float, default=0.0, metavar="J",
                   help="perturbed: each coordinate moved by up to ±J/2 spacings (0 <= J < 1)")
    p.add_argument("--seed", type=int, default=0, help="the jitter's random seed (default 0)")
    p.add_argument("--format", required=True, help="pysph, pysph-npz, lammps, sphinxsys, csv or npz")
    p.add_argument("--convention", help="write h in this code's kernel convention (default: the "
                                        "format's code, else the case's)")
    p.add_argument("--h", type=float, help="the smoothing length to write, overriding the kernel's")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override a case key (repeatable)")
    p.add_argument("--out", required=True, metavar="FILE", help="the particle file")
    p.add_argument("--overwrite", action="store_true", help="replace an existing file")
    p.set_defaults(func=_cmd_particles)
