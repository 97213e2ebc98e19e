"""`train_network`: the project's Lightning training path, from patterns to ``weights.npz``."""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import math
import os
import signal
import sys
import time
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .._io import human_seconds, shown_path, staged_folder, write_json
from .._version import __version__
from ..errors import InputError, ParameterError
from ..estimator import NetworkEstimator

__all__ = ["TrainResult", "train_network"]

_log = logging.getLogger(__name__)
_clock = time.monotonic         # of the restart progress messages


@dataclass(frozen=True)
class TrainResult:
    """What `train_network` produced.

    Attributes
    ----------
    estimator : NetworkEstimator
        The trained network (float64 weights) with its metadata.
    stop_reason : str
        ``"target_error"`` or ``"max_iterations"``.
    iterations : int
        Paper iterations done (passes over all training patterns).
    final_train_error : float
        Total output error Σ|err|/N (normalised) of the final weights on the training block.
    final_validation_error : float
        The same on the held-out time block.
    validation_rms_N : float
        RMS error [N] against the friction target FAc on the held-out block.
    validation_rms_true_N : float or None
        RMS error [N] against ``true_friction`` on the held-out block, if the patterns have it.
    run_dir, weights_path, tensorboard_dir, checkpoint_path, curve_png, friction_png : Path
        Outputs; ``checkpoint_path`` is the best held-out checkpoint (``checkpoints/last.ckpt``
        holds the final state). Paths are None when not written (``write_outputs=False``,
        or a DDP process other than rank 0).
    """

    estimator: NetworkEstimator
    stop_reason: str
    iterations: int
    final_train_error: float
    final_validation_error: float
    validation_rms_N: float
    validation_rms_true_N: float | None
    run_dir: Path
    weights_path: Path | None
    tensorboard_dir: Path | None
    checkpoint_path: Path | None
    curve_png: Path | None
    friction_png: Path | None


@contextlib.contextmanager
def _quiet_lightning_info() -> Iterator[None]:
    """Hide Lightning's start-up INFO lines (accelerator summary, logger tips) while training.

    Warnings and errors still show; the run's own progress bar and summary are unaffected.
    """
    import logging

    loggers = [logging.getLogger(name) for name in ("lightning.pytorch", "lightning.fabric")]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(max(lg.getEffectiveLevel(), logging.WARNING))
    try:
        yield
    finally:
        for lg, level in zip(loggers, levels, strict=True):
            lg.setLevel(level)


def _find_key(obj: Any, names: tuple[str, ...]) -> float | None:
    """First numeric value under any of ``names`` in a nested dict (depth-first)."""
    if isinstance(obj, dict):
        for name in names:
            val = obj.get(name)
            if isinstance(val, int | float) and not isinstance(val, bool):
                return float(val)
        for val in obj.values():
            found = _find_key(val, names)
            if found is not None:
                return found
    return None


@contextlib.contextmanager
def _torch_threads(n: int | None) -> Iterator[None]:
    import torch

    old = torch.get_num_threads()
    if n is not None:
        torch.set_num_threads(int(n))
    try:
        yield
    finally:
        torch.set_num_threads(old)


def _errors(net: Any, dm: Any, frame: pd.DataFrame) -> tuple[float, float, float | None]:
    """(Σ|err|/N normalised, RMS [N] vs target, RMS [N] vs true_friction) of ``frame``."""
    import torch

    xa, y = dm.normalise(frame)
    with torch.no_grad():
        o = net.normalised_forward(xa[:2].T).double().numpy()
    yn = y.double().numpy()
    scale = float(net.output_scale)
    est = float(net.output_offset) + scale * o
    rms_true = None
    if "true_friction" in frame.columns:
        rms_true = float(np.sqrt(np.mean((est - frame["true_friction"].to_numpy(float)) ** 2)))
    return (float(np.mean(np.abs(o - yn))), float(np.sqrt(np.mean((o - yn) ** 2))) * scale,
            rms_true)


def _progress_bar_class() -> type:
    from lightning.pytorch.callbacks import TQDMProgressBar

    class _IterationBar(TQDMProgressBar):
        """Lightning's TQDM bar (one tick per chunk of iterations) showing the iteration, on
        stderr (Lightning's own bars write to stdout, where the results go).
        """

        def init_train_tqdm(self) -> Any:
            with contextlib.redirect_stdout(sys.stderr):
                return super().init_train_tqdm()

        def init_validation_tqdm(self) -> Any:
            with contextlib.redirect_stdout(sys.stderr):
                return super().init_validation_tqdm()

        def get_metrics(self, trainer: Any, pl_module: Any) -> dict[str, Any]:
            items = super().get_metrics(trainer, pl_module)
            items.pop("v_num", None)
            if "iteration" in items:
                items["iteration"] = int(float(items["iteration"]))
            return items

    return _IterationBar


