"""Time-block splits of time-ordered patterns and the extrapolation rule.

Neighbouring samples of a log are strongly correlated, so a random split leaks the test
samples' neighbours into training and flatters the model: `holdout_split` takes the last
block, `blocked_folds` gives K contiguous folds, `extrapolation_fraction` measures how much of
a test block lies outside the training input range, and `extrapolation_warning` says so above
5 %.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from ..errors import ParameterError

__all__ = ["holdout_split", "blocked_folds", "extrapolation_fraction", "extrapolation_warning",
           "EXTRAPOLATION_WARNING_FRACTION"]

#: Above this extrapolation fraction `extrapolation_warning` returns a warning (5 %).
EXTRAPOLATION_WARNING_FRACTION = 0.05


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


def blocked_folds(n: int, k: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """K contiguous folds of ``range(n)``: a list of (train indices, validation indices).

    Fold i validates on the i-th of K near-equal contiguous blocks (``np.array_split``) and
    trains on the rest, so no validation sample sits between training samples of its own
    block.

    Parameters
    ----------
    n : int
        Rows.
    k : int
        Folds, 2 ≤ k ≤ n.
    """
    if int(k) < 2:
        raise ParameterError("folds", f"must be ≥ 2, got {k}")
    if int(n) < int(k):
        raise ParameterError("folds", f"{k} folds need at least {k} rows, got {n}")
    idx = np.arange(int(n))
    blocks = np.array_split(idx, int(k))
    return [(np.concatenate([b for j, b in enumerate(blocks) if j != i]), blocks[i])
            for i in range(int(k))]


def _as_matrix(x: pd.DataFrame | Mapping[str, Sequence[float]] | np.ndarray) -> np.ndarray:
    if isinstance(x, pd.DataFrame):
        return x.to_numpy(float)
    if isinstance(x, Mapping):
        return np.column_stack([np.asarray(v, float) for v in x.values()])
    a = np.asarray(x, float)
    return a[:, None] if a.ndim == 1 else a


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
    tr, te = _as_matrix(train_inputs), _as_matrix(test_inputs)
    if tr.shape[1] != te.shape[1]:
        raise ParameterError("inputs", f"training has {tr.shape[1]} inputs, test "
                                       f"{te.shape[1]}")
    if len(te) == 0:
        return 0.0
    lo, hi = tr.min(axis=0), tr.max(axis=0)
    outside = np.any((te < lo) | (te > hi), axis=1)
    return float(np.mean(outside))


def extrapolation_warning(fraction: float, *, what: str = "held-out") -> str | None:
    """The warning text for an extrapolation fraction above 5 %, else None.

    Parameters
    ----------
    fraction : float
        An `extrapolation_fraction`.
    what : str
        The samples it is about (``"held-out"``, ``"validation"``), named in the text.
    """
    if fraction > EXTRAPOLATION_WARNING_FRACTION:
        return (f"the model extrapolates on {100 * fraction:.1f} % of the {what} samples "
                "(inputs outside the training range)")
    return None
