"""`train_network`: from patterns (a frame or a file) and a `TrainConfig` to ``weights.npz``.

One training run: the patterns are split in time (`frictionnet.selection.holdout_split`, the last
``validation_fraction`` held out and never used to choose anything when ``restarts > 1``),
the network of ``config.spec`` is fitted with the chosen optimizer — ``"sgd"`` (the paper's
SGD + momentum with its stopping rule, through the Lightning Trainer), ``"lbfgs"``
(torch.optim.LBFGS, full batch) or ``"lm"`` (Levenberg–Marquardt, scipy) — and scored on
the held-out block with honest metrics: RMS friction error [N], the relative error
‖F − F̂‖/‖F‖ on the friction target, the RMS error against ``true_friction`` where the
patterns carry it, and the fraction of held-out samples whose inputs fall outside the
training range (a warning above 5 %: the model extrapolates there).
"""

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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .._io import human_seconds, shown_path, staged_folder, write_json
from .._version import __version__
from ..errors import InputError, ParameterError
from ..estimators import WEIGHTS_FORMAT, NetSpec

__all__ = ["TrainConfig", "TrainResult", "train_network", "OPTIMIZERS", "DEFAULT_ITERATIONS"]

#: Optimizers `TrainConfig.optimizer` accepts.
OPTIMIZERS = ("sgd", "lbfgs", "lm")
_log = logging.getLogger(__name__)
_clock = time.monotonic         # of the restart progress messages
#: Iteration limit of each optimizer when `TrainConfig.max_iterations` is None.
DEFAULT_ITERATIONS = {"sgd": 10000, "lbfgs": 500, "lm": 150}


