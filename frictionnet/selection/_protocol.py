"""The selection protocol: inner validation blocks, restarts chosen on them and each
family's final model (docs/SPEC.md §7); the choice between families is in ``_policy``.

A network's seed is chosen on the inner validation rows of the training part — ``inner_fraction``
of it in blocks spread across the whole part (`inner_split`), or each of K blocked folds in
turn (`blocked_folds`); the held-out block and any ``validate`` data never take part.
"""

from __future__ import annotations

import contextlib
import logging
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from ..estimators import root_mean_square
from ._families import ModelFamily
from ._splits import INNER_BLOCKS, blocked_folds, inner_split

__all__ = ["inner_splits", "fit_family", "InnerFit"]

Split = tuple[pd.DataFrame, pd.DataFrame]


@dataclass(frozen=True)
class InnerFit:
    """What one family did on the inner splits: per split the rows its model was fitted on
    and its error F − F̂ [N] on that split's validation rows (concatenated in split order,
    the same rows for every family).
    """

    fitted: tuple[pd.DataFrame, ...]
    error: np.ndarray


@contextlib.contextmanager
def quiet(*names: str) -> Iterator[None]:
    """Silence the per-fit warnings of the fitting packages (compare collects its own)."""
    loggers = [logging.getLogger(n) for n in names]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.ERROR)
    try:
        yield
    finally:
        for lg, level in zip(loggers, levels, strict=True):
            lg.setLevel(level)


#: The inputs any model may read: `inner_split` chooses its phase on them.
MODEL_INPUTS = ("force", "velocity", "position")


def inner_splits(train: pd.DataFrame, inner_fraction: float, folds: int | None, *,
                 gap_rows: int = 0) -> list[Split]:
    """(fit rows, inner validation rows) of the training part: `inner_split` (``inner_fraction``
    of the rows in `INNER_BLOCKS` blocks spread across it, its phase chosen on the model
    inputs present), or with ``folds=K`` each of K `blocked_folds` in turn
    (K · `INNER_BLOCKS` blocks, fold i validating on every K-th); ``gap_rows`` are left out
    of the fit beside each validation block.
    """
    if folds is None:
        cols = [c for c in MODEL_INPUTS if c in train.columns]
        idx = [inner_split(len(train), inner_fraction, gap_rows=gap_rows,
                           inputs=train[cols] if cols else None)]
    else:
        idx = blocked_folds(len(train), folds, blocks_per_fold=INNER_BLOCKS, gap_rows=gap_rows)
    return [(train.iloc[fit].reset_index(drop=True), train.iloc[val].reset_index(drop=True))
            for fit, val in idx]


def predict(estimator: Any, frame: pd.DataFrame) -> np.ndarray:
    """The friction estimate [N] of a fitted model on the rows of ``frame``."""
    return np.asarray(estimator.estimate_array(frame), dtype=float)


def _as_patterns(frame: pd.DataFrame, metadata: Mapping[str, Any]) -> Any:
    from ..data import Patterns

    return Patterns(frame=frame.reset_index(drop=True), metadata=dict(metadata))


def _fit_baseline(fam: ModelFamily, frame: pd.DataFrame, metadata: Mapping[str, Any]) -> Any:
    """A baseline fitted on ``frame`` (its metadata gives the decimation factor)."""
    model = fam.make()
    with quiet("frictionnet.estimators"):
        return model.fit(_as_patterns(frame, metadata), frame["friction"])


def _train_network(fam: ModelFamily, fit: pd.DataFrame, val: pd.DataFrame, *,
                   seed: int) -> Any:
    """Train one network (one seed) on ``fit`` in memory; ``val`` is only the block an SGD run
    evaluates as it goes. Returns the NumPy estimator.
    """
    inputs = list(fam.inputs)
    reg = fam.make(seed=seed)
    with quiet("frictionnet.network", "lightning", "lightning.pytorch", "lightning.fabric"):
        reg.fit(fit[inputs], fit["friction"], validation_data=(val[inputs], val["friction"]))
    return reg.estimator_


