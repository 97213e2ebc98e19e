"""``frictionnet bench``: performance figures measured in one process."""

from __future__ import annotations

import argparse
import sys


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the sub-command."""
    p = sub.add_parser("bench", help="measure the performance figures (SPEC §8) in one run",
                       description=__doc__)
    p.add_argument("--json", metavar="OUT", help="write the figures as JSON")
    p.add_argument("--only", nargs="+", default=(),
                   choices=("simulation", "controller", "estimator", "training", "prepare"),
                   help="run only these stages")
    return p


def run(args: argparse.Namespace) -> int:
    """Run the benchmarks and print a table."""
    from .._io import check_output_file, write_json
    from ..bench import run_benchmarks

    if args.json:
        check_output_file(args.json, option="--json")
    res = run_benchmarks(only=tuple(args.only),
                         progress=lambda s: print(s, file=sys.stderr, flush=True))
    width = max(len(k) for k in res if k not in ("targets", "seconds", "machine"))
    for key, value in res.items():
        if key in ("targets", "seconds", "machine"):
            continue
        t = res["targets"].get(key)
        mark = "" if t is None else (
            f"   target {'≥' if t['comparison'] == 'ge' else '≤'} {t['target']:g}: "
            f"{'met' if t['met'] else 'NOT MET'}")
        print(f"{key:<{width}}  {value:14.4g}{mark}")
    if args.json:
        write_json(args.json, res)
        from ._common import wrote

        wrote(args.json)
    return 0
