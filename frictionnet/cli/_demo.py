"""``frictionnet demo``: the whole pipeline on the built-in simulated rig."""

from __future__ import annotations

import argparse

from . import _common as c
from ._rig import add_rig_option, rig_from_args


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the sub-command."""
    p = sub.add_parser(
        "demo", help="simulate → prepare → train → export → evaluate, with a report",
        description="Simulate a training log on the excitation trajectory (cascade controller), "
                    "build the friction patterns, train the 2-4-1 network with the paper's "
                    "stopping rule, export its weights and evaluate CC vs CCNN vs oracle on the "
                    "paper trajectory; writes a Markdown report with figures.")
    p.add_argument("--out", default="demo-output", help="output folder (new or empty)")
    p.add_argument("--overwrite", action="store_true", help="replace a non-empty --out")
    p.add_argument("--duration", type=c.positive_float, default=40.0,
                   help="training-log length [s] (40)")
    p.add_argument("--seed", type=c.seed, default=0, help="seed (0)")
    p.add_argument("--max-iterations", type=c.positive_int, default=20000,
                   help="iteration limit of the stopping rule (20000)")
    p.add_argument("--target-error", type=c.nonnegative_float, default=0.002,
                   help="target total output error of the stopping rule (0.002)")
    p.add_argument("--restarts", type=c.positive_int, default=4,
                   help="independent trainings from seeds SEED, SEED+1, ...; the one with the "
                        "lowest error on inner validation rows spread across the training "
                        "part is kept, never by the held-out block (4)")
    p.add_argument("--no-sweep", action="store_true", help="skip the robustness sweep")
    add_rig_option(p, "the training log and the evaluation")
    return p


def _check_options(args: argparse.Namespace) -> None:
    """Refuse bad options before anything runs (the stages would find them minutes later)."""
    from .._io import check_output_dir
    from ..errors import InputError, ParameterError
    from ..trajectory import excitation_trajectory

    c.check_simulation_size(args.duration, 1e-3, None)
    try:
        excitation_trajectory(args.duration, seed=args.seed)
    except ParameterError as exc:
        raise InputError(f"--duration: {str(exc).split(': ', 1)[-1]}") from None
    out = check_output_dir(args.out, option="--out")
    if out.is_dir() and any(out.iterdir()) and not args.overwrite:
        raise InputError(f"{out}: --out: folder exists and is not empty (choose another "
                         "--out or pass --overwrite)")


def run(args: argparse.Namespace) -> int:
    """Run the demo and print the headline numbers."""
    from ..pipeline import run_demo

    _check_options(args)
    rig = rig_from_args(args)
    res = run_demo(args.out, training_duration_s=args.duration, seed=args.seed,
                   max_iterations=args.max_iterations, target_error=args.target_error,
                   restarts=args.restarts, sweep=not args.no_sweep, overwrite=args.overwrite,
                   progress=c.progress_enabled(args), rig=rig, rig_source=args.rig)
    s = res.summary
    print(f"RMS tracking error: CC {1e3 * s['cc_rms_error_m']:.3f} mm, "
          f"CCNN {1e3 * s['ccnn_rms_error_m']:.3f} mm, "
          f"oracle {1e3 * s['oracle_rms_error_m']:.3f} mm"
          f"  (CCNN/CC {s['ccnn_over_cc']:.3f}, CCNN/oracle {s['ccnn_over_oracle']:.3f})")
    print(f"wrote {res.out_dir}/: report {res.report_path}, metrics {res.metrics_path}, "
          f"weights {res.weights_path}")
    return 0
