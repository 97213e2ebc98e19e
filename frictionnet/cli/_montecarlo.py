"""``frictionnet evaluate --monte-carlo N``: CC and CCNN on N rigs drawn around ``--rig``,
on the Dask engine (`frictionnet.evaluation.run_monte_carlo`).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ..errors import InputError
from . import _common as c
from ._engine import add_engine_options

__all__ = ["add_monte_carlo_options", "run_monte_carlo_command"]

#: Largest ``--monte-carlo`` (each rig is two 8 s closed-loop runs).
MAX_DRAWS = 100_000


def add_monte_carlo_options(p: argparse.ArgumentParser) -> None:
    """Add ``--monte-carlo``, ``--spreads`` and the engine options to ``evaluate``."""
    g = p.add_argument_group("Monte Carlo over rigs (--monte-carlo)")
    g.add_argument("--monte-carlo", type=c.positive_int, default=None, metavar="N",
                   help="draw N rigs around --rig (mass, bulk modulus, valve gain, friction "
                        "levels, dead zone, delay; the controller keeps believing --rig) and "
                        "report the distribution of the CCNN/CC ratio with a figure "
                        "(--plots DIR/montecarlo.png, else beside --json or --report)")
    g.add_argument("--spreads", metavar="SPREADS.toml", default=None,
                   help="a TOML [spreads] table overriding the default distributions "
                        "(docs/SPEC.md §8.11)")
    add_engine_options(p)


def _figure_path(args: argparse.Namespace) -> Path | None:
    if args.plots:
        return Path(args.plots) / "montecarlo.png"
    for value in (args.json, args.report):
        if value:
            return Path(value).with_suffix(".png")
    return None


def _report(result: Any, figure: Path | None, report: Path, weights: str,
            rig: str | None) -> str:
    s = result.summary
    lines = ["# frictionnet Monte Carlo — CC vs CCNN over drawn rigs", "",
             f"Estimator `{weights}`; centre rig `{rig or 'paper preset'}`; {s['n']} rigs, seed "
             f"{result.seed}; {result.engine}.", ""]
    lines += [f"- {x}" for x in result.summary_lines()]
    if figure is not None:
        import os

        lines += ["", f"![Monte Carlo]({os.path.relpath(figure, report.parent)})"]
    lines += ["", "| spread | value |", "|---|---|"]
    lines += [f"| {k} | {v} |" for k, v in result.spreads.to_dict().items()]
    if result.failed:
        lines += ["", "Failed tasks:", *[f"- {f}" for f in result.failed]]
    return "\n".join(lines) + "\n"


def run_monte_carlo_command(args: argparse.Namespace, rig: Any) -> int:
    """Execute ``evaluate --monte-carlo N`` on the centre ``rig``."""
    from .._io import (
        atomic_paths,
        check_input_file,
        check_output_dir,
        check_output_file,
        json_default,
    )
    from ..estimators import load_estimator
    from ..evaluation import MonteCarloSpreads, plot_monte_carlo, read_spreads, run_monte_carlo

    n = args.monte_carlo
    if n > MAX_DRAWS:
        raise InputError(f"--monte-carlo {n}: at most {MAX_DRAWS} rigs")
    if args.sweep:
        raise InputError("--sweep and --monte-carlo are two different studies; give one")
    if args.trajectory == "excitation":
        raise InputError("--monte-carlo: use --trajectory paper or REF.csv")
    check_input_file(args.weights, option="--weights")
    load_estimator(args.weights)            # a bad file fails here, not on every worker
    spreads = read_spreads(args.spreads) if args.spreads else MonteCarloSpreads()
    inputs = (args.weights, args.rig, args.spreads)
    figure = _figure_path(args)
    outs = [check_output_file(p, option=o, inputs=inputs) for p, o in
            ((args.json, "--json"), (args.report, "--report")) if p]
    if args.plots:
        check_output_dir(args.plots, option="--plots", inputs=inputs)
    elif figure is not None:
        check_output_file(figure, option="--json/--report (figure)", inputs=inputs)
    trajectory = None
    if args.trajectory != "paper":
        from ._rig import reference_from_option

        reference_from_option(args.trajectory, rig)     # checked against the centre rig
        trajectory = args.trajectory
    progress = c.progress_enabled(args)
    bar: Any = None

    def on_progress(done: int, total: int) -> None:
        nonlocal bar
        if not progress:
            return
        if bar is None:
            from tqdm.auto import tqdm

            bar = tqdm(total=total, desc="monte carlo", unit="rig", file=sys.stderr)
        bar.n = done
        bar.refresh()

    try:
        result = run_monte_carlo(rig, args.weights, n, spreads=spreads, seed=args.seed,
                                 amplitude_m=0.3 if args.amplitude is None else args.amplitude,
                                 trajectory=trajectory, scheduler=args.scheduler,
                                 workers=args.workers, progress=on_progress)
    finally:
        if bar is not None:
            bar.close()
    for line in result.summary_lines():
        print(line)
    for f in result.failed:
        print(f"warning: monte carlo task failed: {f}", file=sys.stderr)
    finals = [p for p in (figure, *outs) if p is not None]
    if finals:
        import json

        with atomic_paths(*finals) as tmps:
            tmp = dict(zip(map(str, finals), tmps, strict=True))
            if figure is not None:
                plot_monte_carlo(result, tmp[str(figure)])
            if args.json:
                tmp[str(Path(args.json))].write_text(json.dumps(
                    result.to_dict(), indent=2, default=json_default, allow_nan=False) + "\n")
            if args.report:
                tmp[str(Path(args.report))].write_text(_report(
                    result, figure, Path(args.report), args.weights, args.rig))
        print("wrote " + ", ".join(str(p) for p in finals))
    return 0
