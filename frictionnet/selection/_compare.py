"""`compare_models`: fit every friction-model family on the same patterns and score each one
where a user can trust the score — on a held-out time block it never saw (docs/SPEC.md §7).

The patterns (in file order) are split in time: the held-out block is their last
``holdout_fraction``; restarts and the model are chosen on an inner block of the rest
(`frictionnet.selection` protocol); every final model is scored by `score_prediction` on the
held-out block and on ``validate``. Warnings (returned and logged): the training part's data
warnings, extrapolation above 5 %, and baseline parameters the data do not determine.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Callable, Sequence
from typing import Any

import pandas as pd

from ..errors import InputError, ParameterError
from ._families import DEFAULT_MODELS, MODEL_FAMILIES, ModelFamily
from ._protocol import SELECTION_RULE, fit_family, inner_splits, predict, select
from ._results import ComparisonResult, ModelResult
from ._scoring import score_prediction
from ._splits import extrapolation_warning, holdout_split

__all__ = ["compare_models"]

_log = logging.getLogger(__name__)


def _scores(est: Any, frame: pd.DataFrame, fitted_on: pd.DataFrame, inputs: Sequence[str],
            mass_kg: float | None) -> dict[str, float]:
    """`score_prediction` of a fitted model on ``frame``; the inverse-model force error only
    for models that do not read the force.
    """
    cols = list(inputs)
    tau = "force" not in cols and mass_kg is not None \
        and {"force", "acceleration"} <= set(frame.columns)
    return score_prediction(
        frame["friction"].to_numpy(float), predict(est, frame),
        train_inputs=fitted_on[cols], test_inputs=frame[cols],
        true_friction_N=(frame["true_friction"].to_numpy(float)
                         if "true_friction" in frame.columns else None),
        force_N=frame["force"].to_numpy(float) if tau else None,
        acceleration_m_per_s2=frame["acceleration"].to_numpy(float) if tau else None,
        mass_kg=mass_kg if tau else None)


def _read(patterns: Any, what: str) -> tuple[pd.DataFrame, dict[str, Any], str]:
    from ..data import Patterns, read_patterns

    if isinstance(patterns, Patterns):
        return patterns.frame.reset_index(drop=True), dict(patterns.metadata), "<memory>"
    if isinstance(patterns, pd.DataFrame):
        return patterns.reset_index(drop=True), {}, "<DataFrame>"
    read = read_patterns(patterns, required=("velocity", "friction"))
    return read.frame.reset_index(drop=True), dict(read.metadata), str(patterns)


def _resolve_models(models: Sequence[str] | None, columns: set[str], source: str
                    ) -> tuple[list[ModelFamily], list[str]]:
    warns: list[str] = []
    if models is None:
        fams = []
        for name in DEFAULT_MODELS:
            fam = MODEL_FAMILIES[name]
            missing = [k for k in fam.inputs if k not in columns]
            if missing:
                warns.append(f"model {name} left out: the patterns have no "
                             f"{', '.join(missing)} column")
                continue
            fams.append(fam)
        return fams, warns
    names = list(models)
    if not names:
        raise ParameterError("models", "needs at least one model name")
    unknown = [n for n in names if n not in MODEL_FAMILIES]
    if unknown:
        raise InputError(f"--models: unknown model {unknown[0]!r} (known: "
                         f"{', '.join(MODEL_FAMILIES)})")
    seen = []
    for n in names:
        if n not in seen:
            seen.append(n)
    fams = [MODEL_FAMILIES[n] for n in seen]
    for fam in fams:
        missing = [k for k in fam.inputs if k not in columns]
        if missing:
            raise InputError(f"{source}: missing column {missing[0]!r} (needed by model "
                             f"{fam.name}, inputs {', '.join(fam.inputs)})")
    return fams, warns


def compare_models(patterns: Any, *, models: Sequence[str] | None = None,
                   validate: Any = None, holdout_fraction: float = 0.2,
                   inner_fraction: float = 0.2, folds: int | None = None, seed: int = 0,
                   restarts: int | None = None,
                   progress: Callable[[str], None] | None = None) -> ComparisonResult:
    """Fit friction-model families on the same patterns and score them honestly.

    Parameters
    ----------
    patterns : path, Patterns or DataFrame
        Time-ordered patterns (``friction`` [N] target and the models' inputs: ``force``
        [N], ``velocity`` [m/s], ``position`` [m]; ``acceleration`` [m/s²] and the
        metadata's ``mass_kg`` for the τ-based error; ``true_friction`` [N] if simulated).
    models : sequence of str, optional
        Names from `MODEL_FAMILIES`; default `DEFAULT_MODELS` (a default model whose input
        column is missing is left out, with a warning).
    validate : path, Patterns or DataFrame, optional
        Other patterns, scored only (never used to choose anything).
    holdout_fraction : float
        Held-out last block of ``patterns``, 0 < f < 1 (0.2).
    inner_fraction : float
        Inner validation block, the last part of the training part (0.2).
    folds : int, optional
        Blocked K-fold over the training part for the selection score instead (K ≥ 2).
    seed : int
        First seed of the networks' restarts (restart k uses seed + k).
    restarts : int, optional
        Seeds tried per network family instead of each family's own number.
    progress : callable, optional
        Called with one line of text before each model.

    Returns
    -------
    ComparisonResult

    Raises
    ------
    InputError
        Unreadable patterns, a missing input column, an unknown model name, too few rows.
    ParameterError
        A fraction outside (0, 1), folds < 2.
    """
    from ..data import data_warnings

    for name, val in (("holdout_fraction", holdout_fraction),
                      ("inner_fraction", inner_fraction)):
        if isinstance(val, bool) or not isinstance(val, int | float) or not 0.0 < val < 1.0:
            raise ParameterError(name, f"must be in (0, 1), got {val!r}")
    if folds is not None and (isinstance(folds, bool) or int(folds) != folds or folds < 2):
        raise ParameterError("folds", f"must be an integer ≥ 2, got {folds!r}")
    if isinstance(seed, bool) or int(seed) != seed or seed < 0:
        raise ParameterError("seed", f"must be an integer ≥ 0, got {seed!r}")
    if restarts is not None and (isinstance(restarts, bool) or int(restarts) != restarts
                                 or restarts < 1):
        raise ParameterError("restarts", f"must be an integer ≥ 1, got {restarts!r}")
    frame, meta, source = _read(patterns, "patterns")
    if "friction" not in frame.columns:
        raise InputError(f"{source}: missing column 'friction' (the friction target)")
    fams, warns = _resolve_models(models, set(frame.columns), source)
    if restarts is not None:
        fams = [dataclasses.replace(f, restarts=int(restarts)) if f.kind == "network" else f
                for f in fams]
    other = other_meta = None
    other_source = None
    if validate is not None:
        other, other_meta, other_source = _read(validate, "validate")
        for fam in fams:
            missing = [k for k in (*fam.inputs, "friction") if k not in other.columns]
            if missing:
                raise InputError(f"{other_source}: missing column {missing[0]!r} (needed by "
                                 f"model {fam.name})")
    train, held = holdout_split(frame, fraction=holdout_fraction)
    train, held = train.reset_index(drop=True), held.reset_index(drop=True)
    min_rows = 200 if folds is None else 100 * int(folds)
    if len(train) < min_rows or len(held) < 20:
        raise InputError(f"{source}: {len(frame)} rows are too few to compare models "
                         f"(need ≥ {min_rows} training and 20 held-out rows)")
    splits = inner_splits(train, inner_fraction, None if folds is None else int(folds))
    mass = meta.get("mass_kg")
    mass = float(mass) if isinstance(mass, int | float) and not isinstance(mass, bool) \
        else None
    warns += [f"training data: {w}" for w in data_warnings(train)]
    results: list[ModelResult] = []
    failed: list[dict[str, str]] = []
    for fam in fams:
        if progress:
            progress(f"compare: fitting {fam.name} ...")
        t0 = time.perf_counter()
        try:
            est, sel, fitted_on, details = fit_family(
                fam, train, splits, inner_fraction=inner_fraction,
                folds=None if folds is None else int(folds), seed=int(seed),
                metadata=meta)
        except InputError as exc:  # e.g. singular regressors on one-direction data
            reason = str(exc).removeprefix("patterns: ")
            warns.append(f"{fam.name}: not fitted ({reason})")
            failed.append({"name": fam.name, "reason": reason})
            continue
        dt = time.perf_counter() - t0
        rng = {k: (float(fitted_on[k].min()), float(fitted_on[k].max()))
               for k in fam.inputs}
        hold = _scores(est, held, fitted_on, fam.inputs, mass)
        val = None
        if other is not None:
            om = other_meta.get("mass_kg") if other_meta else None
            om = float(om) if isinstance(om, int | float) and not isinstance(om, bool) \
                else mass
            val = _scores(est, other, fitted_on, fam.inputs, om)
        mw = []
        for label, sc in (("held-out", hold), ("validation", val)):
            if sc is None:
                continue
            text = extrapolation_warning(sc["extrapolation_fraction"], what=label)
            if text:
                mw.append(f"{fam.name}: {text}")
        mw += [f"{fam.name}: {w}" for w in getattr(est, "warnings_", []) or []
               if isinstance(w, str)]
        results.append(ModelResult(
            name=fam.name, kind=fam.kind, inputs=fam.inputs, description=fam.description,
            selection_rms_N=sel, holdout=hold, validation=val, estimator=est,
            n_fit_rows=len(fitted_on), fit_seconds=dt, details=details,
            warnings=tuple(mw), fit_range=rng))
        warns += mw
    selected = select({m.name: m.selection_rms_N for m in results},
                      [m.name for m in results])
    if selected is None:
        raise InputError(f"{source}: no model could be fitted"
                         + (f" ({failed[0]['name']}: {failed[0]['reason']})" if failed else ""))
    for w in warns:
        _log.warning("compare %s: %s", source, w)
    settings = {"patterns": source, "validate": other_source, "n_rows": len(frame),
                "n_train": len(train), "n_holdout": len(held),
                "n_inner_fit": len(splits[0][0]) if folds is None else None,
                "n_inner_validation": len(splits[0][1]) if folds is None else None,
                "n_validate": None if other is None else len(other),
                "holdout_fraction": float(holdout_fraction),
                "inner_fraction": float(inner_fraction),
                "folds": None if folds is None else int(folds), "seed": int(seed),
                "restarts": {f.name: f.restarts for f in fams if f.kind == "network"},
                "mass_kg": mass,
                "models": [f.name for f in fams], "not_fitted": failed,
                "selection": SELECTION_RULE
                             + (f" (mean over {int(folds)} blocked folds)" if folds else ""),
                }
    return ComparisonResult(selected=selected, models=tuple(results), warnings=tuple(warns),
                            settings=settings, holdout_frame=held, train_frame=train)
