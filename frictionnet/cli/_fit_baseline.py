"""``frictionnet fit-baseline``: parametric friction fit (least squares) on patterns."""

from __future__ import annotations

import argparse
import logging
import math
from typing import Any

from . import _common as c

__all__ = ["add_parser", "run"]

_FAMILIES = ("coulomb-viscous", "asymmetric", "stribeck", "lugre-static")


def _decimate(text: str) -> int | str:
    if text == "auto":
        return "auto"
    try:
        q = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer ≥ 1 or 'auto', got {text!r}"
                                         ) from None
    if q < 1:
        raise argparse.ArgumentTypeError(f"expected an integer ≥ 1 or 'auto', got {q}")
    return q


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register the ``fit-baseline`` sub-command."""
    p = subparsers.add_parser(
        "fit-baseline", help="parametric friction fit (Coulomb–viscous, asymmetric, Stribeck, "
                             "static LuGre)",
        description="Fit a parametric friction model to patterns by least squares and print "
                    "its parameters, standard deviations and relative error on its target: "
                    "‖F − F̂‖/‖F‖ on the friction target FAc, or with --estimate-mass "
                    "‖τ − τ̂‖/‖τ‖ on the force τ = M·ÿ + F. In --json, relative_error is a "
                    "fraction (0.0408 = 4.08 %), relative_error_percent the same in percent; "
                    "the JSON file is a parametric estimator file that evaluate --weights and "
                    "simulate --weights accept. These models read the velocity only: they "
                    "cannot represent stick.")
    p.add_argument("patterns", metavar="PATTERNS.csv")
    p.add_argument("--model", choices=_FAMILIES, default="coulomb-viscous",
                   help="model family (default coulomb-viscous)")
    p.add_argument("--estimate-mass", action="store_true",
                   help="fit τ = M·ÿ + F(ẏ) to the force (M estimated) instead of F(ẏ) to the "
                        "friction target")
    p.add_argument("--decimate", type=_decimate, default="auto", metavar="N|auto",
                   help="IDIM-LS parallel decimation of regressors and target. Default auto: "
                        "floor(sample rate / the patterns' filter cutoff) from PATTERNS.json "
                        "(1 kHz filtered at 100 Hz gives 10; no decimation without a recorded "
                        "cutoff); 1 turns it off")
    p.add_argument("--min-speed", type=c.nonnegative_float, default=0.0, metavar="M_PER_S",
                   help="leave out samples with |ẏ| below this speed [m/s] (default 0: keep all)")
    p.add_argument("--smooth-velocity", type=c.positive_float, default=1e-3, metavar="M_PER_S",
                   help="stribeck: ε of the smooth sign tanh(ẏ/ε) [m/s] (default 1e-3)")
    p.add_argument("--validate", metavar="OTHER.csv",
                   help="also score the model on a second patterns file (every sample: "
                        "relative error on the target, RMS friction error, R², "
                        "extrapolation)")
    p.add_argument("--json", metavar="OUT",
                   help="write the fitted model as JSON (a parametric estimator file)")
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


def _scores(model: Any, fitted: Any, frame: Any) -> dict[str, float]:
    """`frictionnet.selection.score_prediction` of a fitted baseline on ``frame`` (every
    sample); the inverse-model force error with the model's mass under ``--estimate-mass``.
    """
    from ..selection import score_prediction

    inputs = list(model.inputs)
    mass = model.estimate_mass
    return score_prediction(
        frame["friction"].to_numpy(float), model.estimate_array(frame),
        train_inputs=fitted[inputs], test_inputs=frame[inputs],
        true_friction_N=frame["true_friction"].to_numpy(float)
        if "true_friction" in frame.columns else None,
        force_N=frame["force"].to_numpy(float) if mass else None,
        acceleration_m_per_s2=frame["acceleration"].to_numpy(float) if mass else None,
        mass_kg=model.mass_kg_ if mass else None)


def run(args: argparse.Namespace) -> int:
    """Execute ``fit-baseline``."""
    from .._io import check_input_file, check_output_file, write_json
    from ..data import data_warnings, prepared_differently, read_patterns
    from ..errors import InputError, ParameterError
    from ..estimators import BASELINE_FAMILIES
    from ..selection import extrapolation_warning

    family = args.model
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
    kwargs: dict[str, Any] = {"estimate_mass": args.estimate_mass, "decimate": args.decimate,
                              "min_speed_m_per_s": args.min_speed}
    if family == "stribeck":
        kwargs["smooth_velocity_m_per_s"] = args.smooth_velocity
    try:
        model: Any = BASELINE_FAMILIES[family](**kwargs)
        model.fit(patterns, patterns.frame[model.target])
    except ParameterError as exc:
        option = _OPTION_OF.get(exc.name)
        if option is None:
            raise
        raise InputError(f"{option} ({exc})") from None
    except InputError as exc:
        raise InputError(f"{args.patterns}: {exc}".replace(": patterns:", ":")) from None
    d = model.to_dict()
    d["patterns"] = str(args.patterns)
    # data that cannot identify a friction curve, and extrapolation on --validate
    # (the fit's own warnings are logged by the fit; these by this command, below)
    extra = data_warnings(patterns.frame)
    if other is not None:
        sc = _scores(model, patterns.frame, other.frame)
        err = sc["force_relative_error"] if model.estimate_mass else sc["relative_error"]
        fit_sc = _scores(model, patterns.frame, patterns.frame)
        d["validate"] = {"patterns": str(args.validate), "relative_error": err,
                         "relative_error_percent": 100.0 * err,
                         "train_relative_error": fit_sc["force_relative_error"]
                         if model.estimate_mass else fit_sc["relative_error"],
                         **{k: v for k, v in sc.items()
                            if k not in ("relative_error", "force_relative_error")}}
        text = extrapolation_warning(sc["extrapolation_fraction"], what="validation")
        if text:
            extra.append(text)
        text = prepared_differently(args.patterns, args.validate)
        if text:
            extra.append(text)
    d["warnings"] = [*d.get("warnings", []), *extra]
    target = "force τ" if args.estimate_mass else "friction FAc"
    q = model.decimate_used_
    how = ("auto" if args.decimate == "auto" else "--decimate")
    print(f"{family} fit on {args.patterns} ({d['n_samples']} samples, target {target}"
          f"{f', decimated by {q} ({how})' if q > 1 else ''})")
    print(f"  {'parameter':<10} {'value':>14} {'std':>12}  unit")
    for key, (label, unit) in _LABELS.items():
        if key in model.std_ or (key == "mass_kg" and d.get("mass_kg") is not None):
            val = d[key]
            std = model.std_.get(key)
            std_s = f"{std:12.5g}" if std is not None else f"{'(given)':>12}"
            print(f"  {label:<10} {val:14.6g} {std_s}  {unit}")
    rel = d["relative_error"]
    rel_s = f"{100 * rel:.4f} %" if math.isfinite(rel) else "n/a"
    print(f"  relative error {model.error_name} = {rel_s}")
    if other is not None:
        v = d["validate"]
        print(f"  validation on {args.validate} (every sample, no decimation): relative error "
              f"{v['relative_error_percent']:.4f} % (training patterns, every sample: "
              f"{100 * v['train_relative_error']:.4f} %), RMS friction error "
              f"{v['rms_friction_N']:.4g} N, R² {v['r2']:.4f}, extrapolation "
              f"{100 * v['extrapolation_fraction']:.1f} % of the samples")
    for w in extra:  # on stderr, once
        logging.getLogger("frictionnet.cli").warning("%s: %s", args.patterns, w)
    if args.json:
        write_json(args.json, {k: (None if isinstance(v, float) and not math.isfinite(v)
                                   else v) for k, v in d.items()})
        c.wrote(args.json)
    return 0
