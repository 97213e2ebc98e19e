"""One network fit on given rows: SGD through the Lightning Trainer or L-BFGS / LM directly,
restarts chosen on an inner block, and the NumPy estimator of the chosen network.

`fit_rows` is the core `NetworkRegressor.fit` (in memory) and `train_network` (with a run
folder for TensorBoard and checkpoints) share; it writes only into ``run_dir`` when one is
given.
"""

from __future__ import annotations

import contextlib
import logging
import math
import signal
import sys
import time
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .._io import human_seconds
from .._version import __version__
from ..errors import InputError
from ..estimators import WEIGHTS_FORMAT, NetSpec
from ._config import TrainConfig

__all__: list[str] = []

_log = logging.getLogger(__name__)
#: Per-iteration details (the CLI shows them with -vv)
_trace = logging.getLogger("frictionnet.trace.network")
_clock = time.monotonic         # of the restart progress messages


@contextlib.contextmanager
def quiet_lightning_info() -> Iterator[None]:
    """Hide Lightning's start-up INFO lines (accelerator summary, logger tips) while training.

    Warnings and errors still show; the run's own progress bar and summary are unaffected.
    """
    loggers = [logging.getLogger(name) for name in ("lightning.pytorch", "lightning.fabric")]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(max(lg.getEffectiveLevel(), logging.WARNING))
    try:
        yield
    finally:
        for lg, level in zip(loggers, levels, strict=True):
            lg.setLevel(level)


@contextlib.contextmanager
def torch_threads(n: int | None) -> Iterator[None]:
    """Set the torch intra-op threads to ``n`` (None: unchanged) inside the block."""
    import torch

    old = torch.get_num_threads()
    if n is not None:
        torch.set_num_threads(int(n))
    try:
        yield
    finally:
        torch.set_num_threads(old)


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


def total_output_error(net: Any, dm: Any, frame: pd.DataFrame) -> float:
    """The paper's total output error Σ|o − y|/N (normalised) of ``net`` on ``frame``."""
    import torch

    xa, y = dm.normalise(frame)
    with torch.no_grad():
        o = net.normalised_forward(xa[:-1].T.to(net.weights.dtype)).double().numpy()
    return float(np.mean(np.abs(o - y.double().numpy())))


@dataclass
class Fit:
    """One trained network and how it got there."""

    net: Any
    dm: Any
    reason: str
    iterations: int
    history: list[float]
    val_history: list[tuple[int, float]]
    fit_time_s: float
    tb_dir: Path | None = None
    ckpt_path: Path | None = None
    world_size: int = 1
    is_global_zero: bool = True
    extra: dict[str, Any] = field(default_factory=dict)


