"""The selection protocol: inner validation blocks, restarts chosen on them, each family's
final model, and the choice of the model (docs/SPEC.md §7).

Everything that is chosen — a network's seed, the model itself — is chosen on an inner block
of the training part (its last ``inner_fraction``, or each of K blocked folds in turn); the
held-out block and any ``validate`` data never take part, so their scores stay unbiased.
"""

from __future__ import annotations

import contextlib
import logging
import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from ..estimators import root_mean_square
from ._families import ModelFamily
from ._splits import blocked_folds, holdout_split

__all__ = ["inner_splits", "fit_family", "select", "SELECTION_RULE"]

#: How `select` chooses (recorded in the results).
SELECTION_RULE = "lowest RMS friction error on the inner validation block"

Split = tuple[pd.DataFrame, pd.DataFrame]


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


def inner_splits(train: pd.DataFrame, inner_fraction: float, folds: int | None
                 ) -> list[Split]:
    """(fit rows, inner validation rows) of the training part: its last ``inner_fraction``,
    or with ``folds=K`` each of K contiguous blocks in turn.
    """
    if folds is None:
        fit, val = holdout_split(train, fraction=inner_fraction)
        return [(fit.reset_index(drop=True), val.reset_index(drop=True))]
    return [(train.iloc[tr].reset_index(drop=True), train.iloc[va].reset_index(drop=True))
            for tr, va in blocked_folds(len(train), folds)]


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
               inner_fraction: float, folds: int | None, seed: int,
               metadata: Mapping[str, Any]) -> tuple[Any, float, pd.DataFrame, dict[str, Any]]:
    """One family through the protocol: (final model, selection score [N], the rows it was
    fitted on, details).

    A baseline (nothing to choose) is scored on every inner split and refitted on the whole
    training part. A network's restarts are each trained on the fit rows of the inner split
    and the best on its inner block is kept (with folds the family is scored over the folds,
    and the final network is still the one chosen on the last-``inner_fraction`` block): the
    block decided its seed, so it does not also train it.
    """
    if fam.kind == "baseline":
        fold_scores = []
        for fit, val in splits:
            model = _fit_baseline(fam, fit, metadata)
            fold_scores.append(root_mean_square(val["friction"].to_numpy(float)
                                                - predict(model, val)))
        final = _fit_baseline(fam, train, metadata)
        details = {k: v for k, v in final.to_dict().items()
                   if k not in ("format", "format_version", "description", "software_version",
                                "inputs", "warnings")}
        if folds is not None:
            details["fold_rms_friction_N"] = fold_scores
        return final, float(np.mean(fold_scores)), train, details
    fold_scores = []
    chosen: _Candidate | None = None
    seeds_scores: list[float] = []
    for fit, val in splits:
        best, scores = _best_network(fam, fit, val, seed=seed)
        fold_scores.append(best.score)
        if folds is None:
            chosen, seeds_scores = best, scores
    inner_fit, inner_val = (splits[0] if folds is None
                            else inner_splits(train, inner_fraction, None)[0])
    if chosen is None:  # K-fold scored the family; the final model uses the inner block
        chosen, seeds_scores = _best_network(fam, inner_fit, inner_val, seed=seed)
    details: dict[str, Any] = {
        "spec": fam.spec.to_dict() if fam.spec is not None else None,
        "optimizer": fam.optimizer, "max_iterations": fam.max_iterations,
        "seeds": [seed + k for k in range(fam.restarts)],
        "seed_inner_rms_friction_N": seeds_scores, "selected_seed": chosen.seed,
    }
    if folds is not None:
        details["fold_rms_friction_N"] = fold_scores
    return chosen.estimator, float(np.mean(fold_scores)), inner_fit, details


def select(selection_scores: Mapping[str, float], order: Sequence[str]) -> str | None:
    """The model with the lowest finite selection score (ties: the first in ``order``)."""
    finite = [n for n in order if math.isfinite(selection_scores[n])]
    return min(finite, key=lambda n: selection_scores[n]) if finite else None
