"""Time-block splits of time-ordered patterns and the extrapolation check.

Neighbouring samples of a log are strongly correlated, so a random split leaks the test
samples' neighbours into training and flatters the model: `holdout_split` takes the last
block; `inner_split` and `blocked_folds` cut the training part into contiguous blocks and
validate on blocks spread across the whole of it (so the inner validation sees the range of
motion of the record, not only its end), leaving ``gap_rows`` out of the fit on each side of
every validation block. `extrapolation_report` says how much of a test block lies outside the
training input range, how far, and how much of the error lies there;
`extrapolation_warning` turns it into a warning (`extrapolation_flagged`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from ..errors import ParameterError

__all__ = ["holdout_split", "inner_split", "blocked_folds", "correlation_rows",
           "extrapolation_fraction", "extrapolation_report", "extrapolation_flagged",
           "extrapolation_warning", "EXTRAPOLATION_WARNING_FRACTION",
           "EXTRAPOLATION_WARNING_ERROR_SHARE", "EXTRAPOLATION_WARNING_DISTANCE",
           "INNER_BLOCKS", "MIN_BLOCK_ROWS"]

#: A test block whose share of samples outside the training range exceeds this is flagged.
EXTRAPOLATION_WARNING_FRACTION = 0.05
#: ... or whose out-of-range samples carry more than this share of the squared error ...
EXTRAPOLATION_WARNING_ERROR_SHARE = 0.10
#: ... or reach farther than this beyond the range, in units of the training range's width.
EXTRAPOLATION_WARNING_DISTANCE = 0.25
#: Validation blocks of `inner_split` (spread evenly over the training part).
INNER_BLOCKS = 8
#: Fewest rows in one block of `inner_split` and `blocked_folds` (fewer blocks otherwise).
MIN_BLOCK_ROWS = 25
#: `inner_split` phases whose share of validation rows outside the fit range is within this
#: of the least are equal; the one covering the most of the range is taken.
PHASE_OUTSIDE_TOLERANCE = 0.01


def holdout_split(frame: pd.DataFrame, fraction: float = 0.2
                  ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(training part, held-out part): the held-out part is the LAST block of rows.

    ``round(len · fraction)`` rows, in file order (not re-sorted by ``t``: logs joined one
    after another keep their order). Both parts keep the frame's index.

    Parameters
    ----------
    frame : DataFrame
        Time-ordered patterns.
    fraction : float
        Held-out fraction, 0 < fraction < 1.
    """
    if not 0.0 < fraction < 1.0:
        raise ParameterError("fraction", f"must be in (0, 1), got {fraction}")
    df = frame.reset_index(drop=True)
    n_val = int(round(len(df) * fraction))
    return df.iloc[: len(df) - n_val], df.iloc[len(df) - n_val:]


def correlation_rows(metadata: Mapping[str, Any] | None) -> int:
    """Rows over which the noise of neighbouring patterns is correlated: ceil(1/(fc·Δt)) for
    patterns differentiated with a low-pass cut-off fc [Hz] at sample period Δt [s].

    Parameters
    ----------
    metadata : dict or None
        The patterns' metadata (``params.cutoff_hz``, ``sample_period_s``); 0 rows when it
        does not say.
    """
    meta = metadata if isinstance(metadata, Mapping) else {}
    params = meta.get("params")
    fc = params.get("cutoff_hz") if isinstance(params, Mapping) else None
    dt = meta.get("sample_period_s")
    try:
        rows = math.ceil(1.0 / (float(fc) * float(dt)) - 1e-9)
    except (TypeError, ValueError, ZeroDivisionError, OverflowError):
        return 0
    return max(0, rows)


def _without_gaps(n: int, blocks: list[np.ndarray], val: Sequence[int], gap: int
                  ) -> tuple[np.ndarray, np.ndarray]:
    """(fit indices, validation indices): the validation blocks ``val`` of ``blocks``; the
    fit rows are the others minus ``gap`` rows on each side of every validation block.
    """
    is_val = np.zeros(n, bool)
    for b in val:
        is_val[blocks[b]] = True
    keep = ~is_val
    if gap > 0:
        for b in val:
            lo, hi = int(blocks[b][0]), int(blocks[b][-1]) + 1
            keep[max(0, lo - gap):lo] = False
            keep[hi:hi + gap] = False
    return np.flatnonzero(keep), np.flatnonzero(is_val)