def _fit_sgd(dm: Any, cfg: TrainConfig, spec: NetSpec, *, seed: int,
             run_dir: Path | None) -> Fit:
    """The paper's SGD + momentum through the Lightning Trainer (stopping rule; TensorBoard
    and checkpoints in ``run_dir``, nothing written without one).
    """
    import lightning as L
    import torch

    from ._lightning import FrictionLightningModule, PaperStoppingRule

    opt = cfg.optimizer
    k = max(1, min(int(cfg.compute.iterations_per_step), int(cfg.iterations)))
    rule = PaperStoppingRule(target_error=cfg.stopping.target_error,
                             max_iterations=cfg.iterations)
    det_before = torch.are_deterministic_algorithms_enabled()
    t0 = time.perf_counter()
    with quiet_lightning_info(), warnings.catch_warnings():
        warnings.filterwarnings("ignore", ".*does not have many workers.*")
        warnings.filterwarnings("ignore", ".*smaller than the logging interval.*")
        warnings.filterwarnings("ignore", ".*`isinstance.*treespec.*")
        # data-parallel: every process validates on the whole block (no distributed
        # sampler), so the metrics need no sync across processes
        warnings.filterwarnings("ignore", ".*sync_dist=True.*")
        L.seed_everything(seed, workers=True, verbose=False)
        module = FrictionLightningModule(spec=spec, lr=opt.lr, momentum=opt.momentum,
                                         iterations_per_step=k, dtype=opt.dtype, seed=seed,
                                         log_figures=cfg.logging.log_figures and run_dir
                                         is not None, gradient=opt.gradient)
        callbacks: list[Any] = [rule]
        logger: Any = False
        ckpt = None
        if run_dir is not None:
            from lightning.pytorch.callbacks import ModelCheckpoint
            from lightning.pytorch.loggers import TensorBoardLogger

            run_dir.mkdir(parents=True, exist_ok=True)
            logger = TensorBoardLogger(save_dir=str(run_dir), name="tensorboard")
            ckpt = ModelCheckpoint(dirpath=str(run_dir / "checkpoints"),
                                   filename="best-iter{iteration:.0f}",
                                   monitor="val/total_output_error", mode="min", save_top_k=1,
                                   save_last=False, auto_insert_metric_name=False)
            callbacks.append(ckpt)
        show = sys.stderr.isatty() if cfg.logging.progress_bar is None \
            else bool(cfg.logging.progress_bar)
        if show:
            callbacks.append(_progress_bar_class()(refresh_rate=1))
        trainer = L.Trainer(accelerator="cpu", devices=cfg.compute.devices,
                            strategy=cfg.compute.strategy,
                            max_epochs=math.ceil(cfg.iterations / (k * dm.steps_per_epoch)),
                            logger=logger, callbacks=callbacks, deterministic=True,
                            enable_checkpointing=ckpt is not None,
                            enable_progress_bar=show, enable_model_summary=False,
                            num_sanity_val_steps=0, log_every_n_steps=1,
                            use_distributed_sampler=False,
                            default_root_dir=None if run_dir is None else str(run_dir))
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
            if run_dir is not None:
                # the final state (ModelCheckpoint keeps the best one by validation error)
                trainer.save_checkpoint(run_dir / "checkpoints" / "last.ckpt",
                                        weights_only=False)
        finally:
            torch.use_deterministic_algorithms(det_before)
            with contextlib.suppress(ValueError, TypeError):   # Lightning ignores SIGINT
                signal.signal(signal.SIGINT, sigint)           # after an interrupt
    tb_dir = Path(logger.log_dir) if logger and trainer.is_global_zero else None
    best = ckpt.best_model_path if ckpt is not None else ""
    return Fit(net=module.net, dm=dm, reason=rule.reason or "interrupted",
               iterations=int(rule.iterations), history=list(rule.history),
               val_history=list(module.val_history), fit_time_s=time.perf_counter() - t0,
               tb_dir=tb_dir, ckpt_path=Path(best) if best else None,
               world_size=int(trainer.world_size), is_global_zero=trainer.is_global_zero,
               extra={"figure_rgba": module.figure_rgba} if module.figure_rgba is not None
               else {})


def _fit_direct(dm: Any, cfg: TrainConfig, spec: NetSpec, *, seed: int) -> Fit:
    """L-BFGS or Levenberg–Marquardt, full batch, float64, in this process."""
    import torch

    from ._model import FrictionNet
    from ._optimizers import train_lbfgs, train_lm

    dm.setup("fit")
    xa, y = dm._train
    torch.manual_seed(seed)
    net = FrictionNet(dm.normaliser, spec=spec, dtype=torch.float64)
    t0 = time.perf_counter()
    if cfg.optimizer.name == "lm":
        fit = train_lm(net, xa, y, max_iterations=cfg.iterations,
                       method=cfg.optimizer.lm_method)
    else:
        fit = train_lbfgs(net, xa, y, max_iterations=cfg.iterations,
                          target_error=cfg.stopping.target_error)
    dt = time.perf_counter() - t0
    return Fit(net=net, dm=dm, reason=fit.reason, iterations=fit.iterations,
               history=fit.history, val_history=[], fit_time_s=dt,
               extra={"evaluations": fit.evaluations, "message": fit.message})


@dataclass
class Run:
    """Every restart of one fit and the one chosen.

    Attributes
    ----------
    fits : list of Fit
        One per restart (seeds ``cfg.seed + k``).
    best_k : int
        Index of the chosen restart.
    scores : list of float
        RMS friction error [N] of each restart on its inner block (empty with one restart).
    estimators : list
        The NumPy estimator of each restart (no metadata).
    """

    fits: list[Fit]
    best_k: int
    scores: list[float]
    estimators: list[Any]

    @property
    def best(self) -> Fit:
        """The chosen restart."""
        return self.fits[self.best_k]


