"""`compare_models`: fit every friction-model family on the same patterns and score each one
where a user can trust the score — on a held-out time block it never saw (docs/SPEC.md §7).

The patterns (in file order) are split in time: the held-out block is their last
``holdout_fraction``; restarts are chosen on inner validation rows spread across the rest
(``_protocol``), every final model is scored by `score_prediction` on the held-out block and
on ``validate``, its extrapolation is measured on every block, and the model is chosen by
``_policy``, which says why. Warnings (returned and logged): the training part's data
warnings, extrapolation (per model, and where every model extrapolates), and baseline
parameters the data do not determine or that are non-physical.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pandas as pd

from ..errors import InputError, ParameterError
from ._families import DEFAULT_MODELS, MODEL_FAMILIES, ModelFamily
from ._policy import SELECTION_MARGIN, SELECTION_RULE, Candidate, choose
from ._protocol import InnerFit, fit_family, inner_splits, predict
from ._results import ComparisonResult, ModelResult
from ._scoring import score_prediction
from ._splits import (
    INNER_BLOCKS,
    blocks_extrapolation,
    correlation_rows,
    extrapolation_flagged,
    extrapolation_warning,
    holdout_split,
    outside_mask,
)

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
    """Fit friction-model families on the same patterns, score them honestly, choose one and
    say why.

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
        Other patterns, scored only (their friction target never takes part in a choice;
        their inputs' range does: a model extrapolating there is flagged).
    holdout_fraction : float
        Held-out last block of ``patterns``, 0 < f < 1 (0.2).
    inner_fraction : float
        Inner validation rows, a share of the training part in `INNER_BLOCKS` blocks spread
        across it (0.2; `frictionnet.selection.inner_split`).
    folds : int, optional
        K blocked folds over the training part for the selection score instead (K ≥ 2; each
        fold validates on `INNER_BLOCKS` blocks spread across the part).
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
    from ..estimators import domain_of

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
    gap = correlation_rows(meta)
    nfolds = None if folds is None else int(folds)
    splits = inner_splits(train, inner_fraction, nfolds, gap_rows=gap)
    mass = _mass(meta)
    warns += [f"training data: {w}" for w in data_warnings(train)]
    fits: list[_Fit] = []
    failed: list[dict[str, str]] = []
    for fam in fams:
        if progress:
            progress(f"compare: fitting {fam.name} ...")
        t0 = time.perf_counter()
        try:
            est, sel, fitted_on, details, inner = fit_family(
                fam, train, splits, inner_fraction=inner_fraction, folds=nfolds,
                seed=int(seed), gap_rows=gap, metadata=meta)
        except InputError as exc:  # e.g. singular regressors on one-direction data
            reason = str(exc).removeprefix("patterns: ")
            warns.append(f"{fam.name}: not fitted ({reason})")
            failed.append({"name": fam.name, "reason": reason})
            continue
        if fam.kind == "network":
            details["training_domain"] = domain_of(fitted_on, meta)
        fits.append(_Fit(fam, est, sel, fitted_on, details, inner, time.perf_counter() - t0))
    if not fits:
        raise InputError(f"{source}: no model could be fitted"
                         + (f" ({failed[0]['name']}: {failed[0]['reason']})" if failed else ""))
    other_mass = mass
    if other_meta:
        other_mass = _mass(other_meta) or mass
    blocks = {"training": (train, mass), "held-out": (held, mass)}
    if other is not None:
        blocks["validation"] = (other, other_mass)
    ext, shared, data_warns = _extrapolation(fits, blocks, splits)
    warns += data_warns
    results, cands = [], []
    for f in fits:
        fam = f.family
        hold = _scores(f.estimator, held, f.fitted_on, fam.inputs, mass)
        val = None if other is None else _scores(f.estimator, other, f.fitted_on, fam.inputs,
                                                 other_mass)
        mext = ext[fam.name]
        mw = []
        inner_flag = None
        scored: dict[str, tuple[float, str]] = {}
        for block, label in (("inner", "inner validation"), ("held-out", "held-out"),
                             ("validation", "validation")):
            rep = mext.get(block)
            if rep is None:
                continue
            own = rep["beyond_shared"]
            text = extrapolation_warning(own, what=label, besides=rep["shared_fraction"])
            if text:
                mw.append(f"{fam.name}: {text}")
            if block == "inner" and extrapolation_flagged(own):
                inner_flag = (f"extrapolates on {100 * own['fraction']:.1f} % of the inner "
                              "validation rows")
            elif block != "inner" and extrapolation_flagged(own, use_error=False):
                scored[block] = (float(own["fraction"]),
                                 f"extrapolates on {100 * own['fraction']:.1f} % of the "
                                 f"{label} block's inputs"
                                 + (f" (up to {own['max_distance']:.2f} range widths beyond)"
                                    if own["max_distance"] > 0 else ""))
        est_warns = [w for w in getattr(f.estimator, "warnings_", []) or []
                     if isinstance(w, str)]
        mw += [f"{fam.name}: {w}" for w in est_warns]
        implausible = [str(p["text"]) for p in getattr(f.estimator, "plausibility_", []) or []
                       if isinstance(p, dict) and p.get("kind") == "non-physical"]
        cands.append(Candidate(name=fam.name, score=f.selection_rms_N,
                               inner_error=f.inner.error,
                               inner_outside=mext["inner"]["_outside"],
                               inner_flag=inner_flag, scored_flags=scored,
                               implausible=implausible))
        rng = {k: (float(f.fitted_on[k].min()), float(f.fitted_on[k].max()))
               for k in fam.inputs}
        results.append(dict(
            name=fam.name, kind=fam.kind, inputs=fam.inputs, description=fam.description,
            selection_rms_N=f.selection_rms_N, holdout=hold, validation=val,
            estimator=f.estimator, n_fit_rows=len(f.fitted_on), fit_seconds=f.seconds,
            details=f.details, warnings=tuple(mw), fit_range=rng,
            extrapolation={b: {k: v for k, v in r.items() if k != "_outside"}
                           for b, r in mext.items()}))
        warns += mw
    selected, reason, effective = choose(cands)
    if selected is None:
        raise InputError(f"{source}: no model has a finite inner-validation score")
    models_out = []
    for r, c in zip(results, cands, strict=True):
        flags = c.reasons()
        models_out.append(ModelResult(**r, selection_flags=tuple(flags),
                                      selection_margin=c.margin if c.flagged else 1.0,
                                      selection_effective_N=effective[c.name]))
    for w in warns:
        _log.warning("compare %s: %s", source, w)
    inner_desc = _inner_settings(train, splits, nfolds, inner_fraction, gap)
    settings = {"patterns": source, "validate": other_source, "n_rows": len(frame),
                "n_train": len(train), "n_holdout": len(held),
                "n_inner_fit": len(splits[0][0]) if folds is None else None,
                "n_inner_validation": len(splits[0][1]) if folds is None else None,
                "n_validate": None if other is None else len(other),
                "holdout_fraction": float(holdout_fraction),
                "inner_fraction": float(inner_fraction),
                "folds": nfolds, "seed": int(seed),
                "restarts": {f.name: f.restarts for f in fams if f.kind == "network"},
                "mass_kg": mass,
                "models": [f.name for f in fams], "not_fitted": failed,
                "inner": inner_desc,
                "extrapolation_shared": shared,
                "selection": SELECTION_RULE
                             + (f" (mean over {nfolds} blocked folds)" if nfolds else ""),
                "selection_margin": SELECTION_MARGIN,
                }
    return ComparisonResult(selected=selected, models=tuple(models_out),
                            warnings=tuple(warns), settings=settings, holdout_frame=held,
                            train_frame=train, reason=reason)


@dataclasses.dataclass(frozen=True)
class _Fit:
    family: ModelFamily
    estimator: Any
    selection_rms_N: float
    fitted_on: pd.DataFrame
    details: dict[str, Any]
    inner: InnerFit
    seconds: float


def _mass(meta: dict[str, Any] | None) -> float | None:
    m = (meta or {}).get("mass_kg")
    return float(m) if isinstance(m, int | float) and not isinstance(m, bool) else None


def _extrapolation(fits: list[_Fit], blocks: dict[str, tuple[pd.DataFrame, float | None]],
                   splits: list[tuple[pd.DataFrame, pd.DataFrame]]
                   ) -> tuple[dict[str, dict[str, Any]], dict[str, Any], list[str]]:
    """Per model and block, the extrapolation report (`blocks_extrapolation`) in total and
    beyond the samples on which EVERY model extrapolates (a property of the split, reported
    once per block as a data warning), whether it is flagged, and the inner out-of-range
    mask for the choice.
    """
    pairs: dict[str, dict[str, list[tuple[Any, Any]]]] = {}
    errors: dict[str, dict[str, np.ndarray]] = {}
    for f in fits:
        cols = list(f.family.inputs)
        pairs[f.family.name] = {"inner": [(fit, val[cols]) for fit, (_, val)
                                          in zip(f.inner.fitted, splits, strict=True)]}
        errors[f.family.name] = {"inner": f.inner.error}
        for block, (frame, _) in blocks.items():
            pairs[f.family.name][block] = [(f.fitted_on[cols], frame[cols])]
            errors[f.family.name][block] = (frame["friction"].to_numpy(float)
                                            - predict(f.estimator, frame))
    out: dict[str, dict[str, Any]] = {f.family.name: {} for f in fits}
    shared: dict[str, Any] = {}
    warns: list[str] = []
    for block in ("training", "inner", *[b for b in blocks if b != "training"]):
        masks = {n: outside_mask(p[block]) for n, p in pairs.items()}
        common = np.logical_and.reduce(list(masks.values())) if len(masks) > 1 \
            else np.zeros_like(next(iter(masks.values())))
        frac = float(np.mean(common)) if common.size else 0.0
        shared[block] = frac
        if frac > 0.05 and block != "training":
            reps = [blocks_extrapolation(p[block]) for p in pairs.values()]
            reach = _shared_inputs(reps)
            warns.append(f"every model extrapolates on {100 * frac:.1f} % of the "
                         f"{'inner validation' if block == 'inner' else block} samples"
                         + (f" ({reach})" if reach else "")
                         + ": those rows lie outside the range the training part covers, so "
                           "the scores there measure extrapolation whichever model")
        for name, p in pairs.items():
            err = errors[name][block]
            total = blocks_extrapolation(p[block], error=err)
            own = blocks_extrapolation(p[block], error=err, mask=~common)
            out[name][block] = {
                "fraction": total["fraction"], "error_share": total["error_share"],
                "max_distance": total["max_distance"], "inputs": total["inputs"],
                "shared_fraction": frac,
                "beyond_shared": {k: own[k] for k in ("fraction", "error_share",
                                                      "max_distance")},
                "flagged": extrapolation_flagged(own),
                "_outside": masks[name] & ~common,
            }
    return out, shared, warns


def _shared_inputs(reps: list[dict[str, Any]]) -> str:
    """The inputs every model reads that leave the range (e.g. velocity) and how far."""
    names = set.intersection(*[set(r["inputs"]) for r in reps]) if reps else set()
    parts = []
    for n in sorted(names):
        info = reps[0]["inputs"][n]
        if info["fraction"] > 0 and info.get("test_range"):
            lo, hi = info["range"]
            tlo, thi = info["test_range"]
            parts.append(f"{n} spans [{tlo:.4g}, {thi:.4g}] against [{lo:.4g}, {hi:.4g}] "
                         "in the rows fitted")
    return "; ".join(parts)


def _inner_settings(train: pd.DataFrame, splits: list[tuple[pd.DataFrame, pd.DataFrame]],
                    folds: int | None, fraction: float, gap: int) -> dict[str, Any]:
    """The inner scheme as recorded in the JSON: what it is and the range it covers."""
    cols = [c for c in ("force", "velocity", "position") if c in train.columns]
    val = pd.concat([v for _, v in splits]) if folds else splits[0][1]
    cover = {}
    for c in cols:
        lo, hi = float(train[c].min()), float(train[c].max())
        vlo, vhi = float(val[c].min()), float(val[c].max())
        cover[c] = {"training": [lo, hi], "inner_validation": [vlo, vhi],
                    "share_of_range": (vhi - vlo) / (hi - lo) if hi > lo else 1.0}
    return {"scheme": ("blocked folds, each spread across the training part" if folds else
                       "blocks spread across the training part"),
            "blocks": INNER_BLOCKS * (folds or 1) if folds else None,
            "validation_blocks": INNER_BLOCKS if not folds else None,
            "fraction": None if folds else float(fraction),
            "folds": folds, "gap_rows": int(gap),
            "gap": "rows left out of the fit beside each validation block: the noise "
                   "correlation length ceil(1/(cutoff·Δt)) of the patterns' filter",
            "range": cover}
