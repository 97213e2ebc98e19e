"""``frictionnet prepare``: log → training patterns (CSV/Parquet + PATTERNS.json + figure)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..errors import InputError, ParameterError
from . import _common as c
from ._rig import add_rig_option, rig_from_args

__all__ = ["add_parser", "run"]

# parameter name in library errors -> the option a user of this command wrote
_OPTION_OF = {"mass_kg": "--mass", "area_m2": "--area", "area_a_m2": "--area-a",
              "area_b_m2": "--area-b", "decimate": "--decimate",
              "window": "--window", "polyorder": "--polyorder", "cutoff_hz": "--cutoff-hz",
              "order": "--filter-order", "edge": "--edge"}


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register the ``prepare`` sub-command."""
    p = subparsers.add_parser(
        "prepare", help="log → training patterns (force, velocity, acceleration, friction)",
        description="Read a log (CSV), filter and differentiate position without phase lag and "
                    "write training patterns e1 = A·(pa − pb) (or the logged force), e2 = ẏ, "
                    "FAc = e1 − M·ÿ, with PATTERNS.json settings and a figure "
                    "(force, velocity, friction vs time). Row numbers in errors are file "
                    "lines (header = line 1).")
    p.add_argument("log", metavar="LOG.csv",
                   help="the log: comma-delimited CSV (quoted names/numbers, spaces around "
                        "fields, UTF-8 BOM, CRLF accepted) or .parquet; a LOG.json beside it "
                        "is read")
    p.add_argument("--out", required=True, metavar="PATTERNS.csv",
                   help="patterns file (.csv, or .parquet)")
    p.add_argument("--mass", type=float, metavar="KG",
                   help="moving mass M [kg] (default: the log's metadata; without it, give "
                        "--mass or --estimate-mass)")
    p.add_argument("--estimate-mass", action="store_true",
                   help="estimate M by inverse-dynamics least squares (force = M·a + Fv·v + "
                        "Fc·sign(v) + offset), recorded with its standard deviation")
    p.add_argument("--area", type=float, metavar="M2",
                   help="piston area A [m²] of a double-rod cylinder, pressure logs only "
                        "(default: the log's metadata)")
    p.add_argument("--area-a", type=float, metavar="M2",
                   help="single-rod cylinder: piston-side area Aa [m²] (with --area-b; "
                        "force = pa·Aa − pb·Ab)")
    p.add_argument("--area-b", type=float, metavar="M2",
                   help="single-rod cylinder: rod-side (annulus) area Ab [m²]")
    p.add_argument("--column", action="append", metavar="NAME=SOURCE",
                   help="map canonical column NAME (t, y, pa, pb, force, v = a measured "
                        "velocity, true_friction, true_v) to the log's SOURCE column; "
                        "repeatable")
    p.add_argument("--unit", action="append", metavar="NAME=UNIT",
                   help="unit of canonical column NAME in the log (m, mm, um; Pa, kPa, bar, "
                        "MPa, psi; N, kN; s, ms; m/s, mm/s); repeatable")
    p.add_argument("--method", default=None, metavar="NAME",
                   help="differentiation: butter-central (default: Butterworth + "
                        "sosfiltfilt + central differences, cut-off chosen from the position "
                        "spectrum's noise floor) or savgol")
    p.add_argument("--window", type=c.positive_int,
                   help="savgol window [samples, odd] (default 41)")
    p.add_argument("--polyorder", type=c.nonnegative_int,
                   help="savgol polynomial order (default 3)")
    p.add_argument("--cutoff-hz", type=c.positive_float,
                   help="butter-central cut-off frequency [Hz] (default: from the data)")
    p.add_argument("--filter-order", type=c.positive_int,
                   help="butter-central Butterworth order (default 4)")
    p.add_argument("--edge", type=c.nonnegative_int,
                   help="butter-central samples dropped at each end (default 50, or one "
                        "cut-off period if longer)")
    p.add_argument("--decimate", type=c.positive_int, default=None, metavar="N",
                   help="keep one sample in N after filtering (default 1)")
    p.add_argument("--like", metavar="PATTERNS.json",
                   help="prepare this log as another was: its PATTERNS.json (or the patterns "
                        "file beside it) gives the method and cut-off, the mass, the area(s), "
                        "the decimation, the column mapping and the units (--column/--unit "
                        "override those); for a validation record")
    p.add_argument("--drop-invalid", action="store_true",
                   help="drop rows with NaN/inf or implausible values (counted) instead of "
                        "failing; the gaps are filled by interpolation")
    p.add_argument("--resample", action="store_true",
                   help="interpolate irregular sampling onto a uniform grid instead of failing")
    c.add_plot_options(p, default="PATTERNS.png beside the patterns")
    add_rig_option(p, "the mass and area (used where --mass / --area are not given)")
    return p


