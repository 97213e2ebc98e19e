"""``frictionnet bench``: what a user waits for (each command in a fresh process), the warm
library figures and the host's calibration (docs/SPEC.md §8.7).

Every target is stated in the figure's unit on the reference host and as a ratio to one of
this host's calibration figures; ``--check`` compares the ratio (the figure itself with
``--no-calibration``) and exits 3 when a target is missed, naming it. A figure whose stage
did not run is not checked.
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
                        "prepare, cold, calibration and any other stage installed); "
                        "cold:NAME[,NAME...] only those fresh-process commands (e.g. "
                        "cold:prepare)")
    p.add_argument("--no-calibration", action="store_true",
                   help="skip the host calibration (targets are then checked in seconds)")
    p.add_argument("--check", action="store_true",
                   help=f"exit {EXIT_TARGET_NOT_MET} when a figure misses its target")
    return p


def run(args: argparse.Namespace) -> int:
    """Run the benchmarks, print a table; with ``--check`` exit 3 on a missed target."""
    from .._io import check_output_file, unstaged, write_json
    from ..bench import format_table, run_benchmarks, unmet_targets

    if args.json:
        check_output_file(args.json, option="--json")
    progress = sys.stderr.isatty()
    with unstaged():        # the stages' scratch files are read back at once, not staged
        res = run_benchmarks(only=tuple(args.only), calibrate=not args.no_calibration,
                             progress=(lambda s: print(s, file=sys.stderr, flush=True))
                             if progress else None)
    print(format_table(res))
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