def datamodule(rows: pd.DataFrame, spec: NetSpec, cfg: TrainConfig, *,
               monitor: pd.DataFrame | None) -> Any:
    """The data module of one restart: with several restarts the rows minus their inner
    validation rows (`frictionnet.selection.inner_split`: blocks spread across the rows, which
    it validates on), else all the rows validated on ``monitor`` (or on themselves without
    one).
    """
    from ._lightning import FrictionDataModule

    k = max(1, min(int(cfg.compute.iterations_per_step), int(cfg.iterations)))
    steps_per_epoch = max(1, math.ceil(min(cfg.logging.validate_every_iterations,
                                           cfg.iterations) / k))
    dtype = cfg.optimizer.dtype if cfg.optimizer.name == "sgd" else "float64"
    common = dict(spec=spec, batch_size=cfg.optimizer.batch_size,
                  steps_per_epoch=steps_per_epoch, output_margin=cfg.output_margin,
                  dtype=dtype)
    if cfg.validation.restarts > 1:
        from ..selection import inner_split

        fit, val = inner_split(len(rows), cfg.validation.inner_fraction,
                               inputs=rows[list(spec.inputs)])
        return FrictionDataModule(rows.iloc[fit].reset_index(drop=True),
                                  validation=rows.iloc[val].reset_index(drop=True), **common)
    return FrictionDataModule(rows, validation=rows if monitor is None else monitor, **common)


def check_rows(rows: pd.DataFrame, spec: NetSpec, cfg: TrainConfig, *,
               monitor: pd.DataFrame | None) -> None:
    """Refuse what `fit_rows` would refuse, before anything is written."""
    from ._lightning import FrictionLightningModule

    datamodule(rows, spec, cfg, monitor=monitor)
    if cfg.optimizer.name == "sgd":
        k = max(1, min(int(cfg.compute.iterations_per_step), int(cfg.iterations)))
        FrictionLightningModule(spec=spec, lr=cfg.optimizer.lr, momentum=cfg.optimizer.momentum,
                                iterations_per_step=k, dtype=cfg.optimizer.dtype,
                                seed=cfg.seed, log_figures=False,
                                gradient=cfg.optimizer.gradient)        # validates