def train_network(patterns: pd.DataFrame | str | os.PathLike[str], *,
                  out_dir: str | os.PathLike[str],
                  max_iterations: int = 10000, target_error: float = 0.01,
                  lr: float = 0.5, momentum: float = 0.9, batch_size: int | None = None,
                  seed: int = 0, validation_fraction: float = 0.2, devices: int = 1,
                  strategy: str = "auto", iterations_per_step: int = 100,
                  validate_every_iterations: int = 1000, threads: int | None = 1,
                  dtype: str = "float32", output_margin: float = 1.25,
                  progress_bar: bool | None = None, write_outputs: bool = True,
                  log_figures: bool = True,
                  patterns_metadata: dict[str, Any] | None = None,
                  restarts: int = 1, overwrite: bool = False) -> TrainResult:
    """Train the 2-4-1 friction network with Lightning and write ``out_dir/weights.npz``.

    Parameters
    ----------
    patterns : DataFrame or path
        Training patterns (columns ``force`` [N], ``velocity`` [m/s], ``friction`` [N],
        optionally ``t`` [s], ``true_friction`` [N]), or a patterns CSV/Parquet file (its
        ``PATTERNS.json`` is read for the rig mass and area).
    out_dir : path
        Run folder: ``weights.npz``, ``tensorboard/``, ``checkpoints/`` (``best-iterN.ckpt``
        by held-out error, ``last.ckpt`` final), ``training_curve.png``,
        ``friction_validation.png``, ``train_summary.json``.
    max_iterations : int
        Iteration limit of the paper's stopping rule (10000).
    target_error : float
        Target total output error Σ|err|/N on the normalised output (0.01).
    lr, momentum : float
        SGD learning rate and momentum (gradient of the MSE on the normalised output). The
        paper does not give its values; 0.5 and 0.9 train the default simulated log in a few
        hundred full-batch iterations.
    batch_size : int or None
        None = full batch (the paper's iteration); otherwise mini-batches per pass.
    seed : int
        Seed for `lightning.seed_everything` (weight initialisation, shuffling).
    validation_fraction : float
        Held-out fraction, the last block in time.
    devices : int
        CPU processes; with ``strategy="ddp"`` (gloo) data-parallel training.
    strategy : str
        Lightning strategy: ``"auto"`` or ``"ddp"`` (spawn strategies are refused: their
        workers do not return the stopping rule's state).
    iterations_per_step : int
        Paper iterations inside one Lightning step (see `frictionnet.network._lightning`).
    validate_every_iterations : int
        Validation (held-out error, checkpoint) interval in iterations.
    threads : int or None
        torch intra-op threads during training; None leaves torch's setting. 1 is the
        default: on 8000 patterns (4×8000 tensors) a second thread gained nothing on the
        2-core test machine (10000 iterations 2.1–2.3 s either way when idle, up to 10× slower
        with 2 threads when the other core was busy; the plain-torch loop 5.0 s vs 5.7 s).
    dtype : str
        Training precision, ``"float32"`` (default) or ``"float64"``; exported weights are
        float64 either way.
    output_margin : float
        Output-scale head-room over the training friction half-range (see `Normaliser.fit`).
    progress_bar : bool or None
        Show Lightning's TQDM progress bar on stderr; None (default): only when stderr is a
        terminal.
    write_outputs : bool
        Write weights, plots and summary (False: TensorBoard/checkpoints only).
    log_figures : bool
        Log the estimated-vs-computed friction figure to TensorBoard.
    patterns_metadata : dict, optional
        Metadata of in-memory patterns (rig mass/area are looked up in it).
    restarts : int
        Independent trainings from seeds ``seed, seed + 1, …``; the one with the lowest
        held-out error is kept (a 4-neuron tanh network has distinct local minima, some of
        which miss the stick region). Each restart's run lives in ``out_dir/restart-K/``;
        the kept one's weights, plots and summary are copied to ``out_dir`` and the weights
        metadata lists every restart. Progress (restart k of N, time left) is logged at INFO
        level on the ``frictionnet`` logger.
    overwrite : bool
        Replace a non-empty ``out_dir``. The run is written in a stage folder beside
        ``out_dir`` and renamed into place at the end (`frictionnet._io.staged_folder`): a
        failed, interrupted (KeyboardInterrupt, exit 130 in the CLI) or killed run leaves
        ``out_dir`` as it was, and a second run on the same ``out_dir`` is refused.

    Returns
    -------
    TrainResult
    """
    if progress_bar is None:
        progress_bar = sys.stderr.isatty()
    run_dir = Path(out_dir)
    if run_dir.exists() and not run_dir.is_dir():
        raise InputError(f"{run_dir}: --out: is a file, expected a run folder")
    with staged_folder(run_dir, overwrite=overwrite, option="out_dir",
                       inputs=(None if isinstance(patterns, pd.DataFrame) else patterns,)
                       ) as staged:
        res = _train_network(patterns, out_dir=staged.stage, max_iterations=max_iterations,
                              target_error=target_error, lr=lr, momentum=momentum,
                              batch_size=batch_size, seed=seed,
                              validation_fraction=validation_fraction, devices=devices,
                              strategy=strategy, iterations_per_step=iterations_per_step,
                              validate_every_iterations=validate_every_iterations,
                              threads=threads, dtype=dtype, output_margin=output_margin,
                              progress_bar=progress_bar, write_outputs=write_outputs,
                              log_figures=log_figures, patterns_metadata=patterns_metadata,
                              restarts=restarts, shown=staged.shown)
    return dataclasses.replace(res, **{k: staged.shown(getattr(res, k)) for k in _PATH_FIELDS})


