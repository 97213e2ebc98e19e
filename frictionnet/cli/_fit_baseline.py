"""``frictionnet fit-baseline``: parametric friction fit (least squares) on patterns."""

from __future__ import annotations

import argparse
from typing import Any

from . import _common as c

__all__ = ["add_parser", "run"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register the ``fit-baseline`` sub-command."""
    p = subparsers.add_parser(
        "fit-baseline", help="parametric friction fit (Coulomb–viscous or Stribeck)",
        description="Fit a parametric friction model to patterns by least squares and print "
                    "its parameters, standard deviations and relative error "
                    "‖τ − τ̂‖/‖τ‖. In --json, relative_error is a fraction (0.0408 = 4.08 %) "
                    "and relative_error_percent the same in percent.")
    p.add_argument("patterns", metavar="PATTERNS.csv")
    p.add_argument("--model", choices=("coulomb-viscous", "stribeck"), default="coulomb-viscous")
    p.add_argument("--estimate-mass", action="store_true",
                   help="fit τ = M·ÿ + F(ẏ) to the force (M estimated) instead of F(ẏ) to the "
                        "friction target")
    p.add_argument("--asymmetric", action="store_true",
                   help="coulomb-viscous: separate Coulomb levels for ẏ > 0 and ẏ < 0")
    p.add_argument("--decimate", type=c.positive_int, default=1, metavar="N",
                   help="IDIM-LS parallel decimation of regressors and target (default 1)")
    p.add_argument("--min-speed", type=c.nonnegative_float, default=0.0, metavar="M_PER_S",
                   help="leave out samples with |ẏ| below this speed [m/s] (default 0: keep all)")
    p.add_argument("--smooth-velocity", type=c.positive_float, default=1e-3, metavar="M_PER_S",
                   help="stribeck: ε of the smooth sign tanh(ẏ/ε) [m/s] (default 1e-3)")
    p.add_argument("--validate", metavar="OTHER.csv",
                   help="also report the relative error on a second patterns file")
    p.add_argument("--json", metavar="OUT", help="write the fitted model as JSON")
    return p


_LABELS = {
    "mass_kg": ("M", "kg"), "viscous_Ns_per_m": ("Fv", "N·s/m"), "coulomb_N": ("Fc", "N"),
    "coulomb_pos_N": ("Fc+", "N"), "coulomb_neg_N": ("Fc−", "N"), "static_N": ("Fs", "N"),
    "stribeck_velocity_m_per_s": ("vs", "m/s"), "offset_N": ("offset", "N"),
}


_OPTION_OF = {"decimate": "--decimate", "min_speed_m_per_s": "--min-speed",
              "smooth_velocity_m_per_s": "--smooth-velocity"}


def _sidecar(path: str) -> str:
    from .._io import sidecar_json

    return str(sidecar_json(path))


def run(args: argparse.Namespace) -> int:
    """Execute ``fit-baseline``."""
    from .._io import check_input_file, check_output_file, write_json
    from ..baselines import CoulombViscousBaseline, StribeckBaseline
    from ..data import read_patterns
    from ..errors import InputError, ParameterError

    if args.asymmetric and args.model != "coulomb-viscous":
        raise InputError("--asymmetric applies to --model coulomb-viscous only")
    if args.json and not str(args.json).lower().endswith(".json"):
        raise InputError(f"{args.json}: --json output must end in .json")
    if args.json:
        check_output_file(args.json, option="--json",
                          inputs=tuple(f(x) for x in (args.patterns, args.validate) if x
                                       for f in (str, _sidecar)))
    check_input_file(args.patterns)
    if args.validate:
        check_input_file(args.validate, option="--validate")
    patterns = read_patterns(args.patterns)
    other = read_patterns(args.validate) if args.validate else None
    try:
        if args.model == "stribeck":
            model: Any = StribeckBaseline(smooth_velocity_m_per_s=args.smooth_velocity,
                                          estimate_mass=args.estimate_mass, decimate=args.decimate,
                                          min_speed_m_per_s=args.min_speed)
        else:
            model = CoulombViscousBaseline(estimate_mass=args.estimate_mass,
                                           asymmetric=args.asymmetric, decimate=args.decimate,
                                           min_speed_m_per_s=args.min_speed)
        model.fit(patterns)
    except ParameterError as exc:
        option = _OPTION_OF.get(exc.name)
        if option is None:
            raise
        raise InputError(f"{option} ({exc})") from None
    except InputError as exc:
        raise InputError(f"{args.patterns}: {exc}".replace(": patterns:", ":")) from None
    d = model.to_dict()
    d["patterns"] = str(args.patterns)
    if other is not None:
        d["validate"] = {"patterns": str(args.validate), "relative_error": model.score(other)}
        d["validate"]["relative_error_percent"] = 100.0 * d["validate"]["relative_error"]
    target = "force τ" if args.estimate_mass else "friction FAc"
    print(f"{args.model} fit on {args.patterns} ({d['n_samples']} samples, target {target}"
          f"{f', decimated by {args.decimate}' if args.decimate > 1 else ''})")
    print(f"  {'parameter':<10} {'value':>14} {'std':>12}  unit")
    for key, (label, unit) in _LABELS.items():
        if key in model.std or (key == "mass_kg" and d.get("mass_kg") is not None):
            val = d[key]
            std = model.std.get(key)
            std_s = f"{std:12.5g}" if std is not None else f"{'(given)':>12}"
            print(f"  {label:<10} {val:14.6g} {std_s}  {unit}")
    print(f"  relative error ‖τ − τ̂‖/‖τ‖ = {100 * d['relative_error']:.4f} %")
    if other is not None:
        print(f"  validation on {args.validate}: {d['validate']['relative_error_percent']:.4f} %")
    if args.json:
        write_json(args.json, d)
        c.wrote(args.json)
    return 0
