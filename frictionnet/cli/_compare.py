"""``frictionnet compare``: fit every friction-model family, score each on held-out data."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path
from typing import Any

from ..errors import InputError
from . import _common as c

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    """Register the ``compare`` sub-command."""
    p = sub.add_parser(
        "compare", help="fit every friction model family and score each on held-out data",
        usage="frictionnet compare PATTERNS.csv --json OUT.json [options]\n"
              "       frictionnet compare --list",
        description="Fit the parametric baselines and several friction networks on the same "
                    "patterns, score each on the held-out last time block of PATTERNS (and on "
                    "--validate OTHER.csv), and print a leaderboard. Restarts and the choice "
                    "of model use inner validation rows spread across the training part (or "
                    "blocked K-fold, --folds), never the friction target of the held-out "
                    "block nor of OTHER, so their scores stay unbiased; a model that "
                    "extrapolates (on the inner rows, or on the inputs of the held-out block "
                    "or OTHER) or whose fit is non-physical is chosen only by a clear margin, "
                    "and the output says why the model was chosen. `frictionnet compare "
                    "--list` names the models.")
    p.add_argument("patterns", nargs="?", metavar="PATTERNS.csv",
                   help="patterns file (from `frictionnet prepare`)")
    req = p.add_argument_group("required (except with --list)")
    req.add_argument("--json", metavar="OUT.json", help="write the comparison as JSON")
    p.add_argument("--validate", metavar="OTHER.csv",
                   help="other patterns, scored only (their friction target never takes part in "
                        "the choice; a model extrapolating on their inputs is flagged)")
    p.add_argument("--models", metavar="A,B,...",
                   help="comma list of model names (see --list; default: the models marked "
                        "'default')")
    p.add_argument("--list", action="store_true", help="list the model names and exit")
    p.add_argument("--plot", metavar="OUT.png",
                   help="figure: friction vs velocity, held-out error over time")
    p.add_argument("--report", metavar="OUT.md", help="write a Markdown report")
    p.add_argument("--save-selected", metavar="DIR",
                   help="write the selected model (DIR/weights.npz or DIR/estimator.json), "
                        "readable by `evaluate --weights` and `simulate --weights`")
    p.add_argument("--holdout", type=c.open_unit_interval, default=0.2, metavar="FRACTION",
                   help="held-out last block of PATTERNS (default 0.2)")
    p.add_argument("--inner", type=c.open_unit_interval, default=0.2, metavar="FRACTION",
                   help="inner validation rows, a share of the training part in blocks "
                        "spread across it (default 0.2)")
    p.add_argument("--folds", type=c.integer(2), default=None, metavar="K",
                   help="blocked K-fold over the training part for the selection score "
                        "(each fold's blocks spread across it)")
    p.add_argument("--seed", type=c.seed, default=0, metavar="N",
                   help="first seed of the networks' restarts (default 0)")
    p.add_argument("--restarts", type=c.positive_int, default=None, metavar="N",
                   help="seeds tried per network (default: each model's own, see --list)")
    return p


def _list() -> str:
    from ..selection import MODEL_FAMILIES

    width = max(len(n) for n in MODEL_FAMILIES)
    lines = []
    for name, fam in MODEL_FAMILIES.items():
        tag = "default" if fam.default else "       "
        lines.append(f"{name:<{width}}  {fam.kind:<8}  {tag}  inputs {','.join(fam.inputs)}: "
                     f"{fam.description}")
    return "\n".join(lines)


def _check_outputs(args: argparse.Namespace) -> None:
    from .._io import check_output_dir, check_output_file, sidecar_json

    inputs = tuple(str(f(x)) for x in (args.patterns, args.validate) if x
                   for f in (Path, sidecar_json))
    outs = []
    for value, option, suffix in ((args.json, "--json", ".json"), (args.plot, "--plot", ".png"),
                                  (args.report, "--report", ".md")):
        if value is None:
            continue
        if Path(value).suffix.lower() != suffix:
            raise InputError(f"{value}: {option} must end in {suffix}")
        check_output_file(value, option=option, inputs=inputs)
        outs.append((Path(value).resolve(), option))
    seen: dict[Path, str] = {}
    for path, option in outs:
        if path in seen:
            raise InputError(f"{path}: {option} is the same file as {seen[path]}")
        seen[path] = option
    if args.save_selected:
        check_output_dir(args.save_selected, option="--save-selected", inputs=inputs)


def _progress(line: str) -> None:
    if sys.stderr.isatty():
        print(line, file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> int:
    """Execute ``compare``."""
    from .._io import check_input_file
    from ..data import prepared_differently
    from ..selection import compare_models

    if args.list:
        print(_list())
        return 0
    if not args.patterns:
        raise InputError("PATTERNS.csv: required (or --list)")
    if not args.json:
        raise InputError("--json: required (the comparison's results, OUT.json)")
    for option, value in (("--holdout", args.holdout), ("--inner", args.inner)):
        if not 0.0 < value < 1.0:
            raise InputError(f"{option}: must be between 0 and 1 (exclusive), got {value:g}")
    if args.folds is not None and args.folds < 2:
        raise InputError(f"--folds: must be ≥ 2, got {args.folds}")
    if args.seed < 0:
        raise InputError(f"--seed: must be ≥ 0, got {args.seed}")
    if args.restarts is not None and args.restarts < 1:
        raise InputError(f"--restarts: must be ≥ 1, got {args.restarts}")
    models = None
    if args.models is not None:
        models = [m.strip() for m in args.models.split(",") if m.strip()]
        if not models:
            raise InputError("--models: expected a comma list of model names (see --list)")
    for value in (args.patterns, args.validate):
        if value is not None and Path(value).is_dir():
            raise InputError(f"{value}: is a folder, expected a patterns file")
        if value is not None:       # a pipe is refused before anything reads its sidecar
            check_input_file(value, what="patterns file")
    _check_outputs(args)
    mismatch = prepared_differently(args.patterns, args.validate) if args.validate else None
    if mismatch:
        logging.getLogger("frictionnet.cli").warning("%s", mismatch)
    result = compare_models(args.patterns, models=models, validate=args.validate,
                            holdout_fraction=args.holdout, inner_fraction=args.inner,
                            folds=args.folds, seed=args.seed, restarts=args.restarts,
                            progress=_progress)
    if mismatch:        # kept in the JSON and the report with the comparison's own warnings
        import dataclasses

        result = dataclasses.replace(result, warnings=(*result.warnings, mismatch))
    print(result.leaderboard())
    print(f"\nselected (* above): {result.reason}")
    # the warnings went to stderr once, as the library logged them
    # all outputs or none
    paths = result.write(args.json, plot=args.plot, report=args.report,
                         selected=args.save_selected)
    what = {"json": "results", "plot": "figure", "report": "report", "selected": "selected model"}
    print("\nwrote " + ", ".join(f"{what[k]} {p}" for k, p in paths.items()))
    return 0