_PATH_FIELDS = ("run_dir", "weights_path", "tensorboard_dir", "checkpoint_path", "curve_png",
                "friction_png")


def _train_network(patterns: pd.DataFrame | str | os.PathLike[str], *, out_dir: Path,
                   max_iterations: int, target_error: float, lr: float, momentum: float,
                   batch_size: int | None, seed: int, validation_fraction: float,
                   devices: int, strategy: str, iterations_per_step: int,
                   validate_every_iterations: int, threads: int | None, dtype: str,
                   output_margin: float, progress_bar: bool, write_outputs: bool,
                   log_figures: bool, patterns_metadata: dict[str, Any] | None,
                   restarts: int, shown: Any = Path) -> TrainResult:
    """`train_network` inside its (stage) folder ``out_dir``; ``shown`` maps a path in it to
    where it ends up (for the summary).
    """
    if restarts != 1:
        return _train_restarts(patterns, out_dir=out_dir, restarts=restarts, seed=seed,
                               write_outputs=write_outputs, shown=shown,
                               options=dict(max_iterations=max_iterations,
                                            target_error=target_error, lr=lr,
                                            momentum=momentum, batch_size=batch_size,
                                            validation_fraction=validation_fraction,
                                            devices=devices, strategy=strategy,
                                            iterations_per_step=iterations_per_step,
                                            validate_every_iterations=validate_every_iterations,
                                            threads=threads, dtype=dtype,
                                            output_margin=output_margin,
                                            progress_bar=progress_bar, log_figures=log_figures,
                                            patterns_metadata=patterns_metadata))
    import lightning as L
    import torch
    from lightning.pytorch.callbacks import ModelCheckpoint
    from lightning.pytorch.loggers import TensorBoardLogger

    from ._lightning import FrictionDataModule, FrictionLightningModule, PaperStoppingRule

    _IterationProgressBar = _progress_bar_class()

    if isinstance(patterns, pd.DataFrame):
        frame, meta, source = patterns, dict(patterns_metadata or {}), "<DataFrame>"
    else:
        from ..data import read_patterns

        read = read_patterns(patterns, required=("force", "velocity", "friction"))
        frame, meta = read.frame, read.metadata
        source = str(shown_path(patterns))
    if devices < 1:
        raise ParameterError("devices", f"must be ≥ 1, got {devices}")
    if "spawn" in str(strategy):
        # spawned workers do not hand the stopping rule's state back to this process
        raise ParameterError("strategy", f"{strategy!r} is not supported; use 'ddp' "
                             "(one process per device, gloo on CPU)")
    if validate_every_iterations < 1:
        raise ParameterError("validate_every_iterations", "must be ≥ 1")
    if not (isinstance(lr, int | float) and math.isfinite(lr) and lr > 0):
        raise ParameterError("lr", f"must be a finite number > 0, got {lr}")
    run_dir = Path(out_dir)

    k = max(1, min(int(iterations_per_step), int(max_iterations)))
    steps_per_epoch = max(1, math.ceil(min(validate_every_iterations, max_iterations) / k))
    max_epochs = math.ceil(max_iterations / (k * steps_per_epoch))

    # everything that can refuse the input is built before the run folder is created
    try:
        dm = FrictionDataModule(frame, validation_fraction=validation_fraction,
                                batch_size=batch_size, steps_per_epoch=steps_per_epoch,
                                output_margin=output_margin, dtype=dtype)
    except ParameterError:
        raise
    except InputError as exc:
        text = str(exc)
        raise InputError(f"{source}: {text.removeprefix('patterns: ')}") from None
    rule = PaperStoppingRule(target_error=target_error, max_iterations=max_iterations)
    FrictionLightningModule(lr=lr, momentum=momentum, iterations_per_step=k, dtype=dtype,
                            seed=seed, log_figures=False)  # validates lr and momentum
    run_dir.mkdir(parents=True, exist_ok=True)
    det_before = torch.are_deterministic_algorithms_enabled()
    with _torch_threads(threads), _quiet_lightning_info(), warnings.catch_warnings():
        warnings.filterwarnings("ignore", ".*does not have many workers.*")
        warnings.filterwarnings("ignore", ".*smaller than the logging interval.*")
        warnings.filterwarnings("ignore", ".*`isinstance.*treespec.*")
        L.seed_everything(seed, workers=True, verbose=False)
        module = FrictionLightningModule(lr=lr, momentum=momentum, iterations_per_step=k,
                                         dtype=dtype, seed=seed, log_figures=log_figures)
        logger = TensorBoardLogger(save_dir=str(run_dir), name="tensorboard")
        ckpt = ModelCheckpoint(dirpath=str(run_dir / "checkpoints"),
                               filename="best-iter{iteration:.0f}",
                               monitor="val/total_output_error", mode="min", save_top_k=1,
                               save_last=False, auto_insert_metric_name=False)
        callbacks: list[Any] = [rule, ckpt]
        if progress_bar:
            callbacks.append(_IterationProgressBar(refresh_rate=1))
        trainer = L.Trainer(accelerator="cpu", devices=devices, strategy=strategy,
                            max_epochs=max_epochs, logger=logger, callbacks=callbacks,
                            deterministic=True, enable_progress_bar=progress_bar,
                            enable_model_summary=False, num_sanity_val_steps=0,
                            log_every_n_steps=1, use_distributed_sampler=False,
                            default_root_dir=str(run_dir))
        sigint = signal.getsignal(signal.SIGINT)
        try:
            try:
                trainer.fit(module, datamodule=dm)
            except SystemExit:
                # Lightning turns KeyboardInterrupt into a graceful shutdown and sys.exit(1)
                if trainer.interrupted:
                    raise KeyboardInterrupt from None
                raise
            if trainer.interrupted:       # never write weights after an interruption
                raise KeyboardInterrupt
            # the final state (ModelCheckpoint keeps the best held-out one)
            trainer.save_checkpoint(run_dir / "checkpoints" / "last.ckpt", weights_only=False)
        finally:
            torch.use_deterministic_algorithms(det_before)
            with contextlib.suppress(ValueError, TypeError):   # Lightning ignores SIGINT
                signal.signal(signal.SIGINT, sigint)           # after an interrupt

    net = module.net
    train_err, _, _ = _errors(net, dm, dm.train_frame)
    val_err, val_rms, val_rms_true = _errors(net, dm, dm.val_frame)
    reason = rule.reason or "interrupted"
    mass = _find_key(meta, ("mass_kg", "mass"))
    area = _find_key(meta, ("area_m2", "area"))
    nz = dm.normaliser
    metadata: dict[str, Any] = {
        "format": "frictionnet-weights",
        "software_version": __version__,
        "training_data": source,
        "n_train_patterns": int(len(dm.train_frame)),
        "n_validation_patterns": int(len(dm.val_frame)),
        "validation": f"last {validation_fraction:.0%} of the patterns in time",
        "stop_reason": reason,
        "iterations": int(rule.iterations),
        "target_error": float(target_error),
        "max_iterations": int(max_iterations),
        "final_train_error": train_err,
        "final_validation_error": val_err,
        "validation_rms_N": val_rms,
        "validation_rms_true_N": val_rms_true,
        "rig": {"mass_kg": mass, "area_m2": area},
        "seed": int(seed),
        "lr": float(lr),
        "momentum": float(momentum),
        "batch_size": "full" if batch_size is None else int(batch_size),
        "dtype": dtype,
        "devices": int(devices),
        "world_size": int(trainer.world_size),
        "strategy": str(strategy),
        "normalisation": {"inputs": "mid-range offset, half-range scale (training block)",
                          "output": f"mid-range offset, {output_margin} × half-range scale",
                          "input_offset": list(nz.input_offset),
                          "input_scale": list(nz.input_scale),
                          "output_offset": nz.output_offset, "output_scale": nz.output_scale},
    }
    estimator = net.to_estimator(metadata)
    weights_path = curve_png = friction_png = None
    tb_dir = Path(logger.log_dir) if trainer.is_global_zero else None
    ckpt_path = Path(ckpt.best_model_path) if ckpt.best_model_path else None
    if write_outputs and trainer.is_global_zero:
        from ._plots import curve_figure, friction_figure, save_figure

        weights_path = estimator.save(run_dir / "weights.npz")
        curve_png = save_figure(curve_figure(rule.history, module.val_history, target_error),
                                run_dir / "training_curve.png")
        est_val = estimator.estimate_array(dm.val_frame["force"].to_numpy(float),
                                           dm.val_frame["velocity"].to_numpy(float))
        friction_png = save_figure(friction_figure(dm.val_frame, est_val),
                                   run_dir / "friction_validation.png")
        write_json(run_dir / "train_summary.json",
                   {**metadata, "weights": str(shown(weights_path)),
                    "tensorboard": str(shown(tb_dir)),
                    "checkpoint": str(shown(ckpt_path)) if ckpt_path else None})
    return TrainResult(estimator=estimator, stop_reason=reason, iterations=int(rule.iterations),
                       final_train_error=train_err, final_validation_error=val_err,
                       validation_rms_N=val_rms, validation_rms_true_N=val_rms_true,
                       run_dir=run_dir, weights_path=weights_path, tensorboard_dir=tb_dir,
                       checkpoint_path=ckpt_path, curve_png=curve_png,
                       friction_png=friction_png)


