"""``frictionnet train PATTERNS.csv --out RUN_DIR [...]``: train a friction network."""

from __future__ import annotations

import argparse

from ..errors import InputError, ParameterError
from . import _common as c

__all__ = ["add_parser", "run"]

# parameter name in library errors -> the option of this command
_OPTION_OF = {"lr": "--lr", "momentum": "--momentum", "batch_size": "--batch-size",
              "validation_fraction": "--validation-fraction", "devices": "--devices",
              "strategy": "--strategy", "restarts": "--restarts",
              "max_iterations": "--max-iterations", "target_error": "--target-error",
              "inputs": "--inputs", "hidden": "--hidden", "optimizer": "--optimizer",
              "inner_validation_fraction": "--inner-validation-fraction",
              "output_activation": "--output-activation", "spec": "--inputs/--hidden"}
_STRATEGIES = ("auto", "ddp")


def _batch_size(text: str) -> int | None:
    if text == "full":
        return None
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected 'full' or a positive integer, "
                                         f"got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {n}")
    return n


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the ``train`` sub-command."""
    from ..network import OPTIMIZERS

    p = subparsers.add_parser(
        "train", help="train a friction network (default the paper's 2-4-1; TensorBoard in "
                      "RUN_DIR)",
        description="Default: the paper's 2-4-1 network on (force, velocity), backpropagation "
                    "with momentum and the paper's stopping rule. Writes RUN_DIR/weights.npz, "
                    "PNG plots and train_summary.json (SGD also TensorBoard logs and "
                    "checkpoints); prints honest held-out metrics.")
    p.add_argument("patterns", metavar="PATTERNS", help="patterns CSV (or .parquet)")
    p.add_argument("--out", metavar="RUN_DIR", required=True,
                   help="run folder (new or empty; written beside it and renamed at the end)")
    p.add_argument("--overwrite", action="store_true", help="replace a non-empty RUN_DIR")
    p.add_argument("--inputs", default="force,velocity", metavar="NAMES",
                   help="network inputs, comma list of force, velocity, position "
                        "(default force,velocity, the paper's Eq. 12)")
    p.add_argument("--hidden", default="4", metavar="WIDTHS",
                   help="hidden layer widths, e.g. 4 (default, the paper's) or 8,8")
    p.add_argument("--output-activation", default="tanh", choices=("tanh", "linear"),
                   help="output neuron activation (default tanh, the paper's)")
    p.add_argument("--optimizer", default="sgd", choices=OPTIMIZERS,
                   help="sgd (default: the paper's SGD + momentum and stopping rule), lbfgs "
                        "(torch L-BFGS, full batch) or lm (Levenberg-Marquardt)")
    p.add_argument("--max-iterations", type=c.positive_int, default=None,
                   help="iteration limit (default: sgd 10000, the paper's; lbfgs 500; "
                        "lm 150 function evaluations)")
    p.add_argument("--target-error", type=c.nonnegative_float, default=0.01,
                   help="target total output error, normalised (default 0.01)")
    p.add_argument("--lr", type=c.positive_float, default=0.5,
                   help="SGD learning rate (default 0.5)")
    p.add_argument("--momentum", type=c.momentum, default=0.9, help="SGD momentum (default 0.9)")
    p.add_argument("--batch-size", type=_batch_size, default=None, metavar="full|N",
                   help="full batch (default, the paper's rule) or mini-batches of N")
    p.add_argument("--seed", type=c.seed, default=0, help="random seed (default 0)")
    p.add_argument("--validation-fraction", type=c.open_unit_interval, default=0.2,
                   help="held-out last block in time (default 0.2)")
    p.add_argument("--devices", type=c.positive_int, default=1,
                   help="CPU processes, at most the machine's cores (default 1)")
    p.add_argument("--strategy", default="auto",
                   help="Lightning strategy: auto or ddp (default auto)")
    p.add_argument("--restarts", type=c.positive_int, default=1,
                   help="independent trainings from seeds SEED, SEED+1, ...; the one with the "
                        "lowest error on inner validation rows (blocks spread across the "
                        "training part) is kept, never by the held-out block (default 1)")
    p.add_argument("--validate", metavar="OTHER.csv",
                   help="also score the trained network on other patterns (every sample; "
                        "never used to choose); warns when they were prepared differently")
    p.add_argument("--inner-validation-fraction", type=c.open_unit_interval, default=0.2,
                   help="inner validation rows for --restarts, fraction of the training "
                        "part (default 0.2)")
    return p


def _config(args: argparse.Namespace) -> tuple[object, object]:
    """(NetSpec, TrainConfig) of the options, each group from its options."""
    from ..estimators import NetSpec
    from ..network import (
        ComputeConfig,
        LoggingConfig,
        OptimizerConfig,
        StoppingConfig,
        TrainConfig,
        ValidationConfig,
    )

    base = NetSpec.parse(inputs=args.inputs, hidden=args.hidden)
    spec = NetSpec(inputs=base.inputs, hidden=base.hidden,
                   output_activation=args.output_activation)
    config = TrainConfig(
        optimizer=OptimizerConfig(name=args.optimizer, lr=args.lr, momentum=args.momentum,
                                  batch_size=args.batch_size),
        stopping=StoppingConfig(max_iterations=args.max_iterations,
                                target_error=args.target_error),
        validation=ValidationConfig(fraction=args.validation_fraction, restarts=args.restarts,
                                    inner_fraction=args.inner_validation_fraction),
        logging=LoggingConfig(progress_bar=c.progress_enabled(args)),
        compute=ComputeConfig(devices=args.devices, strategy=args.strategy),
        seed=args.seed)
    return spec, config


def run(args: argparse.Namespace) -> int:
    """Train and report."""
    if args.strategy not in _STRATEGIES:
        raise InputError(f"--strategy: expected one of {', '.join(_STRATEGIES)}, "
                         f"got {args.strategy!r}")
    try:
        spec, config = _config(args)
    except ParameterError as exc:
        option = _OPTION_OF.get(exc.name, f"--{exc.name.replace('_', '-')}")
        raise InputError(f"{option}: {str(exc).split(': ', 1)[-1]}") from None
    from .._io import check_input_file, check_output_dir, sidecar_json

    c.check_devices(args.devices)
    check_input_file(args.patterns)
    if args.validate is not None:
        check_input_file(args.validate, option="--validate")
    out = check_output_dir(args.out, option="--out",
                           inputs=(args.patterns, sidecar_json(args.patterns),
                                   *((args.validate, sidecar_json(args.validate))
                                     if args.validate else ())))
    if out.is_dir() and any(out.iterdir()) and not args.overwrite:
        raise InputError(f"{out}: --out: folder exists and is not empty (choose another "
                         "RUN_DIR or pass --overwrite)")
    from ..network import train_network

    try:
        res = train_network(args.patterns, config, spec=spec, out_dir=args.out,
                            overwrite=args.overwrite, validate=args.validate)
    except ParameterError as exc:
        option = _OPTION_OF.get(exc.name)
        if option is None:
            raise
        raise InputError(f"{option}: {str(exc).split(': ', 1)[-1]}") from None
    if res.weights_path is not None:       # rank 0 only under DDP
        m = res.estimator.metadata
        print(f"network {spec.name}, optimizer {config.optimizer.name}, "
              f"training {res.train_time_s:.2f} s")
        print(f"stopped: {res.stop_reason} after {res.iterations} iterations; "
              f"total output error train {res.final_train_error:.4f}, "
              f"held-out {res.final_validation_error:.4f}")
        h = res.holdout
        line = (f"held-out last {config.validation.fraction:.0%}: RMS friction error "
                f"{h['rms_friction_N']:.2f} N, relative error ‖F − F̂‖/‖F‖ "
                f"{100 * h['relative_error']:.2f} %, R² {h['r2']:.4f}")
        if "rms_true_friction_N" in h:
            line += f", rms_true_friction_N {h['rms_true_friction_N']:.2f} N"
        line += f", extrapolation {100 * h['extrapolation_fraction']:.1f} % of the samples"
        print(line)
        if res.validation is not None:
            v = res.validation
            print(f"validation on {args.validate} (every sample): RMS friction error "
                  f"{v['rms_friction_N']:.2f} N, relative error {100 * v['relative_error']:.2f}"
                  f" %, R² {v['r2']:.4f}, extrapolation {100 * v['extrapolation_fraction']:.1f}"
                  " % of the samples")
        world = m.get("world_size", 1)
        if world > 1:
            print(f"data-parallel: {world} processes ({args.strategy}, gloo on CPU)")
        if config.validation.restarts > 1:
            print(f"kept restart {m['selected_restart']} of {config.validation.restarts} "
                  f"({m['selection']})")
        _print_outputs(res, restarts=config.validation.restarts)
    return 0


def _print_outputs(res: object, *, restarts: int) -> None:
    """Say where every output went."""
    run = res.run_dir
    print(f"wrote {run}/:")
    rows = [("weights", res.weights_path), ("training curve", res.curve_png),
            ("held-out friction", res.friction_png), ("summary", run / "train_summary.json"),
            ("best checkpoint", res.checkpoint_path)]
    if restarts > 1:
        rows.append(("restarts", run / "restart-*"))
    for label, path in rows:
        if path is not None:
            print(f"  {label + ':':<19}{path}")
    if restarts > 1:      # one TensorBoard run per restart, compared side by side
        print(f"TensorBoard: tensorboard --logdir {run}   (kept restart: {res.tensorboard_dir})")
    elif res.tensorboard_dir is not None:
        print(f"TensorBoard: tensorboard --logdir {res.tensorboard_dir}")
