"""``frictionnet bench``: performance figures measured in one process (docs/SPEC.md §8).

Exit status 3 with ``--check`` when a figure misses its target (the targets are listed in the
output; a figure whose stage did not run is not checked).
"""

from __future__ import annotations

import argparse
import sys

#: exit status of ``--check`` when a target is not met
EXIT_TARGET_NOT_MET = 3


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the sub-command."""
    p = sub.add_parser("bench", help="measure the performance figures (docs/SPEC.md §8)",
                       description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--json", metavar="OUT", help="write the figures as JSON")
    p.add_argument("--only", nargs="+", default=(), metavar="STAGE",
                   help="run only these stages (simulation, controller, estimator, training, "
                        "prepare, and any other stage installed)")
    p.add_argument("--check", action="store_true",
                   help=f"exit {EXIT_TARGET_NOT_MET} when a figure misses its target")
    return p


def run(args: argparse.Namespace) -> int:
    """Run the benchmarks, print a table; with ``--check`` exit 3 on a missed target."""
    from .._io import check_output_file, write_json
    from ..bench import run_benchmarks, unmet_targets

    if args.json:
        check_output_file(args.json, option="--json")
    progress = sys.stderr.isatty()
    res = run_benchmarks(only=tuple(args.only),
                         progress=(lambda s: print(s, file=sys.stderr, flush=True))
                         if progress else None)
    figures = [k for k in res if k not in ("targets", "seconds", "machine")]
    width = max((len(k) for k in figures), default=0)
    for key in figures:
        t = res["targets"].get(key)
        mark = "" if t is None else (
            f"   target {'≥' if t['comparison'] == 'ge' else '≤'} {t['target']:g}: "
            f"{'met' if t['met'] else 'NOT MET'}")
        print(f"{key:<{width}}  {res[key]:14.4g}{mark}")
    if args.json:
        write_json(args.json, res)
        from ._common import wrote

        wrote(args.json)
    missed = unmet_targets(res)
    if args.check and missed:
        print(f"frictionnet bench: {len(missed)} target(s) not met: {', '.join(missed)}",
              file=sys.stderr)
        return EXIT_TARGET_NOT_MET
    return 0
