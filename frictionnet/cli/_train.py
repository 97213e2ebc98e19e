"""``frictionnet train PATTERNS.csv --out RUN_DIR [...]``: train the 2-4-1 network."""

from __future__ import annotations

import argparse

from ..errors import InputError, ParameterError

__all__ = ["add_parser", "run"]

# parameter name in library errors -> the option of this command
_OPTION_OF = {"lr": "--lr", "momentum": "--momentum", "batch_size": "--batch-size",
              "validation_fraction": "--validation-fraction", "devices": "--devices",
              "strategy": "--strategy", "restarts": "--restarts",
              "max_iterations": "--max-iterations", "target_error": "--target-error"}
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
    p = subparsers.add_parser(
        "train", help="train the 2-4-1 friction network (Lightning, TensorBoard in RUN_DIR)",
        description="Backpropagation with momentum and the paper's stopping rule; writes "
                    "RUN_DIR/weights.npz, TensorBoard logs, checkpoints and PNG plots.")
    p.add_argument("patterns", metavar="PATTERNS", help="patterns CSV (or .parquet)")
    p.add_argument("--out", metavar="RUN_DIR", required=True, help="run folder")
    p.add_argument("--max-iterations", type=int, default=10000,
                   help="iteration limit (default 10000)")
    p.add_argument("--target-error", type=float, default=0.01,
                   help="target total output error, normalised (default 0.01)")
    p.add_argument("--lr", type=float, default=0.5, help="learning rate (default 0.5)")
    p.add_argument("--momentum", type=float, default=0.9, help="momentum (default 0.9)")
    p.add_argument("--batch-size", type=_batch_size, default=None, metavar="full|N",
                   help="full batch (default, the paper's rule) or mini-batches of N")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--validation-fraction", type=float, default=0.2,
                   help="held-out last block in time (default 0.2)")
    p.add_argument("--devices", type=int, default=1, help="CPU processes (default 1)")
    p.add_argument("--strategy", default="auto",
                   help="Lightning strategy: auto or ddp (default auto)")
    p.add_argument("--restarts", type=int, default=1,
                   help="independent trainings from seeds SEED, SEED+1, ...; the lowest "
                        "held-out error is kept (default 1)")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    return p


def run(args: argparse.Namespace) -> int:
    """Train and report."""
    if args.max_iterations < 1:
        raise InputError(f"--max-iterations: must be ≥ 1, got {args.max_iterations}")
    if not args.target_error >= 0:
        raise InputError(f"--target-error: must be ≥ 0, got {args.target_error}")
    if args.restarts < 1:
        raise InputError(f"--restarts: must be ≥ 1, got {args.restarts}")
    if not args.lr > 0 or args.lr == float("inf"):
        raise InputError(f"--lr: must be a finite number > 0, got {args.lr}")
    if not 0 <= args.momentum < 1:
        raise InputError(f"--momentum: must be in [0, 1), got {args.momentum}")
    if not 0 < args.validation_fraction < 1:
        raise InputError(f"--validation-fraction: must be in (0, 1), "
                         f"got {args.validation_fraction}")
    if args.devices < 1:
        raise InputError(f"--devices: must be ≥ 1, got {args.devices}")
    if args.strategy not in _STRATEGIES:
        raise InputError(f"--strategy: expected one of {', '.join(_STRATEGIES)}, "
                         f"got {args.strategy!r}")
    from .._io import check_output_dir

    check_output_dir(args.out, option="--out", inputs=(args.patterns,))
    from ..network import train_network

    try:
        res = train_network(args.patterns, out_dir=args.out,
                            max_iterations=args.max_iterations,
                            target_error=args.target_error, lr=args.lr, momentum=args.momentum,
                            batch_size=args.batch_size, seed=args.seed,
                            validation_fraction=args.validation_fraction,
                            devices=args.devices, strategy=args.strategy,
                            progress_bar=not args.no_progress, restarts=args.restarts)
    except ParameterError as exc:
        option = _OPTION_OF.get(exc.name)
        if option is None:
            raise
        raise InputError(f"{option}: {str(exc).split(': ', 1)[-1]}") from None
    if res.weights_path is not None:       # rank 0 only under DDP
        true = ("" if res.validation_rms_true_N is None
                else f", RMS vs true friction {res.validation_rms_true_N:.2f} N")
        print(f"stopped: {res.stop_reason} after {res.iterations} iterations; "
              f"total output error train {res.final_train_error:.4f}, "
              f"held-out {res.final_validation_error:.4f} "
              f"(RMS {res.validation_rms_N:.2f} N{true})")
        world = res.estimator.metadata.get("world_size", 1)
        if world > 1:
            print(f"data-parallel: {world} processes ({args.strategy}, gloo on CPU)")
        if args.restarts > 1:
            print(f"kept restart {res.estimator.metadata['selected_restart']} of "
                  f"{args.restarts} (lowest held-out error)")
        print(f"wrote {res.weights_path}")
        print(f"TensorBoard: tensorboard --logdir {res.run_dir / 'tensorboard'}")
    return 0
