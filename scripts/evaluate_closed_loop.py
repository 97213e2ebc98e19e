#!/usr/bin/env python3
"""Closed-loop evaluation of a friction network on the simulated rig, usable on its own.

Runs the paper's experiment (CC, CCNN and oracle on the paper trajectory, same noise seed)
for one weights file, optionally over several noise seeds, and prints the RMS tracking
errors with the ratios the paper's claim is about. With --report it also writes the
Markdown report with Figs. 13-20.

    python scripts/evaluate_closed_loop.py --weights RUN/weights.npz --seeds 0 1 2 3 4
    python scripts/evaluate_closed_loop.py --weights RUN/weights.npz --lambda 30 --ts 0.0005
    python scripts/evaluate_closed_loop.py --table1   # the paper's Table 1 weights
"""

from __future__ import annotations

import argparse
import statistics
import sys

from frictionnet import ExperimentSettings, NetworkEstimator, evaluate, paper_rig, run_comparison


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--weights", help="weights .npz or .json")
    src.add_argument("--table1", action="store_true", help="use the paper's Table 1 weights")
    p.add_argument("--lambda", dest="lam", type=float, default=25.0, help="λ [1/s]")
    p.add_argument("--ts", type=float, default=1e-3, help="sample period [s]")
    p.add_argument("--seeds", type=int, nargs="+", default=[0], help="sensor-noise seeds")
    p.add_argument("--report", help="also write a Markdown report with figures (first seed)")
    args = p.parse_args(argv)

    estimator = NetworkEstimator.table1() if args.table1 else NetworkEstimator.load(args.weights)
    rig = paper_rig().with_gains(lambda_per_s=args.lam, ts_s=args.ts)
    print(f"{'seed':>4} {'CC [mm]':>9} {'CCNN [mm]':>10} {'oracle [mm]':>12} "
          f"{'CCNN/CC':>8} {'CCNN/oracle':>12}")
    ratios = []
    for seed in args.seeds:
        comp = run_comparison(rig, estimator, ExperimentSettings(seed=seed))
        m = {k: 1e3 * v["rms_error_m"] for k, v in comp.metrics.items()}
        ratios.append(comp.ratio("ccnn", "cc"))
        print(f"{seed:>4} {m['cc']:9.3f} {m['ccnn']:10.3f} {m['oracle']:12.3f} "
              f"{comp.ratio('ccnn', 'cc'):8.3f} {comp.ratio('ccnn', 'oracle'):12.3f}")
    print(f"median CCNN/CC over {len(ratios)} seed(s): {statistics.median(ratios):.3f}")
    if args.report:
        result = evaluate(rig, estimator, ExperimentSettings(seed=args.seeds[0]),
                          report_path=args.report)
        print(f"report: {result.report_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