def run(args: argparse.Namespace) -> int:
    """Execute ``prepare``."""
    from .._io import check_input_file
    from ..data import DEFAULT_METHOD, differentiator_names, prepare

    check_input_file(args.log)
    if args.like is not None:
        check_input_file(args.like, option="--like")
        if args.rig is not None:
            raise InputError(f"--rig {args.rig}: --like {args.like} gives the mass and area; "
                             "give one or the other")

    method = args.method or DEFAULT_METHOD
    if method not in differentiator_names():
        raise InputError(f"--method {method!r}: unknown (known: "
                         f"{', '.join(differentiator_names())})")
    params: dict[str, Any] = {}
    by_method = {"savgol": {"window": args.window, "polyorder": args.polyorder},
                 "butter-central": {"cutoff_hz": args.cutoff_hz, "order": args.filter_order,
                                    "edge": args.edge}}
    for m, opts in by_method.items():
        for key, val in opts.items():
            if val is None:
                continue
            if m != method:
                raise InputError(f"--{key.replace('_', '-')} applies to --method {m}, "
                                 f"not {method}")
            params[key] = val
    if args.like is not None:
        method = None if args.method is None else method
    # mass and area from the rig file unless given as options
    rig = rig_from_args(args) if args.rig is not None else None
    out = Path(args.out)
    log = Path(args.log)
    plot = None if args.no_plot else Path(args.plot) if args.plot else out.with_suffix(".png")
    try:
        patterns = prepare(log, out, columns=c.name_value_pairs(args.column, "--column"),
                           units=c.name_value_pairs(args.unit, "--unit"),
                           drop_invalid=args.drop_invalid,
                           resample=args.resample, method=method, params=params,
                           mass_kg=args.mass, area_m2=args.area, area_a_m2=args.area_a,
                           area_b_m2=args.area_b, estimate_mass=args.estimate_mass,
                           decimate=args.decimate, plot_path=plot, rig=rig,
                           rig_source=args.rig, like=args.like)
    except ParameterError as exc:
        option = _OPTION_OF.get(exc.name)
        if option is None:
            raise
        raise InputError(f"{option} ({exc})") from None
    md = patterns.metadata
    params_text = ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
                            for k, v in md["params"].items())
    mass = f"M = {md['mass_kg']:.6g} kg"
    if "mass_std_kg" in md:
        mass += f" ± {md['mass_std_kg']:.2g} (estimated)"
    elif md.get("like"):
        mass += f" (--like {md['like']})"
    elif md["mass_source"] != "option":
        mass += " (rig file)" if str(md["mass_source"]).startswith("rig file") \
            else " (log metadata)"
    if "area_a_m2" in md:
        mass += f", Aa = {md['area_a_m2']:g} m², Ab = {md['area_b_m2']:g} m²"
    elif "area_m2" in md:
        mass += f", A = {md['area_m2']:g} m²"
    print(f"{out}: {md['n_patterns']} patterns from {log} ({md['method']}: {params_text}; "
          f"{mass}; dropped {md['rows_dropped_invalid']} invalid + "
          f"{md['rows_dropped_edges']} edge rows)")
    return 0