def _gap(gap_rows: int, block_rows: int) -> int:
    if isinstance(gap_rows, bool) or int(gap_rows) != gap_rows or gap_rows < 0:
        raise ParameterError("gap_rows", f"must be an integer ≥ 0, got {gap_rows!r}")
    return min(int(gap_rows), block_rows // 4)


def inner_split(n: int, fraction: float = 0.2, *, blocks: int = INNER_BLOCKS,
                gap_rows: int = 0, inputs: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """The inner validation split of ``range(n)`` (a training part in time order).

    The rows are cut into B = round(blocks / fraction) contiguous blocks; ``blocks`` of them,
    one every s = B/blocks blocks (blocks ⌊j·s⌋ + p, j < ``blocks``), are the validation
    rows — about ``fraction`` of the rows, drawn from the beginning, the middle and the end of
    the training part alike. The fit rows are the other blocks, minus ``gap_rows`` on each
    side of every validation block (capped at a quarter of a block). With fewer than
    ``blocks · MIN_BLOCK_ROWS`` validation rows there are fewer, longer blocks.

    The phase p is the middle one (p = ⌊s/2⌋) unless ``inputs`` are given: then, of the
    phases whose validation rows lie most inside the fit rows' input range (the fewest rows
    with an input outside it, within `PHASE_OUTSIDE_TOLERANCE`), the one whose validation
    rows span the most of the training range (mean over the inputs of the share of each
    input's range they cover) — so that the extremes of the record are fitted, the
    validation measures what the models learnt rather than their extrapolation, and it spans
    as much of the record's motion as the blocks allow. Only inputs are looked at, never the
    friction target.

    Parameters
    ----------
    n : int
        Rows of the training part.
    fraction : float
        Share of validation rows, 0 < fraction < 1.
    blocks : int
        Validation blocks (``INNER_BLOCKS``, 8).
    gap_rows : int
        Rows left out of the fit beside each validation block (`correlation_rows`).
    inputs : array (n, k) or DataFrame, optional
        The models' inputs on the rows (force [N], velocity [m/s], position [m]), to choose
        the phase.

    Returns
    -------
    (fit indices, validation indices) : two sorted integer arrays
    """
    if not 0.0 < fraction < 1.0:
        raise ParameterError("fraction", f"must be in (0, 1), got {fraction}")
    if isinstance(blocks, bool) or int(blocks) != blocks or blocks < 1:
        raise ParameterError("blocks", f"must be an integer ≥ 1, got {blocks!r}")
    n = int(n)
    n_val = max(1, int(round(n * fraction)))
    nv = max(1, min(int(blocks), n_val // MIN_BLOCK_ROWS))
    total = max(nv + 1, int(round(nv / fraction)))
    if n < total:
        raise ParameterError("n", f"{n} rows are too few for an inner split")
    parts = np.array_split(np.arange(n), total)
    gap = _gap(gap_rows, n // total)
    stride = total / nv
    middle = int(stride / 2)
    phases = [p for p in range(max(1, int(stride))) if int((nv - 1) * stride) + p < total]
    split = _without_gaps(n, parts, [int(j * stride) + middle for j in range(nv)], gap)
    if inputs is None or len(phases) < 2:
        return split
    x = _as_matrix(inputs)
    if len(x) != n:
        raise ParameterError("inputs", f"{len(x)} rows for a split of {n}")
    width = x.max(axis=0) - x.min(axis=0)
    width = np.where(width > 0, width, 1.0)
    scored = []
    for p in phases:
        fit, val = _without_gaps(n, parts, [int(j * stride) + p for j in range(nv)], gap)
        lo, hi = x[fit].min(axis=0), x[fit].max(axis=0)
        outside = float(np.mean(np.any((x[val] < lo) | (x[val] > hi), axis=1)))
        span = np.minimum(x[val].max(axis=0), hi) - np.maximum(x[val].min(axis=0), lo)
        coverage = float(np.mean(np.clip(span / width, 0.0, 1.0)))
        scored.append((outside, -coverage, abs(p - middle), (fit, val)))
    least = min(sc[0] for sc in scored)
    ok = [sc for sc in scored if sc[0] <= least + PHASE_OUTSIDE_TOLERANCE]
    return min(ok, key=lambda sc: sc[1:3])[3]


def blocked_folds(n: int, k: int, *, blocks_per_fold: int = 1, gap_rows: int = 0
                  ) -> list[tuple[np.ndarray, np.ndarray]]:
    """K blocked folds of ``range(n)``: a list of (fit indices, validation indices).

    The rows are cut into K · ``blocks_per_fold`` contiguous near-equal blocks
    (``np.array_split``); fold i validates on blocks i, i + K, i + 2K, … and fits on the rest
    (minus ``gap_rows`` on each side of each validation block). With one block per fold
    (the default) fold i is the i-th contiguous K-th of the rows; with several, every fold
    spans the whole record (what `frictionnet.selection.compare_models` uses).

    Parameters
    ----------
    n : int
        Rows.
    k : int
        Folds, 2 ≤ k ≤ n.
    blocks_per_fold : int
        Validation blocks per fold (fewer if the blocks would be shorter than
        ``MIN_BLOCK_ROWS``; at least one).
    gap_rows : int
        Rows left out of the fit beside each validation block (capped at a quarter block).
    """
    if isinstance(k, bool) or int(k) != k or int(k) < 2:
        raise ParameterError("folds", f"must be ≥ 2, got {k}")
    if int(n) < int(k):
        raise ParameterError("folds", f"{k} folds need at least {k} rows, got {n}")
    if isinstance(blocks_per_fold, bool) or int(blocks_per_fold) != blocks_per_fold \
            or blocks_per_fold < 1:
        raise ParameterError("blocks_per_fold", f"must be an integer ≥ 1, got "
                                                f"{blocks_per_fold!r}")
    n, k = int(n), int(k)
    m = max(1, min(int(blocks_per_fold), n // (k * MIN_BLOCK_ROWS)))
    parts = np.array_split(np.arange(n), k * m)
    gap = _gap(gap_rows, n // (k * m))
    return [_without_gaps(n, parts, range(i, k * m, k), gap) for i in range(k)]


def _as_matrix(x: pd.DataFrame | Mapping[str, Sequence[float]] | np.ndarray) -> np.ndarray:
    if isinstance(x, pd.DataFrame):
        return x.to_numpy(float)
    if isinstance(x, Mapping):
        return np.column_stack([np.asarray(v, float) for v in x.values()])
    a = np.asarray(x, float)
    return a[:, None] if a.ndim == 1 else a


def _names(x: Any, k: int) -> list[str]:
    if isinstance(x, pd.DataFrame):
        return [str(c) for c in x.columns]
    if isinstance(x, Mapping):
        return [str(c) for c in x]
    return [f"input {i}" for i in range(k)]


def _distances(train_inputs: Any, test_inputs: Any) -> tuple[np.ndarray, np.ndarray,
                                                              np.ndarray, np.ndarray]:
    """(distance beyond the range per sample and input [training widths], lo, hi, test)."""
    tr, te = _as_matrix(train_inputs), _as_matrix(test_inputs)
    if tr.shape[1] != te.shape[1]:
        raise ParameterError("inputs", f"training has {tr.shape[1]} inputs, test "
                                       f"{te.shape[1]}")
    if len(tr) == 0:
        raise ParameterError("train_inputs", "no training rows")
    lo, hi = tr.min(axis=0), tr.max(axis=0)
    width = hi - lo
    width = np.where(width > 0, width, np.maximum(np.abs(hi), 1e-12))
    dist = np.maximum(lo - te, 0.0) + np.maximum(te - hi, 0.0)
    return dist / width, lo, hi, te


def extrapolation_fraction(train_inputs: pd.DataFrame | np.ndarray,
                           test_inputs: pd.DataFrame | np.ndarray) -> float:
    """Fraction of test samples with ANY input outside the training min–max range.

    Parameters
    ----------
    train_inputs, test_inputs : DataFrame or array (n, n_inputs)
        The model's inputs (same columns in the same order), in their units.

    Returns
    -------
    float
        In [0, 1]; 0 for an empty test set.
    """
    d, *_ = _distances(train_inputs, test_inputs)
    return float(np.mean(np.any(d > 0, axis=1))) if len(d) else 0.0


def extrapolation_report(train_inputs: Any, test_inputs: Any, *, error: Any = None,
                         mask: Any = None) -> dict[str, Any]:
    """How much of a test block lies outside the training input range, how far, and how much
    of the model's error lies there.

    Parameters
    ----------
    train_inputs, test_inputs : DataFrame or array (n, n_inputs)
        The model's inputs on the rows it was fitted on and on the test block (same columns).
    error : array (n,), optional
        The model's error F − F̂ [N] on the test block (for ``error_share``).
    mask : array of bool (n,), optional
        Count only these test samples as out of range (e.g. leave out the samples on which
        every model extrapolates); the fractions stay shares of the whole block.

    Returns
    -------
    dict
        ``fraction`` (share of the samples with any input outside the range), ``error_share``
        (share of Σ(F − F̂)² on those samples; None without ``error`` or with zero error),
        ``max_distance`` (largest distance beyond the range, in units of that input's
        training range width: 0.5 = half the range beyond its end), ``inputs`` (per input:
        ``fraction``, ``max_distance``, the training ``range`` and the test block's
        ``test_range``, in the input's unit).
    """
    return blocks_extrapolation([(train_inputs, test_inputs)], error=error, mask=mask)


def outside_mask(pairs: Sequence[tuple[Any, Any]]) -> np.ndarray:
    """Per test sample (the test blocks of ``pairs`` one after another): True where any input
    lies outside the range of its pair's training inputs.
    """
    return np.concatenate([np.any(_distances(tr, te)[0] > 0, axis=1) for tr, te in pairs])


def blocks_extrapolation(pairs: Sequence[tuple[Any, Any]], *, error: Any = None,
                         mask: Any = None) -> dict[str, Any]:
    """`extrapolation_report` of several (training inputs, test inputs) pairs taken as one
    test block (each test block against its own training rows; the reported training range
    is their union): the inner validation rows of K folds.
    """
    parts = [_distances(tr, te) for tr, te in pairs]
    d = np.concatenate([p[0] for p in parts])
    te = np.concatenate([p[3] for p in parts])
    lo = np.min([p[1] for p in parts], axis=0)
    hi = np.max([p[2] for p in parts], axis=0)
    names = _names(pairs[0][1], d.shape[1])
    out_any = np.any(d > 0, axis=1)
    if mask is not None:
        keep = np.asarray(mask, bool)
        out_any = out_any & keep
        d = d * keep[:, None]
    n = len(d)
    rep: dict[str, Any] = {
        "fraction": float(np.mean(out_any)) if n else 0.0,
        "error_share": None,
        "max_distance": float(d[out_any].max()) if out_any.any() else 0.0,
        "inputs": {name: {"fraction": float(np.mean(d[:, j] > 0)) if n else 0.0,
                          "max_distance": float(d[:, j].max()) if n else 0.0,
                          "range": [float(lo[j]), float(hi[j])],
                          "test_range": [float(te[:, j].min()), float(te[:, j].max())]
                          if n else None}
                   for j, name in enumerate(names)},
    }
    if error is not None and n:
        e2 = np.asarray(error, float) ** 2
        total = float(np.sum(e2))
        if total > 0 and math.isfinite(total):
            rep["error_share"] = float(np.sum(e2[out_any]) / total)
    return rep


def extrapolation_flagged(report: Mapping[str, Any], *, use_error: bool = True) -> bool:
    """True if an extrapolation crosses a limit: more than 5 % of the samples out of range,
    or out-of-range samples carrying more than 10 % of the squared error, or a sample more
    than 0.25 training-range widths beyond the range.

    Parameters
    ----------
    report : dict
        An `extrapolation_report` or the scores of `score_prediction`.
    use_error : bool
        Count the error share (False: inputs only — what a choice may look at on a block
        whose target it must not see).
    """
    report = _as_report(report)
    share = report.get("error_share")
    return bool(report.get("fraction", 0.0) > EXTRAPOLATION_WARNING_FRACTION
                or (use_error and share is not None
                    and share > EXTRAPOLATION_WARNING_ERROR_SHARE)
                or report.get("max_distance", 0.0) > EXTRAPOLATION_WARNING_DISTANCE)


def _farthest(report: Mapping[str, Any]) -> str:
    inputs = report.get("inputs") or {}
    if not inputs:
        return ""
    name, info = max(inputs.items(), key=lambda kv: kv[1]["max_distance"])
    if info["max_distance"] <= 0 or not info.get("test_range"):
        return ""
    lo, hi = info["range"]
    tlo, thi = info["test_range"]
    reach = thi if thi > hi else tlo
    return f"; {name} reaches {reach:.4g} against a training range [{lo:.4g}, {hi:.4g}]"


def _as_report(x: float | Mapping[str, Any]) -> Mapping[str, Any]:
    """A fraction, an `extrapolation_report` or a `score_prediction` dict as a report."""
    if isinstance(x, int | float):
        return {"fraction": float(x)}
    if "extrapolation_fraction" in x:
        return {"fraction": x["extrapolation_fraction"],
                "error_share": x.get("extrapolation_error_share"),
                "max_distance": x.get("extrapolation_distance") or 0.0,
                "inputs": x.get("extrapolation_inputs") or {}}
    return x


def extrapolation_warning(fraction: float | Mapping[str, Any], *, what: str = "held-out",
                          besides: float = 0.0) -> str | None:
    """The warning text for a flagged extrapolation (`extrapolation_flagged`), else None.

    Parameters
    ----------
    fraction : float or dict
        An `extrapolation_fraction` (then only the sample share counts: > 5 %), an
        `extrapolation_report` or the scores of `score_prediction` (share, error share and
        distance count).
    what : str
        The samples it is about (``"held-out"``, ``"validation"``), named in the text.
    besides : float
        The share of the block on which every compared model extrapolates, left out of
        ``fraction`` (named in the text when > 0).
    """
    rep = _as_report(fraction)
    if not extrapolation_flagged(rep):
        return None
    text = (f"the model extrapolates on {100 * rep['fraction']:.1f} % of the {what} samples "
            + (f"besides the {100 * besides:.1f} % on which every model does " if besides > 0
               else "") + "(inputs outside the training range)")
    dist = rep.get("max_distance")
    if dist:
        text += f", up to {dist:.2f} training-range widths beyond it"
    share = rep.get("error_share")
    if share is not None and rep["fraction"] > 0:
        text += f"; they carry {100 * share:.0f} % of its squared error"
    return text + _farthest(rep)