@dataclass
class _Candidate:
    estimator: Any
    seed: int | None
    score: float


def _best_network(fam: ModelFamily, fit: pd.DataFrame, val: pd.DataFrame, *, seed: int
                  ) -> tuple[_Candidate, list[float]]:
    """Every restart of a network family on (fit, val); the best one on ``val``."""
    cands = []
    for k in range(fam.restarts):
        est = _train_network(fam, fit, val, seed=seed + k)
        score = root_mean_square(val["friction"].to_numpy(float) - predict(est, val))
        if not math.isfinite(score):
            score = math.inf
        cands.append(_Candidate(est, seed + k, score))
    best = min(cands, key=lambda c: c.score)
    return best, [c.score for c in cands]


def fit_family(fam: ModelFamily, train: pd.DataFrame, splits: list[Split], *,
               inner_fraction: float, folds: int | None, seed: int, gap_rows: int,
               metadata: Mapping[str, Any]
               ) -> tuple[Any, float, pd.DataFrame, dict[str, Any], InnerFit]:
    """One family through the protocol: (final model, selection score [N], the rows it was
    fitted on, details, what it did on the inner splits).

    A baseline (nothing to choose) is scored on every inner split and refitted on the whole
    training part. A network's restarts are each trained on the fit rows of the inner split
    and the best on its inner validation rows is kept (with folds the family is scored over
    the folds, and the final network is still the one chosen on the default inner split):
    those rows decided its seed, so they do not also train it. The selection score is the RMS
    friction error on the inner validation rows (with folds, the mean over the folds).
    """
    fold_scores: list[float] = []
    fitted: list[pd.DataFrame] = []
    errors: list[np.ndarray] = []
    inputs = list(fam.inputs)
    if fam.kind == "baseline":
        for fit, val in splits:
            model = _fit_baseline(fam, fit, metadata)
            err = val["friction"].to_numpy(float) - predict(model, val)
            fold_scores.append(root_mean_square(err))
            fitted.append(fit[inputs])
            errors.append(err)
        final = _fit_baseline(fam, train, metadata)
        details = {k: v for k, v in final.to_dict().items()
                   if k not in ("format", "format_version", "description", "software_version",
                                "inputs", "warnings")}
        if folds is not None:
            details["fold_rms_friction_N"] = fold_scores
        return (final, float(np.mean(fold_scores)), train, details,
                InnerFit(tuple(fitted), np.concatenate(errors)))
    chosen: _Candidate | None = None
    seeds_scores: list[float] = []
    for fit, val in splits:
        best, scores = _best_network(fam, fit, val, seed=seed)
        fold_scores.append(best.score)
        fitted.append(fit[inputs])
        errors.append(val["friction"].to_numpy(float) - predict(best.estimator, val))
        if folds is None:
            chosen, seeds_scores = best, scores
    inner_fit, inner_val = (splits[0] if folds is None
                            else inner_splits(train, inner_fraction, None,
                                              gap_rows=gap_rows)[0])
    if chosen is None:  # K-fold scored the family; the final model uses the inner split
        chosen, seeds_scores = _best_network(fam, inner_fit, inner_val, seed=seed)
    details: dict[str, Any] = {
        "spec": fam.spec.to_dict() if fam.spec is not None else None,
        "optimizer": fam.optimizer, "max_iterations": fam.max_iterations,
        "seeds": [seed + k for k in range(fam.restarts)],
        "seed_inner_rms_friction_N": seeds_scores, "selected_seed": chosen.seed,
    }
    if folds is not None:
        details["fold_rms_friction_N"] = fold_scores
    return (chosen.estimator, float(np.mean(fold_scores)), inner_fit, details,
            InnerFit(tuple(fitted), np.concatenate(errors)))
