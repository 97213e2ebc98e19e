"""``frictionnet stability``: Eq. 20 check, λmin(N2) and residual-set radius (docs/SPEC.md §3)."""

from __future__ import annotations

import argparse
import dataclasses

from . import _common as c
from ._rig import add_rig_option, rig_from_args

__all__ = ["add_parser", "run"]

_OPTION_OF = {
    "CylinderParams.area_m2": "--area",
    "friction_error_bound_N": "--friction-error",
}
#: The gain options: CascadeGains field -> (attribute, option).
_GAIN_OPTIONS = {"kp_per_s": ("kp", "--kp"), "kd_N_s_per_m": ("kd", "--kd"),
                 "lambda_per_s": ("lambda_", "--lambda")}


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the ``stability`` sub-command."""
    p = subparsers.add_parser(
        "stability",
        help="Lyapunov stability check of the cascade controller (Eq. 14-22)",
        description="Check the paper's stability condition KD*KP > 0.5*A^2 (Eq. 20), compute "
                    "the matrix N2, its smallest eigenvalue and the radius of the residual set "
                    "the tracking errors converge to for a bounded friction-estimate error.",
    )
    p.add_argument("--kp", type=c.positive_float, default=None, metavar="KP",
                   help="pressure-loop gain KP [1/s] (default: the rig's, 500)")
    p.add_argument("--kd", type=c.positive_float, default=None, metavar="KD",
                   help="damping gain KD [N*s/m] (default: the rig's, 11000)")
    p.add_argument("--lambda", dest="lambda_", type=c.positive_float, default=None,
                   metavar="LAMBDA",
                   help="sliding-surface bandwidth lambda [1/s] (default: the rig's, 25)")
    p.add_argument("--area", type=c.positive_float, default=None, metavar="A",
                   help="piston area A [m^2] (default: the rig's, the paper's 7.6576e-4)")
    p.add_argument("--friction-error", type=c.nonnegative_float, default=1000.0, metavar="N",
                   help="bound of the friction-estimate error |FA - FA_hat| [N] (default: "
                        "1000, which bounds plain CC on the default simulated rig)")
    p.add_argument("--json", default=None, metavar="OUT",
                   help="also write the report as JSON to OUT (atomically)")
    add_rig_option(p, "the gains and the piston area")
    return p


def run(args: argparse.Namespace) -> int:
    """Compute and print the stability report; write JSON if asked."""
    from .._io import check_output_file, write_json
    from ..control import stability_report
    from ..errors import InputError, ParameterError

    if args.json:
        check_output_file(args.json, option="--json", inputs=(args.rig,))

    rig = rig_from_args(args, _GAIN_OPTIONS)
    try:
        if args.area is not None:
            rig = rig.replace(cylinder=dataclasses.replace(rig.cylinder, area_m2=args.area))
        report = stability_report(rig.gains, rig.cylinder, args.friction_error)
    except ParameterError as exc:
        option = _OPTION_OF.get(exc.name, exc.name)
        raise InputError(f"{option}: {str(exc).split(': ', 1)[-1]}") from None
    print(report.format())
    if args.json:
        write_json(args.json, {**report.to_dict(), "rig_file": args.rig,
                               "rig_config": rig.to_dict()})
        c.wrote(args.json)
    return 0