def fit_rows(rows: pd.DataFrame, spec: NetSpec, cfg: TrainConfig, *,
             monitor: pd.DataFrame | None = None, run_dir: Path | None = None) -> Run:
    """Train ``cfg.validation.restarts`` networks of ``spec`` on ``rows`` (columns of the
    spec's inputs and ``friction`` [N]) and choose one.

    With one restart the network is trained on every row (SGD validates on ``monitor``);
    with several, each is trained on the rows minus their inner validation rows
    (``inner_fraction`` of them in blocks spread across the rows,
    `frictionnet.selection.inner_split`) and the lowest RMS friction error on those
    (`frictionnet.selection.score_prediction`) wins. TensorBoard logs and checkpoints go to
    ``run_dir`` (``restart-K/`` with several restarts); nothing is written without it.
    """
    from ..selection import score_prediction

    check_rows(rows, spec, cfg, monitor=monitor)
    n = cfg.validation.restarts
    fits = []
    t0 = last = 0.0
    for r in range(n):
        now = _clock()
        if r == 0:
            t0 = now
        if n > 1 and (r == 0 or now - last >= 5.0 or r == n - 1):
            eta = "" if r == 0 else f", about {human_seconds((now - t0) / r * (n - r))} left"
            _log.info("restart %d/%d (seed %d)%s", r + 1, n, cfg.seed + r, eta)
            last = now
        dm = datamodule(rows, spec, cfg, monitor=monitor)
        if cfg.optimizer.name == "sgd":
            sub = None if run_dir is None else (run_dir / f"restart-{r}" if n > 1 else run_dir)
            fits.append(_fit_sgd(dm, cfg, spec, seed=cfg.seed + r, run_dir=sub))
        else:
            fits.append(_fit_direct(dm, cfg, spec, seed=cfg.seed + r))
    estimators = [f.net.to_estimator() for f in fits]
    for r, f in enumerate(fits):
        _log.debug("restart %d (seed %d): %s after %d iterations in %.2f s, total output "
                   "error %.4g", r + 1, cfg.seed + r, f.reason, f.iterations, f.fit_time_s,
                   f.history[-1] if f.history else math.nan)
        if _trace.isEnabledFor(logging.DEBUG):
            step = max(1, len(f.history) // 20)
            for i in range(0, len(f.history), step):
                _trace.debug("restart %d iteration %d: total output error %.6g", r + 1,
                             i + 1, f.history[i])
            for it, err in f.val_history:
                _trace.debug("restart %d iteration %d: validation error %.6g", r + 1, it, err)
    scores: list[float] = []
    if n > 1:
        inputs = list(spec.inputs)
        for f, est in zip(fits, estimators, strict=True):
            val, fitted = f.dm.val_frame, f.dm.train_frame
            s = score_prediction(val["friction"].to_numpy(float), est.estimate_array(val),
                                 train_inputs=fitted[inputs], test_inputs=val[inputs])
            scores.append(s["rms_friction_N"] if math.isfinite(s["rms_friction_N"])
                          else math.inf)
    best_k = int(np.argmin(scores)) if scores else 0
    if scores:
        _log.debug("inner-block RMS friction error of the restarts [N]: %s; kept restart %d",
                   ", ".join(f"{s:.4g}" for s in scores), best_k + 1)
    return Run(fits=fits, best_k=best_k, scores=scores, estimators=estimators)


def estimator_metadata(run: Run, spec: NetSpec, cfg: TrainConfig) -> dict[str, Any]:
    """What every trained network's metadata records (the fit, not the data it came from)."""
    best = run.best
    net, dm = best.net, best.dm
    nz = dm.normaliser
    dtype = cfg.optimizer.dtype if cfg.optimizer.name == "sgd" else "float64"
    meta: dict[str, Any] = {
        "format": WEIGHTS_FORMAT,
        "software_version": __version__,
        "spec": spec.to_dict(),
        "optimizer": cfg.optimizer.name,
        "n_train_patterns": int(len(dm.train_frame)),
        "stop_reason": best.reason,
        "iterations": int(best.iterations),
        "target_error": float(cfg.stopping.target_error),
        "max_iterations": int(cfg.iterations),
        "final_train_error": total_output_error(net, dm, dm.train_frame),
        "train_time_s": float(sum(f.fit_time_s for f in run.fits)),
        "seed": int(cfg.seed + run.best_k),
        "lr": float(cfg.optimizer.lr),
        "momentum": float(cfg.optimizer.momentum),
        "batch_size": "full" if cfg.optimizer.batch_size is None
        else int(cfg.optimizer.batch_size),
        "dtype": dtype,
        "devices": int(cfg.compute.devices),
        "world_size": int(best.world_size),
        "strategy": str(cfg.compute.strategy),
        "gradient": ("closed_form" if cfg.optimizer.gradient != "autograd" and
                     len(spec.hidden) == 1 and spec.activation == "tanh" else "autograd")
        if cfg.optimizer.name != "lm" else "jacobian",
        "normalisation": {"inputs": "mid-range offset, half-range scale (training block)",
                          "output": f"mid-range offset, {cfg.output_margin} × half-range "
                                    "scale",
                          "input_offset": list(nz.input_offset),
                          "input_scale": list(nz.input_scale),
                          "output_offset": nz.output_offset, "output_scale": nz.output_scale},
        "config": cfg.to_dict(),
    }
    info = {k: v for k, v in best.extra.items() if k != "figure_rgba"}
    if info:
        meta["optimizer_info"] = info
    if len(run.fits) > 1:
        meta["selected_restart"] = run.best_k
        meta["selection"] = (
            f"lowest RMS friction error [N] on the inner validation rows "
            f"({cfg.validation.inner_fraction:.0%} of the training rows in blocks spread "
            "across them); the held-out block took no part")
    return meta


def require_columns(frame: pd.DataFrame, spec: NetSpec, source: str) -> None:
    """The spec's inputs and ``friction`` must be columns of ``frame``."""
    for col in (*spec.inputs, "friction"):
        if col not in frame.columns:
            extra = "" if col == "friction" else \
                f" (needed by the network's inputs {','.join(spec.inputs)})"
            raise InputError(f"{source}: missing column '{col}'{extra}")