@dataclass(frozen=True)
class TrainConfig:
    """Everything that defines a training run (paper values as defaults).

    Parameters
    ----------
    spec : NetSpec
        The network (default the paper's 2-4-1 on force [N], velocity [m/s], Eq. 12).
    optimizer : {"sgd", "lbfgs", "lm"}
        ``"sgd"``: the paper's backpropagation with momentum, full batch, stopping rule
        (Lightning path); ``"lbfgs"``: torch.optim.LBFGS, full batch, float64; ``"lm"``:
        Levenberg–Marquardt (scipy.optimize.least_squares) with the residual Jacobian from
        torch, float64.
    max_iterations : int or None
        Iteration limit: SGD passes over the patterns, L-BFGS iterations, LM function
        evaluations. None (default) = the optimizer's own default (`DEFAULT_ITERATIONS`:
        SGD 10000, the paper's; L-BFGS 500; LM 150, where a 2-4-1 net has converged to the
        accuracy of the friction target).
    target_error : float
        Target total output error Σ|err|/N on the normalised output (paper 0.01); SGD and
        L-BFGS stop below it.
    lr, momentum : float
        SGD learning rate and momentum (gradient of the MSE on the normalised output). The
        paper does not give its values; 0.5 and 0.9 train the default simulated log in a few
        hundred full-batch iterations.
    batch_size : int or None
        SGD only: None = full batch (the paper's iteration); otherwise mini-batches per pass.
    seed : int
        Seed of the weight initialisation (and mini-batch shuffling); restart k uses seed + k.
    validation_fraction : float
        Held-out fraction, the last block in time.
    restarts : int
        Independent trainings from seeds ``seed, seed + 1, …``. With more than one, each is
        trained on the training part minus its last ``inner_validation_fraction`` block and
        the one with the lowest RMS friction error on that inner block is kept: the held-out
        block never takes part in the choice, so its score stays unbiased.
    inner_validation_fraction : float
        Size of the inner validation block, as a fraction of the training part.
    gradient : {"auto", "closed_form", "autograd"}
        SGD/L-BFGS gradient path; ``"auto"`` = closed form for one-hidden-layer tanh nets.
    lm_method : {"lm", "trf"}
        ``scipy.optimize.least_squares`` method for ``optimizer="lm"``.
    devices, strategy : int, str
        SGD only: CPU processes and Lightning strategy (``"auto"`` or ``"ddp"``, gloo).
    iterations_per_step : int
        SGD paper iterations inside one Lightning step (see `frictionnet.network._lightning`).
    validate_every_iterations : int
        SGD validation (TensorBoard, checkpoint) interval in iterations.
    threads : int or None
        torch intra-op threads during training; None leaves torch's setting. 1 is the
        default: on 8000 patterns a second thread gained nothing on the 2-core test machine.
    dtype : {"float32", "float64"}
        SGD training precision; exported weights are float64 either way (L-BFGS and LM always
        run in float64).
    output_margin : float
        Output-scale head-room over the training friction half-range (`Normaliser.fit`).
    progress_bar : bool or None
        Show Lightning's TQDM progress bar on stderr (SGD); None (default): only when stderr
        is a terminal.
    write_outputs : bool
        Write weights, plots and summary (False: TensorBoard/checkpoints only).
    log_figures : bool
        Log the estimated-vs-computed friction figure to TensorBoard (SGD).
    """

    spec: NetSpec = field(default_factory=NetSpec)
    optimizer: str = "sgd"
    max_iterations: int | None = None
    target_error: float = 0.01
    lr: float = 0.5
    momentum: float = 0.9
    batch_size: int | None = None
    seed: int = 0
    validation_fraction: float = 0.2
    restarts: int = 1
    inner_validation_fraction: float = 0.2
    gradient: str = "auto"
    lm_method: str = "lm"
    devices: int = 1
    strategy: str = "auto"
    iterations_per_step: int = 100
    validate_every_iterations: int = 1000
    threads: int | None = 1
    dtype: str = "float32"
    output_margin: float = 1.25
    progress_bar: bool | None = None
    write_outputs: bool = True
    log_figures: bool = True

    def __post_init__(self) -> None:
        def bad(name: str, text: str) -> None:
            raise ParameterError(name, text)

        if not isinstance(self.spec, NetSpec):
            bad("spec", f"expected a NetSpec, got {type(self.spec).__name__}")
        if self.optimizer not in OPTIMIZERS:
            bad("optimizer", f"expected one of {', '.join(OPTIMIZERS)}, got {self.optimizer!r}")
        if self.max_iterations is not None and (isinstance(self.max_iterations, bool)
                                                or int(self.max_iterations) < 1):
            bad("max_iterations", f"must be ≥ 1, got {self.max_iterations}")
        if not (isinstance(self.target_error, int | float) and self.target_error >= 0
                and math.isfinite(self.target_error)):
            bad("target_error", f"must be a finite number ≥ 0, got {self.target_error}")
        if not (isinstance(self.lr, int | float) and math.isfinite(self.lr) and self.lr > 0):
            bad("lr", f"must be a finite number > 0, got {self.lr}")
        if not 0.0 <= self.momentum < 1.0:
            bad("momentum", f"must be in [0, 1), got {self.momentum}")
        if self.batch_size is not None and int(self.batch_size) < 1:
            bad("batch_size", f"must be ≥ 1 or None, got {self.batch_size}")
        if not 0.0 < self.validation_fraction < 1.0:
            bad("validation_fraction", f"must be in (0, 1), got {self.validation_fraction}")
        if int(self.restarts) < 1:
            bad("restarts", f"must be ≥ 1, got {self.restarts}")
        if not 0.0 < self.inner_validation_fraction < 1.0:
            bad("inner_validation_fraction",
                f"must be in (0, 1), got {self.inner_validation_fraction}")
        if self.gradient not in ("auto", "closed_form", "autograd"):
            bad("gradient", f"expected auto, closed_form or autograd, got {self.gradient!r}")
        if self.lm_method not in ("lm", "trf"):
            bad("lm_method", f"expected lm or trf, got {self.lm_method!r}")
        if int(self.devices) < 1:
            bad("devices", f"must be ≥ 1, got {self.devices}")
        if "spawn" in str(self.strategy):
            # spawned workers do not hand the stopping rule's state back to this process
            bad("strategy", f"{self.strategy!r} is not supported; use 'ddp' "
                            "(one process per device, gloo on CPU)")
        if self.optimizer != "sgd" and (int(self.devices) > 1 or self.batch_size is not None):
            bad("optimizer", f"{self.optimizer} trains full batch in one process "
                             "(devices and batch_size are SGD options)")
        if int(self.iterations_per_step) < 1:
            bad("iterations_per_step", f"must be ≥ 1, got {self.iterations_per_step}")
        if int(self.validate_every_iterations) < 1:
            bad("validate_every_iterations", "must be ≥ 1")
        if self.dtype not in ("float32", "float64"):
            bad("dtype", f"expected 'float32' or 'float64', got {self.dtype!r}")
        if not self.output_margin >= 1.0:
            bad("output_margin", f"must be ≥ 1, got {self.output_margin}")

    @property
    def iterations(self) -> int:
        """The effective iteration limit (``max_iterations`` or the optimizer's default)."""
        if self.max_iterations is not None:
            return int(self.max_iterations)
        return DEFAULT_ITERATIONS[self.optimizer]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description (the spec as its own dict)."""
        d = dataclasses.asdict(self)
        d["spec"] = self.spec.to_dict()
        d["max_iterations"] = self.iterations
        return d


@dataclass(frozen=True)
class TrainResult:
    """What `train_network` produced.

    Attributes
    ----------
    estimator : NetworkEstimator
        The trained network (float64 weights) with its metadata.
    stop_reason : str
        ``"target_error"`` or ``"max_iterations"`` (SGD's paper rule), or ``"converged"``
        (L-BFGS / LM tolerances).
    iterations : int
        Iterations done (SGD: passes over all training patterns).
    final_train_error : float
        Total output error Σ|err|/N (normalised) of the final weights on the training block.
    final_validation_error : float
        The same on the held-out time block.
    validation_rms_N : float
        RMS error [N] against the friction target FAc on the held-out block.
    validation_rms_true_N : float or None
        RMS error [N] against ``true_friction`` on the held-out block, if the patterns have it.
    run_dir, weights_path, tensorboard_dir, checkpoint_path, curve_png, friction_png : Path
        Outputs; ``checkpoint_path`` is the best checkpoint by the validation error seen
        during training (SGD; ``checkpoints/last.ckpt`` holds the final state). Paths are
        None when not written (``write_outputs=False``, L-BFGS/LM for TensorBoard and
        checkpoints, or a DDP process other than rank 0).
    holdout : dict
        Honest held-out metrics: ``rms_friction_N``, ``relative_error``,
        ``extrapolation_fraction`` and, with ``true_friction``, ``rms_true_friction_N``.
    warnings : tuple of str
        Data and extrapolation warnings.
    train_time_s : float
        Wall time of the fit(s) alone [s] (no data preparation or outputs).
    config : TrainConfig
        The configuration of the run.
    """

    estimator: Any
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
    holdout: dict[str, Any] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    train_time_s: float = 0.0
    config: TrainConfig | None = None


@contextlib.contextmanager
def _quiet_lightning_info() -> Iterator[None]:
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



def _errors(net: Any, dm: Any, frame: pd.DataFrame) -> tuple[float, float, float | None]:
    """(Σ|err|/N normalised, RMS [N] vs target, RMS [N] vs true_friction) of ``frame``."""
    import torch

    xa, y = dm.normalise(frame)
    with torch.no_grad():
        o = net.normalised_forward(xa[:-1].T.to(net.weights.dtype)).double().numpy()
    yn = y.double().numpy()
    scale = float(net.output_scale)
    est = float(net.output_offset) + scale * o
    rms_true = None
    if "true_friction" in frame.columns:
        rms_true = float(np.sqrt(np.mean((est - frame["true_friction"].to_numpy(float)) ** 2)))
    return (float(np.mean(np.abs(o - yn))), float(np.sqrt(np.mean((o - yn) ** 2))) * scale,
            rms_true)


def _holdout_scores(estimator: Any, train_frame: pd.DataFrame, test_frame: pd.DataFrame
                    ) -> tuple[dict[str, float], np.ndarray]:
    """`frictionnet.selection.score_prediction` of a trained network on a test block, and its
    estimate there [N] (the exported float64 estimator's numbers).
    """
    from ..selection import score_prediction

    inputs = list(estimator.inputs)
    est = np.asarray(estimator.estimate_array(test_frame), dtype=float)
    true = test_frame["true_friction"].to_numpy(float) if "true_friction" in test_frame \
        else None
    scores = score_prediction(test_frame["friction"].to_numpy(float), est,
                              train_inputs=train_frame[inputs], test_inputs=test_frame[inputs],
                              true_friction_N=true)
    return scores, est


@dataclass
class _Fit:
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


def _fit_sgd(dm: Any, cfg: TrainConfig, *, seed: int, run_dir: Path) -> _Fit:
    """The paper's SGD + momentum through the Lightning Trainer (stopping rule, TensorBoard,
    checkpoints).
    """
    import lightning as L
    import torch
    from lightning.pytorch.callbacks import ModelCheckpoint
    from lightning.pytorch.loggers import TensorBoardLogger

    from ._lightning import FrictionLightningModule, PaperStoppingRule

    k = max(1, min(int(cfg.iterations_per_step), int(cfg.iterations)))
    rule = PaperStoppingRule(target_error=cfg.target_error, max_iterations=cfg.iterations)
    det_before = torch.are_deterministic_algorithms_enabled()
    run_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    with _quiet_lightning_info(), warnings.catch_warnings():
        warnings.filterwarnings("ignore", ".*does not have many workers.*")
        warnings.filterwarnings("ignore", ".*smaller than the logging interval.*")
        warnings.filterwarnings("ignore", ".*`isinstance.*treespec.*")
        L.seed_everything(seed, workers=True, verbose=False)
        module = FrictionLightningModule(spec=cfg.spec, lr=cfg.lr, momentum=cfg.momentum,
                                         iterations_per_step=k, dtype=cfg.dtype, seed=seed,
                                         log_figures=cfg.log_figures, gradient=cfg.gradient)
        logger = TensorBoardLogger(save_dir=str(run_dir), name="tensorboard")
        ckpt = ModelCheckpoint(dirpath=str(run_dir / "checkpoints"),
                               filename="best-iter{iteration:.0f}",
                               monitor="val/total_output_error", mode="min", save_top_k=1,
                               save_last=False, auto_insert_metric_name=False)
        callbacks: list[Any] = [rule, ckpt]
        show = sys.stderr.isatty() if cfg.progress_bar is None else bool(cfg.progress_bar)
        if show:
            callbacks.append(_progress_bar_class()(refresh_rate=1))
        trainer = L.Trainer(accelerator="cpu", devices=cfg.devices, strategy=cfg.strategy,
                            max_epochs=math.ceil(cfg.iterations / (k * dm.steps_per_epoch)),
                            logger=logger, callbacks=callbacks, deterministic=True,
                            enable_progress_bar=show, enable_model_summary=False,
                            num_sanity_val_steps=0, log_every_n_steps=1,
                            use_distributed_sampler=False, default_root_dir=str(run_dir))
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
            # the final state (ModelCheckpoint keeps the best one by validation error)
            trainer.save_checkpoint(run_dir / "checkpoints" / "last.ckpt", weights_only=False)
        finally:
            torch.use_deterministic_algorithms(det_before)
            with contextlib.suppress(ValueError, TypeError):   # Lightning ignores SIGINT
                signal.signal(signal.SIGINT, sigint)           # after an interrupt
    return _Fit(net=module.net, dm=dm, reason=rule.reason or "interrupted",
                iterations=int(rule.iterations), history=list(rule.history),
                val_history=list(module.val_history), fit_time_s=time.perf_counter() - t0,
                tb_dir=Path(logger.log_dir) if trainer.is_global_zero else None,
                ckpt_path=Path(ckpt.best_model_path) if ckpt.best_model_path else None,
                world_size=int(trainer.world_size), is_global_zero=trainer.is_global_zero,
                extra={"figure_rgba": module.figure_rgba} if module.figure_rgba is not None
                else {})


def _fit_direct(dm: Any, cfg: TrainConfig, *, seed: int) -> _Fit:
    """L-BFGS or Levenberg–Marquardt, full batch, float64, in this process."""
    import torch

    from ._model import FrictionNet
    from ._optimizers import train_lbfgs, train_lm

    dm.setup("fit")
    xa, y = dm._train
    torch.manual_seed(seed)
    net = FrictionNet(dm.normaliser, spec=cfg.spec, dtype=torch.float64)
    t0 = time.perf_counter()
    if cfg.optimizer == "lm":
        fit = train_lm(net, xa, y, max_iterations=cfg.iterations, method=cfg.lm_method)
    else:
        fit = train_lbfgs(net, xa, y, max_iterations=cfg.iterations,
                          target_error=cfg.target_error)
    dt = time.perf_counter() - t0
    return _Fit(net=net, dm=dm, reason=fit.reason, iterations=fit.iterations,
                history=fit.history, val_history=[], fit_time_s=dt,
                extra={"evaluations": fit.evaluations, "message": fit.message})


def _load(patterns: Any, patterns_metadata: dict[str, Any] | None, spec: NetSpec
          ) -> tuple[pd.DataFrame, dict[str, Any], str]:
    if isinstance(patterns, pd.DataFrame):
        frame, meta, source = patterns, dict(patterns_metadata or {}), "<DataFrame>"
    else:
        from ..data import read_patterns

        read = read_patterns(patterns, required=(*spec.inputs, "friction"))
        frame, meta = read.frame, read.metadata
        source = str(shown_path(patterns))
    for col in (*spec.inputs, "friction"):
        if col not in frame.columns:
            extra = "" if col == "friction" else \
                f" (needed by the network's inputs {','.join(spec.inputs)})"
            raise InputError(f"{source}: missing column '{col}'{extra}")
    return frame, meta, source


def train_network(patterns: pd.DataFrame | str | os.PathLike[str],
                  config: TrainConfig | None = None, *, out_dir: str | os.PathLike[str],
                  patterns_metadata: dict[str, Any] | None = None, overwrite: bool = False
                  ) -> TrainResult:
    """Train a friction network and write ``out_dir/weights.npz``.

    Parameters
    ----------
    patterns : DataFrame or path
        Training patterns (columns of ``config.spec.inputs`` — default ``force`` [N] and
        ``velocity`` [m/s] — and ``friction`` [N], optionally ``t`` [s], ``true_friction``
        [N]) in time order, or a patterns CSV/Parquet file (its ``PATTERNS.json`` is read for
        the rig mass and area).
    config : TrainConfig, optional
        The run's settings (default `TrainConfig()`, the paper's network and rule).
    out_dir : path
        Run folder: ``weights.npz``, ``training_curve.png``, ``friction_validation.png``,
        ``train_summary.json``; with SGD also ``tensorboard/`` and ``checkpoints/``
        (``best-iterN.ckpt`` by validation error, ``last.ckpt`` final); with restarts each
        restart's TensorBoard and checkpoints live in ``out_dir/restart-K/``.
    patterns_metadata : dict, optional
        Metadata of in-memory patterns (rig mass/area are looked up in it).
    overwrite : bool
        Replace a non-empty ``out_dir``. The run is written in a stage folder beside
        ``out_dir`` and renamed into place at the end (`frictionnet._io.staged_folder`): a
        failed, interrupted (KeyboardInterrupt, exit 130 in the CLI) or killed run leaves
        ``out_dir`` as it was, and a second run on the same ``out_dir`` is refused.

    Returns
    -------
    TrainResult
    """
    cfg = TrainConfig() if config is None else config
    run_dir = Path(out_dir)
    if run_dir.exists() and not run_dir.is_dir():
        raise InputError(f"{run_dir}: --out: is a file, expected a run folder")
    with staged_folder(run_dir, overwrite=overwrite, option="out_dir",
                       inputs=(None if isinstance(patterns, pd.DataFrame) else patterns,)
                       ) as staged, _torch_threads(cfg.threads):
        res = _train_network(patterns, cfg, run_dir=staged.stage,
                             patterns_metadata=patterns_metadata, shown=staged.shown)
    return dataclasses.replace(res, **{k: staged.shown(getattr(res, k)) for k in _PATH_FIELDS})


_PATH_FIELDS = ("run_dir", "weights_path", "tensorboard_dir", "checkpoint_path", "curve_png",
                "friction_png")


def _train_network(patterns: Any, cfg: TrainConfig, *, run_dir: Path,
                   patterns_metadata: dict[str, Any] | None, shown: Any = Path) -> TrainResult:
    """`train_network` inside its (stage) folder ``run_dir``; ``shown`` maps a path in it to
    where it ends up (for the summary).
    """
    from ..data import data_warnings
    from ..selection import extrapolation_warning, holdout_split
    from ._convert import make_estimator
    from ._lightning import FrictionDataModule, FrictionLightningModule

    spec = cfg.spec
    frame, meta, source = _load(patterns, patterns_metadata, spec)
    inner = cfg.restarts > 1
    n_rows = len(frame)
    train_part, held = holdout_split(frame, fraction=cfg.validation_fraction)
    fit_frame = train_part if inner else frame
    fit_fraction = cfg.inner_validation_fraction if inner else cfg.validation_fraction
    k = max(1, min(int(cfg.iterations_per_step), int(cfg.iterations)))
    steps_per_epoch = max(1, math.ceil(min(cfg.validate_every_iterations,
                                           cfg.iterations) / k))
    dtype = cfg.dtype if cfg.optimizer == "sgd" else "float64"

    def datamodule() -> Any:
        return FrictionDataModule(fit_frame, spec=spec, validation_fraction=fit_fraction,
                                  batch_size=cfg.batch_size, steps_per_epoch=steps_per_epoch,
                                  output_margin=cfg.output_margin, dtype=dtype)

    # everything that can refuse the input is built before the run folder is created
    try:
        if len(train_part) < 8 or len(held) < 2:
            raise InputError(f"patterns: {n_rows} rows are too few to train and validate")
        datamodule()
    except InputError as exc:
        raise InputError(f"{source}: {str(exc).removeprefix('patterns: ')}") from None
    if cfg.optimizer == "sgd":
        FrictionLightningModule(spec=spec, lr=cfg.lr, momentum=cfg.momentum,
                                iterations_per_step=k, dtype=cfg.dtype, seed=cfg.seed,
                                log_figures=False, gradient=cfg.gradient)   # validates
    run_dir.mkdir(parents=True, exist_ok=True)

    fits = []
    t0 = last = 0.0
    for r in range(cfg.restarts):
        now = _clock()
        if r == 0:
            t0 = now
        if cfg.restarts > 1 and (r == 0 or now - last >= 5.0 or r == cfg.restarts - 1):
            eta = "" if r == 0 else \
                f", about {human_seconds((now - t0) / r * (cfg.restarts - r))} left"
            _log.info("restart %d/%d (seed %d)%s", r + 1, cfg.restarts, cfg.seed + r, eta)
            last = now
        sub = run_dir / f"restart-{r}" if cfg.restarts > 1 else run_dir
        if cfg.optimizer == "sgd":
            fits.append(_fit_sgd(datamodule(), cfg, seed=cfg.seed + r, run_dir=sub))
        else:
            fits.append(_fit_direct(datamodule(), cfg, seed=cfg.seed + r))
    # selection: the inner validation block, never the held-out one
    scores = [_errors(f.net, f.dm, f.dm.val_frame)[1] for f in fits]   # RMS [N], inner block
    best_k = int(np.argmin(scores))
    best = fits[best_k]
    net, dm = best.net, best.dm
    train_err, _, _ = _errors(net, dm, dm.train_frame)
    val_err, val_rms, val_rms_true = _errors(net, dm, held)
    holdout, est_held = _holdout_scores(net.to_estimator(), dm.train_frame, held)
    warns = data_warnings(dm.train_frame)
    ext = extrapolation_warning(holdout["extrapolation_fraction"])
    if ext:
        warns.append(ext)
    for w in warns:
        _log.warning("%s: %s", source, w)
    mass = _find_key(meta, ("mass_kg", "mass"))
    area = _find_key(meta, ("area_m2", "area"))
    nz = dm.normaliser
    fit_time = float(sum(f.fit_time_s for f in fits))
    metadata: dict[str, Any] = {
        "format": WEIGHTS_FORMAT,
        "software_version": __version__,
        "training_data": source,
        "spec": spec.to_dict(),
        "optimizer": cfg.optimizer,
        "n_train_patterns": int(len(dm.train_frame)),
        "n_validation_patterns": int(len(held)),
        "validation": f"last {cfg.validation_fraction:.0%} of the patterns in time",
        "stop_reason": best.reason,
        "iterations": int(best.iterations),
        "target_error": float(cfg.target_error),
        "max_iterations": int(cfg.iterations),
        "final_train_error": train_err,
        "final_validation_error": val_err,
        "validation_rms_N": val_rms,
        "validation_rms_true_N": val_rms_true,
        "holdout": holdout,
        "warnings": list(warns),
        "train_time_s": fit_time,
        "rig": {"mass_kg": mass, "area_m2": area},
        "seed": int(cfg.seed + best_k),
        "lr": float(cfg.lr),
        "momentum": float(cfg.momentum),
        "batch_size": "full" if cfg.batch_size is None else int(cfg.batch_size),
        "dtype": dtype,
        "devices": int(cfg.devices),
        "world_size": int(best.world_size),
        "strategy": str(cfg.strategy),
        "gradient": ("closed_form" if cfg.gradient != "autograd" and
                     len(spec.hidden) == 1 and spec.activation == "tanh" else "autograd")
        if cfg.optimizer != "lm" else "jacobian",
        "normalisation": {"inputs": "mid-range offset, half-range scale (training block)",
                          "output": f"mid-range offset, {cfg.output_margin} × half-range "
                                    "scale",
                          "input_offset": list(nz.input_offset),
                          "input_scale": list(nz.input_scale),
                          "output_offset": nz.output_offset, "output_scale": nz.output_scale},
        "config": cfg.to_dict(),
    }
    figure_rgba = best.extra.get("figure_rgba")
    info = {k: v for k, v in best.extra.items() if k != "figure_rgba"}
    if info:
        metadata["optimizer_info"] = info
    if cfg.restarts > 1:
        table = []
        for r, f in enumerate(fits):
            h_err, h_rms, h_true = _errors(f.net, f.dm, held)   # reported, never for choosing
            table.append({"seed": cfg.seed + r, "stop_reason": f.reason,
                          "iterations": f.iterations,
                          "final_train_error": _errors(f.net, f.dm, f.dm.train_frame)[0],
                          "selection_score": scores[r], "final_validation_error": h_err,
                          "holdout_rms_friction_N": h_rms, "validation_rms_true_N": h_true,
                          "fit_time_s": f.fit_time_s})
        metadata["restarts"] = table
        metadata["selected_restart"] = best_k
        metadata["selection"] = (
            f"lowest RMS friction error [N] on the inner validation block (last "
            f"{cfg.inner_validation_fraction:.0%} of the training part); the held-out block "
            "took no part")
    estimator = make_estimator(*net.export(metadata))
    weights_path = curve_png = friction_png = None
    if cfg.write_outputs and best.is_global_zero:
        from ._plots import curve_figure, friction_figure, save_figure, save_image

        weights_path = estimator.save(run_dir / "weights.npz")
        curve_png = save_figure(curve_figure(best.history, best.val_history, cfg.target_error),
                                run_dir / "training_curve.png")
        if (figure_rgba is not None and figure_rgba[0] == best.iterations
                and len(dm.val_frame) == len(held) and dm.val_frame.index.equals(held.index)):
            # TensorBoard's final figure shows this network on this block: reuse its pixels
            friction_png = save_image(figure_rgba[1], run_dir / "friction_validation.png")
        else:
            friction_png = save_figure(friction_figure(held, est_held),
                                       run_dir / "friction_validation.png")
        write_json(run_dir / "train_summary.json",
                   {**metadata, "weights": str(shown(weights_path)),
                    "tensorboard": str(shown(best.tb_dir)) if best.tb_dir else None,
                    "checkpoint": str(shown(best.ckpt_path)) if best.ckpt_path else None,
                    **({"restart_dirs": [str(shown(run_dir / f"restart-{r}"))
                                         for r in range(cfg.restarts)]}
                       if cfg.restarts > 1 else {})})
    return TrainResult(estimator=estimator, stop_reason=best.reason,
                       iterations=int(best.iterations), final_train_error=train_err,
                       final_validation_error=val_err, validation_rms_N=val_rms,
                       validation_rms_true_N=val_rms_true, run_dir=run_dir,
                       weights_path=weights_path, tensorboard_dir=best.tb_dir,
                       checkpoint_path=best.ckpt_path, curve_png=curve_png,
                       friction_png=friction_png, holdout=holdout, warnings=tuple(warns),
                       train_time_s=fit_time, config=cfg)
