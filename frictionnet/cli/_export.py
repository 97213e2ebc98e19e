"""``frictionnet export WEIGHTS.npz --format npz|json|c|table [--out PATH]``."""

from __future__ import annotations

import argparse

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the ``export`` sub-command."""
    p = subparsers.add_parser(
        "export", help="export trained weights (npz, json, C header, Table 1 layout)",
        description="Export network weights. Without --out, json/c/table are printed.")
    p.add_argument("weights", metavar="WEIGHTS", help="weights file (.npz or .json)")
    p.add_argument("--format", dest="fmt", required=True, choices=("npz", "json", "c", "table"),
                   help="output format")
    p.add_argument("--out", metavar="PATH", default=None,
                   help="output file (required for npz; default: print to stdout)")
    return p


def run(args: argparse.Namespace) -> int:
    """Load, validate and export the weights."""
    from .._io import check_input_file, check_output_file
    from ..estimators import NetworkEstimator, export_weights

    check_input_file(args.weights)
    if args.out is not None:
        check_output_file(args.out, option="--out", inputs=(args.weights,))
    est = NetworkEstimator.load(args.weights)
    path = export_weights(est, args.fmt, args.out)
    if path is not None:
        from ._common import wrote

        wrote(path)
    return 0
