"""`train_network`: from patterns (a frame or a file) and a `TrainConfig` to a run folder with
``weights.npz``, plots, a summary and (SGD) TensorBoard logs and checkpoints.

The patterns are split in time (`frictionnet.selection.holdout_split`): the network is fitted
on the training part exactly as `NetworkRegressor.fit` fits it, and scored on the held-out
last block by `frictionnet.selection.score_prediction` (a warning above 5 % extrapolation).
"""

from __future__ import annotations

import dataclasses
import logging
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .._io import shown_path, staged_folder, write_json
from ..errors import InputError
from ..estimators import NetSpec
from ._config import TrainConfig
from ._fit import (
    check_rows,
    estimator_metadata,
    fit_rows,
    require_columns,
    torch_threads,
    total_output_error,
)

__all__ = ["TrainResult", "train_network"]

_log = logging.getLogger(__name__)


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
        The paper's total output error Σ|err|/N (normalised) on the rows trained on.
    final_validation_error : float
        The same on the held-out time block.
    holdout : dict
        `frictionnet.selection.score_prediction` on the held-out block: ``rms_friction_N``,
        ``relative_error``, ``r2``, ``extrapolation_fraction`` and, with ``true_friction``,
        ``rms_true_friction_N``.
    run_dir, weights_path, tensorboard_dir, checkpoint_path, curve_png, friction_png : Path
        Outputs; ``checkpoint_path`` is the best checkpoint by the validation error seen
        during training (SGD; ``checkpoints/last.ckpt`` holds the final state). Paths are
        None when not written (L-BFGS/LM for TensorBoard and checkpoints, or a DDP process
        other than rank 0).
    warnings : tuple of str
        Data and extrapolation warnings (and a ``validate`` prepared differently).
    train_time_s : float
        Wall time of the fit(s) alone [s] (no data preparation or outputs).
    config : TrainConfig
        The configuration of the run.
    validation : dict or None
        With ``validate``: its ``patterns`` and the same scores as ``holdout``, on every
        sample of the other patterns.
    """

    estimator: Any
    stop_reason: str
    iterations: int
    final_train_error: float
    final_validation_error: float
    holdout: dict[str, Any]
    run_dir: Path
    weights_path: Path | None
    tensorboard_dir: Path | None
    checkpoint_path: Path | None
    curve_png: Path | None
    friction_png: Path | None
    warnings: tuple[str, ...] = ()
    train_time_s: float = 0.0
    config: TrainConfig | None = None
    validation: dict[str, Any] | None = None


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


def _load(patterns: Any, patterns_metadata: dict[str, Any] | None, spec: NetSpec
          ) -> tuple[pd.DataFrame, dict[str, Any], str]:
    if isinstance(patterns, pd.DataFrame):
        frame, meta, source = patterns, dict(patterns_metadata or {}), "<DataFrame>"
    else:
        from ..data import read_patterns

        read = read_patterns(patterns, required=(*spec.inputs, "friction"))
        frame, meta = read.frame, read.metadata
        source = str(shown_path(patterns))
    require_columns(frame, spec, source)
    return frame, meta, source


def _span(frame: pd.DataFrame, column: str, unit: str) -> str:
    col = frame[column].to_numpy(float)
    return f"{column} [{col.min():.4g}, {col.max():.4g}] {unit}"


def _log_setup(source: str, frame: pd.DataFrame, train_part: pd.DataFrame,
               held: pd.DataFrame, spec: NetSpec, cfg: TrainConfig) -> None:
    """What the run trains on and how (``-v`` on the command line: DEBUG)."""
    if not _log.isEnabledFor(logging.DEBUG):
        return
    units = {"force": "N", "velocity": "m/s", "position": "m"}
    t = "t" in frame.columns
    when = (lambda f: f" (t {f['t'].iloc[0]:.4g}–{f['t'].iloc[-1]:.4g} s)") if t \
        else (lambda f: "")
    _log.debug("%s: %d patterns; training part %d rows%s, held-out last %d rows%s", source,
               len(frame), len(train_part), when(train_part), len(held), when(held))
    _log.debug("training part: %s; %s", ", ".join(_span(train_part, c, units.get(c, ""))
                                                  for c in spec.inputs),
               _span(train_part, "friction", "N"))
    opt, stop, val = cfg.optimizer, cfg.stopping, cfg.validation
    batch = "full batch" if opt.batch_size is None else f"mini-batches of {opt.batch_size}"
    _log.debug("%s; optimizer %s (lr %g, momentum %g, %s, %s); stopping at total "
               "output error %g or %d iterations; seed %d%s; %d process(es)", spec.name,
               opt.name, opt.lr, opt.momentum, batch, opt.dtype, stop.target_error,
               cfg.iterations, cfg.seed,
               f", {val.restarts} restarts chosen on an inner {val.inner_fraction:.0%} block"
               if val.restarts > 1 else "", cfg.compute.devices)


def holdout_scores(estimator: Any, train_frame: pd.DataFrame, test_frame: pd.DataFrame
                   ) -> tuple[dict[str, float], np.ndarray]:
    """`frictionnet.selection.score_prediction` of a trained network on a test block, and
    its estimate there [N].
    """
    from ..selection import score_prediction

    inputs = list(estimator.inputs)
    est = estimator.predict(test_frame)
    true = test_frame["true_friction"].to_numpy(float) if "true_friction" in test_frame \
        else None
    scores = score_prediction(test_frame["friction"].to_numpy(float), est,
                              train_inputs=train_frame[inputs], test_inputs=test_frame[inputs],
                              true_friction_N=true)
    return scores, est


def train_network(patterns: pd.DataFrame | str | os.PathLike[str],
                  config: TrainConfig | None = None, *, out_dir: str | os.PathLike[str],
                  spec: NetSpec | None = None, patterns_metadata: dict[str, Any] | None = None,
                  overwrite: bool = False,
                  validate: str | os.PathLike[str] | None = None) -> TrainResult:
    """Train a friction network on the patterns' training part and write ``out_dir``.

    Parameters
    ----------
    patterns : DataFrame or path
        Training patterns (columns of ``spec.inputs`` — default ``force`` [N] and
        ``velocity`` [m/s] — and ``friction`` [N], optionally ``t`` [s], ``true_friction``
        [N]) in time order, or a patterns CSV/Parquet file (its ``PATTERNS.json`` is read for
        the rig mass and area).
    config : TrainConfig, optional
        How to train (default `TrainConfig()`, the paper's rule). Its
        ``validation.fraction`` is the held-out last block.
    out_dir : path
        Run folder: ``weights.npz``, ``training_curve.png``, ``friction_validation.png``,
        ``train_summary.json``; with SGD also ``tensorboard/`` and ``checkpoints/``
        (``best-iterN.ckpt`` by validation error, ``last.ckpt`` final); with restarts each
        restart's TensorBoard and checkpoints live in ``out_dir/restart-K/``.
    spec : NetSpec, optional
        The network (default the paper's 2-4-1 on force and velocity, Eq. 12).
    patterns_metadata : dict, optional
        Metadata of in-memory patterns (rig mass/area are looked up in it).
    overwrite : bool
        Replace a non-empty ``out_dir``. The run is written in a stage folder beside
        ``out_dir`` and renamed into place at the end (`frictionnet._io.staged_folder`): a
        failed, interrupted (KeyboardInterrupt, exit 130 in the CLI) or killed run leaves
        ``out_dir`` as it was, and a second run on the same ``out_dir`` is refused.
    validate : path, optional
        Other patterns, scored only (every sample, `TrainResult.validation`, never used to
        choose); a warning says when they were prepared differently
        (`frictionnet.data.prepared_differently`).

    Returns
    -------
    TrainResult
    """
    cfg = TrainConfig() if config is None else config
    spec = NetSpec() if spec is None else spec
    if not isinstance(cfg, TrainConfig):
        raise InputError(f"train_network: config must be a TrainConfig, got "
                         f"{type(cfg).__name__}")
    if not isinstance(spec, NetSpec):
        raise InputError(f"train_network: spec must be a NetSpec, got {type(spec).__name__}")
    run_dir = Path(out_dir)
    if run_dir.exists() and not run_dir.is_dir():
        raise InputError(f"{run_dir}: --out: is a file, expected a run folder")
    with staged_folder(run_dir, overwrite=overwrite, option="out_dir",
                       inputs=(None if isinstance(patterns, pd.DataFrame) else patterns,)
                       ) as staged, torch_threads(cfg.compute.threads):
        res = _train_network(patterns, cfg, spec, run_dir=staged.stage,
                             patterns_metadata=patterns_metadata, shown=staged.shown,
                             validate=validate)
    return dataclasses.replace(res, **{k: staged.shown(getattr(res, k)) for k in _PATH_FIELDS})


_PATH_FIELDS = ("run_dir", "weights_path", "tensorboard_dir", "checkpoint_path", "curve_png",
                "friction_png")


def _train_network(patterns: Any, cfg: TrainConfig, spec: NetSpec, *, run_dir: Path,
                   patterns_metadata: dict[str, Any] | None, shown: Any = Path,
                   validate: Any = None) -> TrainResult:
    """`train_network` inside its (stage) folder ``run_dir``; ``shown`` maps a path in it to
    where it ends up (for the summary).
    """
    from ..data import data_warnings
    from ..estimators import domain_of
    from ..selection import extrapolation_warning, holdout_split
    from ._convert import make_estimator

    frame, meta, source = _load(patterns, patterns_metadata, spec)
    other = _load(validate, None, spec)[0] if validate is not None else None
    train_part, held = holdout_split(frame, fraction=cfg.validation.fraction)
    # everything that can refuse the input is checked before anything is written
    try:
        if len(train_part) < 8 or len(held) < 2:
            raise InputError(f"patterns: {len(frame)} rows are too few to train and validate")
        check_rows(train_part, spec, cfg, monitor=held)
    except InputError as exc:
        raise InputError(f"{source}: {str(exc).removeprefix('patterns: ')}") from None
    _log_setup(source, frame, train_part, held, spec, cfg)
    run = fit_rows(train_part, spec, cfg, monitor=held, run_dir=run_dir)
    best = run.best
    net, dm = best.net, best.dm
    holdout, est_held = holdout_scores(run.estimators[run.best_k], dm.train_frame, held)
    warns = data_warnings(dm.train_frame)
    ext = extrapolation_warning(holdout)
    if ext:
        warns.append(ext)
    validation = None
    if other is not None:
        from ..data import prepared_differently

        validation, _ = holdout_scores(run.estimators[run.best_k], dm.train_frame, other)
        validation = {"patterns": str(shown_path(validate)), **validation}
        for text in (extrapolation_warning(validation["extrapolation_fraction"],
                                           what="validation"),
                     prepared_differently(meta if isinstance(patterns, pd.DataFrame)
                                          else patterns, validate,
                                          names=(source, str(shown_path(validate))))):
            if text:
                warns.append(text)
    for w in warns:
        _log.warning("%s: %s", source, w)
    metadata: dict[str, Any] = {
        **estimator_metadata(run, spec, cfg),
        "training_data": source,
        "n_validation_patterns": int(len(held)),
        "validation": f"last {cfg.validation.fraction:.0%} of the patterns in time",
        "final_validation_error": total_output_error(net, dm, held),
        "holdout": holdout,
        **({"validate": validation} if validation is not None else {}),
        "warnings": list(warns),
        "rig": {"mass_kg": _find_key(meta, ("mass_kg", "mass")),
                "area_m2": _find_key(meta, ("area_m2", "area"))},
        "training_domain": domain_of(dm.train_frame, {
            **meta, "mass_kg": _find_key(meta, ("mass_kg", "mass")),
            "area_m2": _find_key(meta, ("area_m2", "area"))}),
    }
    if len(run.fits) > 1:
        table = []
        for r, f in enumerate(run.fits):
            h, _ = holdout_scores(run.estimators[r], f.dm.train_frame, held)  # never chooses
            table.append({"seed": cfg.seed + r, "stop_reason": f.reason,
                          "iterations": f.iterations,
                          "final_train_error": total_output_error(f.net, f.dm,
                                                                  f.dm.train_frame),
                          "selection_score": run.scores[r],
                          "final_validation_error": total_output_error(f.net, f.dm, held),
                          "holdout_rms_friction_N": h["rms_friction_N"],
                          "holdout_rms_true_friction_N": h.get("rms_true_friction_N"),
                          "fit_time_s": f.fit_time_s})
        metadata["restarts"] = table
    estimator = make_estimator(*net.export(metadata))
    weights_path = curve_png = friction_png = None
    if best.is_global_zero:
        from ._plots import curve_figure, friction_figure, save_figure, save_image

        weights_path = estimator.save(run_dir / "weights.npz")
        curve_png = save_figure(curve_figure(best.history, best.val_history,
                                             cfg.stopping.target_error),
                                run_dir / "training_curve.png")
        figure_rgba = best.extra.get("figure_rgba")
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
                                         for r in range(len(run.fits))]}
                       if len(run.fits) > 1 else {})})
    return TrainResult(estimator=estimator, stop_reason=best.reason,
                       iterations=int(best.iterations),
                       final_train_error=float(metadata["final_train_error"]),
                       final_validation_error=float(metadata["final_validation_error"]),
                       holdout=holdout, run_dir=run_dir, weights_path=weights_path,
                       tensorboard_dir=best.tb_dir, checkpoint_path=best.ckpt_path,
                       curve_png=curve_png, friction_png=friction_png,
                       warnings=tuple(warns), train_time_s=float(metadata["train_time_s"]),
                       config=cfg, validation=validation)
