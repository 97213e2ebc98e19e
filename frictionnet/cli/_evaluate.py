"""``frictionnet evaluate``: CC vs CCNN vs oracle on the paper trajectory."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import InputError
from . import _common as c
from ._rig import (
    GAIN_OPTIONS,
    add_rig_option,
    friction_override,
    reference_from_option,
    rig_from_args,
)


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the sub-command."""
    p = sub.add_parser(
        "evaluate", help="CC vs CCNN vs oracle on the paper trajectory (simulated rig)",
        description="Run the cascade controller without compensation (CC), with the network's "
                    "friction estimate (CCNN) and with the simulator's true friction (oracle), "
                    "same noise seed; metrics, Figs. 13-20 and a Markdown report.")
    p.add_argument("--weights", required=True, metavar="W.npz",
                   help="estimator file: network weights (.npz/.json) or a parametric "
                        "model (fit-baseline --json)")
    p.add_argument("--lambda", dest="lam", type=c.positive_float, default=None,
                   help="λ [1/s] (the rig's: 25)")
    p.add_argument("--ts", type=c.positive_float, default=None,
                   help="sample period [s] (the rig's: 0.001)")
    p.add_argument("--kp", type=c.positive_float, default=None, help="KP [1/s] (the rig's: 500)")
    p.add_argument("--kd", type=c.positive_float, default=None,
                   help="KD [N·s/m] (the rig's: 11000)")
    p.add_argument("--amplitude", type=c.positive_float, default=None,
                   help="paper-trajectory plateau Y [m] (0.3)")
    p.add_argument("--trajectory", default="paper", metavar="paper|excitation|REF.csv",
                   help="desired trajectory: paper (Eq. 24-25), excitation (the 40 s training "
                        "excitation, seeded by --seed) or REF.csv of t [s], yd [m] (default "
                        "paper)")
    p.add_argument("--seed", type=c.seed, default=0, help="sensor-noise seed (0)")
    p.add_argument("--friction", choices=("lugre", "stribeck"), default=None,
                   help="rig friction model (the rig's: lugre); a model other than the rig "
                        "file's takes its default parameters")
    p.add_argument("--json", metavar="METRICS.json", help="write the metrics as JSON")
    p.add_argument("--plots", metavar="DIR", help="write the PNG figures here")
    p.add_argument("--report", metavar="REPORT.md", help="write a Markdown report (with figures)")
    p.add_argument("--sweep", action="store_true",
                   help="robustness sweep: seeds, parameter mismatch, changed rig friction")
    p.add_argument("--no-second", action="store_true",
                   help="skip the paper's other experiment (λ=30, ts=0.5 ms) used for Fig. 20")
    add_rig_option(p, "the evaluation runs (e.g. a twin from `frictionnet identify`)")
    from ._montecarlo import add_monte_carlo_options

    add_monte_carlo_options(p)
    return p


#: ExperimentSettings field -> the option that sets it
_OPTION_OF = {"amplitude_m": "--amplitude", "seed": "--seed"}
#: Largest sample period accepted [s]: the controller is designed for 1 kHz (the paper's
#: experiments use 1 ms and 0.5 ms); 20 ms still gives 400 samples on the 8 s trajectory.
MAX_TS_S = 0.02


def _check_outputs(args: argparse.Namespace) -> None:
    """Before the (slow) runs: every output path can be written and none is the weights."""
    from .._io import check_input_file, check_output_dir, check_output_file, sidecar_json

    check_input_file(args.weights, option="--weights")
    inputs = (args.weights, str(sidecar_json(args.weights)), args.rig,
              None if args.trajectory in ("paper", "excitation") else args.trajectory)
    if args.json:
        check_output_file(args.json, option="--json", inputs=inputs)
    if args.report:
        check_output_file(args.report, option="--report", inputs=inputs)
    plots = args.plots or (str(Path(args.report).parent) if args.report else None)
    if plots:
        check_output_dir(plots, option="--plots" if args.plots else "--report (figures)",
                         inputs=inputs)
    if args.json and args.report and Path(args.json).resolve() == Path(args.report).resolve():
        raise InputError(f"{args.json}: --json is the same file as --report")


def run(args: argparse.Namespace) -> int:
    """Evaluate and print the metrics table."""
    from ..errors import ParameterError
    from ..estimators import load_estimator
    from ..evaluation import ExperimentSettings, evaluate, metrics_table
    from ..trajectory import excitation_trajectory

    if args.ts is not None and args.ts > MAX_TS_S:
        raise InputError(f"--ts: must be ≤ {MAX_TS_S:g} s (the controller's sample period), "
                         f"got {args.ts:g}")
    rig = rig_from_args(args, GAIN_OPTIONS)
    rig = friction_override(rig, args.friction)
    if rig.gains.ts_s > MAX_TS_S:
        raise InputError(f"{args.rig}: controller.ts_s: must be ≤ {MAX_TS_S:g} s for "
                         f"evaluate, got {rig.gains.ts_s:g}")
    if args.monte_carlo is not None:
        from ._montecarlo import run_monte_carlo_command

        return run_monte_carlo_command(args, rig)
    _check_outputs(args)
    if args.amplitude is not None and args.trajectory != "paper":
        raise InputError(f"--amplitude applies to --trajectory paper, not {args.trajectory}")
    reference = None
    if args.trajectory == "excitation":
        reference = excitation_trajectory(40.0, seed=args.seed)
    elif args.trajectory != "paper":
        reference = reference_from_option(args.trajectory, rig)
    # 3 runs (CC, CCNN, oracle) of the trajectory, 3 more for the second experiment
    duration = 8.0 if reference is None else float(reference.duration_s)
    c.check_simulation_size(duration, rig.ts_s, None, runs=3 if args.no_second else 6,
                            options=(f"({duration:g} s trajectory)", "--ts", "(sub-steps)"))
    estimator = load_estimator(args.weights)
    try:
        settings = ExperimentSettings(
            amplitude_m=0.3 if args.amplitude is None else args.amplitude, seed=args.seed,
            reference=reference)
    except ParameterError as exc:
        field = exc.name.rsplit(".", 1)[-1]
        option = _OPTION_OF.get(field)
        if option is None:
            raise
        raise InputError(f"{option}: {str(exc).split(': ', 1)[-1]}") from None
    result = evaluate(rig, estimator, settings, second=not args.no_second,
                      plots_dir=args.plots, report_path=args.report, json_path=args.json,
                      sweep=args.sweep, progress=c.progress_enabled(args),
                      notes=(f"Weights: `{Path(args.weights)}`",), rig_source=args.rig)
    print(metrics_table(result.primary.metrics))
    if result.second is not None:
        g = result.second.rig.gains
        print(f"\nsecond experiment (λ = {g.lambda_per_s:g} 1/s, ts = {g.ts_s:g} s):")
        print(metrics_table(result.second.metrics))
    wrote = [f"metrics {result.json_path}" if result.json_path else "",
             f"figures in {args.plots}/" if args.plots else "",
             f"report {result.report_path}" if result.report_path else ""]
    if any(wrote):
        print("\nwrote " + ", ".join(w for w in wrote if w))
    return 0
