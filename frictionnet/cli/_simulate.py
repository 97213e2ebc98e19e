"""``frictionnet simulate``: run the simulated rig in closed loop, write a log (docs/SPEC.md §8)."""

from __future__ import annotations

import argparse
from pathlib import Path

from . import _common as c
from ._rig import (
    GAIN_OPTIONS,
    add_rig_option,
    friction_override,
    reference_from_option,
    rig_from_args,
)


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the ``simulate`` sub-command."""
    p = subparsers.add_parser(
        "simulate", help="run the simulated rig in closed loop, write LOG.csv + LOG.json",
        description="Run the cascade controller (CC, CCNN or the true-friction oracle) on the "
                    "simulated hydraulic rig and write the log (CSV) and its metadata (JSON).")
    p.add_argument("--out", required=True, metavar="LOG.csv", help="log to write (.csv)")
    p.add_argument("--controller", choices=("cc", "ccnn", "oracle"), default="cc",
                   help="cc: no friction compensation; ccnn: network feed-forward "
                        "(needs --weights); oracle: the simulator's true friction (default cc)")
    p.add_argument("--weights", metavar="W.npz",
                   help="estimator for --controller ccnn: network weights (.npz/.json) or a "
                        "parametric model (fit-baseline --json)")
    p.add_argument("--trajectory", default="paper", metavar="paper|excitation|REF.csv",
                   help="paper: Eq. 24-25, 8 s; excitation: seeded training excitation; "
                        "REF.csv: a reference of t [s], yd [m] (quintic spline; default paper)")
    p.add_argument("--amplitude", type=c.positive_float, default=None, metavar="M",
                   help="paper plateau Y [m] (default 0.3); for excitation its largest "
                        "|position| [m] (default 0.32)")
    p.add_argument("--duration", type=c.positive_float, default=40.0, metavar="S",
                   help="excitation length [s] (default 40)")
    p.add_argument("--lambda", dest="lam", type=c.positive_float, default=None, metavar="L",
                   help="Slotine-Li gain λ [1/s] (default: the rig's, 25)")
    p.add_argument("--ts", type=c.positive_float, default=None, metavar="S",
                   help="control / sample period [s] (default: the rig's, 0.001)")
    p.add_argument("--seed", type=c.seed, default=0, metavar="N",
                   help="seed of the sensor noise and of the excitation (default 0)")
    p.add_argument("--friction", choices=("lugre", "stribeck"), default=None,
                   help="rig friction model (default: the rig's, lugre); a model other than "
                        "the rig file's takes its default parameters")
    p.add_argument("--substeps", type=c.positive_int, default=None, metavar="N",
                   help="RK4 sub-steps per control period (default: sub-step ≤ 0.1 ms)")
    c.add_plot_options(p, default="LOG.png beside the log")
    add_rig_option(p)
    return p


def run(args: argparse.Namespace) -> int:
    """Simulate, write the log atomically and print a one-line summary."""
    from .._io import check_input_file, check_output_file, human_seconds
    from ..control import OracleEstimator
    from ..errors import InputError, ParameterError
    from ..rig import simulate
    from ..trajectory import excitation_trajectory, paper_trajectory

    out = Path(args.out)
    if out.suffix.lower() != ".csv":
        raise InputError(f"--out {out}: expected a .csv file name (metadata goes beside it "
                         f"as .json)")
    png = None if args.no_plot else Path(args.plot) if args.plot else out.with_suffix(".png")
    inputs = tuple(p for p in (args.weights, args.rig, args.trajectory) if p)
    for path, option in ((out, "--out"), (out.with_suffix(".json"), "--out (metadata)"),
                         (png, "--plot")):
        if path is not None:
            check_output_file(path, option=option, inputs=inputs)
    if png is not None and png.suffix.lower() != ".png":
        raise InputError(f"{png}: --plot: expected a .png file name")
    if args.controller == "ccnn" and not args.weights:
        raise InputError("--controller ccnn needs --weights W.npz")
    if args.weights and args.controller != "ccnn":
        raise InputError(f"--weights is only used with --controller ccnn, "
                         f"not {args.controller}")
    if args.weights:
        check_input_file(args.weights, option="--weights")
    rig = friction_override(rig_from_args(args, GAIN_OPTIONS), args.friction)
    duration = 8.0 if args.trajectory == "paper" else args.duration
    if args.trajectory in ("paper", "excitation"):    # before a long excitation is built
        _, seconds = c.check_simulation_size(duration, rig.ts_s, args.substeps)
    if args.trajectory == "paper":
        traj = paper_trajectory(0.3 if args.amplitude is None else args.amplitude)
    elif args.trajectory != "excitation":
        if args.amplitude is not None:
            raise InputError("--amplitude applies to --trajectory paper or excitation, not to "
                             "a reference file")
        traj = reference_from_option(args.trajectory, rig)
        duration = float(traj.duration_s)
        _, seconds = c.check_simulation_size(duration, rig.ts_s, args.substeps)
    else:
        kw = {} if args.amplitude is None else {"max_position_m": args.amplitude}
        try:
            traj = excitation_trajectory(args.duration, seed=args.seed, **kw)
        except ParameterError as exc:  # name the option the user typed
            option = {"max_position_m": "--amplitude", "duration_s": "--duration"}.get(
                exc.name, exc.name)
            raise InputError(f"{option}: {str(exc).split(': ', 1)[-1]}") from None

    estimator = None
    if args.controller == "ccnn":
        from ..estimators import load_estimator

        estimator = load_estimator(args.weights)
    elif args.controller == "oracle":
        estimator = OracleEstimator()

    if seconds > c.ANNOUNCE_SECONDS and c.progress_enabled(args):
        import sys

        print(f"simulating {duration:g} s at ts = {rig.ts_s:g} s: about "
              f"{human_seconds(seconds)} or more ...", file=sys.stderr, flush=True)
    log = simulate(rig, traj, estimator=estimator, substeps=args.substeps, seed=args.seed)
    log.metadata["rig_file"] = args.rig
    # the log, its metadata and the figure appear together at the end of the command, or
    # none does and the previous ones stay (the CLI's staged_outputs)
    log.write(out)
    if png is not None:
        from ..evaluation import plot_log

        plot_log(log, png)
    err = log.frame["true_y"].to_numpy() - log.frame["yd"].to_numpy()
    rms_mm = log.tracking_error_rms_m() * 1e3
    print(f"wrote {out} (+ {out.with_suffix('.json').name}): {len(err)} samples, "
          f"{args.controller} on {traj.name}, rms tracking error {rms_mm:.4g} mm "
          f"(max {abs(err).max() * 1e3:.4g} mm)" + (f"; figure {png}" if png else ""))
    return 0