def _train_restarts(patterns: Any, *, out_dir: str | os.PathLike[str], restarts: int, seed: int,
                    write_outputs: bool, shown: Any, options: dict[str, Any]) -> TrainResult:
    """`train_network` with several seeds; keep the lowest held-out error (see ``restarts``)."""
    import shutil

    if restarts < 1:
        raise ParameterError("restarts", f"must be ≥ 1, got {restarts}")
    run_dir = Path(out_dir)
    results: list[TrainResult] = []
    t0 = last = 0.0
    for k in range(restarts):
        now = _clock()
        if k == 0:
            t0 = now
        if k == 0 or now - last >= 5.0 or k == restarts - 1:
            eta = "" if k == 0 else f", about {human_seconds((now - t0) / k * (restarts - k))} left"
            _log.info("restart %d/%d (seed %d)%s", k + 1, restarts, seed + k, eta)
            last = now
        results.append(_train_network(patterns, out_dir=run_dir / f"restart-{k}", seed=seed + k,
                                      write_outputs=write_outputs, restarts=1, shown=shown,
                                      **options))
    best_k = min(range(restarts), key=lambda k: results[k].final_validation_error)
    best = results[best_k]
    table = [{"seed": seed + k, "stop_reason": r.stop_reason, "iterations": r.iterations,
              "final_train_error": r.final_train_error,
              "final_validation_error": r.final_validation_error,
              "validation_rms_true_N": r.validation_rms_true_N} for k, r in enumerate(results)]
    metadata = {**best.estimator.metadata, "restarts": table, "selected_restart": best_k,
                "selection": "lowest held-out total output error"}
    estimator = dataclasses.replace(best.estimator, metadata=metadata)
    paths: dict[str, Any] = {}
    if write_outputs and best.weights_path is not None:
        paths["weights_path"] = estimator.save(run_dir / "weights.npz")
        for name in ("curve_png", "friction_png"):
            src = getattr(best, name)
            if src is not None:
                paths[name] = Path(shutil.copy2(src, run_dir / Path(src).name))
        write_json(run_dir / "train_summary.json",
                   {**metadata, "weights": str(shown(paths["weights_path"])),
                    "tensorboard": str(shown(best.tensorboard_dir)),
                    "restart_dirs": [str(shown(r.run_dir)) for r in results]})
    return dataclasses.replace(best, estimator=estimator, run_dir=run_dir, **paths)

