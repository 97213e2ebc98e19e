"""The scikit-learn side of the estimators: ``predict(X)``, ``score(X, y)`` (R², higher is
better), ``rms_error(X, y)`` [N], ``get_params()``, and the two scores behind them.

``X`` is an (n, k) array whose columns are the estimator's `predict_inputs` in order, or a
table (DataFrame, mapping of arrays, `Patterns`) holding those columns by name; ``y`` is the
target [N]. NumPy only.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from ..errors import InputError, NotFittedError

__all__ = ["RegressorMixin", "r2_score", "root_mean_square", "input_columns"]


def root_mean_square(values: Any) -> float:
    """√(mean(values²)); NaN when empty.

    Parameters
    ----------
    values : array-like
        E.g. errors [N].
    """
    v = np.asarray(values, dtype=float)
    return float(np.sqrt(np.mean(v ** 2))) if v.size else math.nan


def r2_score(target: Any, estimate: Any) -> float:
    """Coefficient of determination 1 − Σ(y − ŷ)² / Σ(y − ȳ)²: 1 for a perfect estimate, 0 for
    the mean of y, negative when worse; NaN for an empty or constant target.

    Parameters
    ----------
    target : array-like
        y, the values to explain [N].
    estimate : array-like
        ŷ, the model's values on the same samples [N].
    """
    y = np.asarray(target, dtype=float).ravel()
    err = y - np.asarray(estimate, dtype=float).ravel()
    if y.size == 0:
        return math.nan
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    return 1.0 - float(np.sum(err ** 2)) / ss_tot if ss_tot > 0 else math.nan


def input_columns(X: Any, names: tuple[str, ...], *, who: str) -> list[np.ndarray]:
    """The columns ``names`` of ``X`` as float64 arrays.

    Parameters
    ----------
    X : array (n, k), DataFrame, mapping or Patterns
        An (n, k) array whose columns are ``names`` in order (a vector when k = 1), or a
        table holding those columns by name (extra columns are ignored).
    names : tuple of str
        The columns wanted.
    who : str
        The caller, named in error messages.

    Raises
    ------
    InputError
        A missing column or an array of the wrong shape.
    """
    table = getattr(X, "frame", X)                     # a Patterns object
    if isinstance(table, Mapping) or hasattr(table, "columns"):
        missing = [k for k in names if k not in table]
        if missing:
            raise InputError(f"{who}: X has no column {missing[0]!r} (X needs "
                             f"{', '.join(names)})")
        return [np.asarray(table[k], dtype=float) for k in names]
    a = np.asarray(X, dtype=float)
    if a.ndim == 1 and len(names) == 1:
        a = a[:, None]
    if a.ndim != 2 or a.shape[1] != len(names):
        raise InputError(f"{who}: X must be an (n, {len(names)}) array of "
                         f"{', '.join(names)} or a table with those columns, got shape "
                         f"{a.shape}")
    return [a[:, i] for i in range(len(names))]


def target(y: Any, n: int, *, who: str) -> np.ndarray:
    """``y`` as a float64 vector of ``n`` values."""
    v = np.asarray(y, dtype=float).ravel()
    if v.shape != (n,):
        raise InputError(f"{who}: y has {v.size} values for {n} rows of X")
    return v


class PredictorMixin:
    """``score`` and ``rms_error`` on top of a subclass's ``predict(X)``."""

    def predict(self, X: Any) -> np.ndarray:  # pragma: no cover - abstract
        """The estimate [N] for every row of ``X``."""
        raise NotImplementedError

    def score(self, X: Any, y: Any) -> float:
        """R² of ``predict(X)`` against ``y`` (1 is perfect, 0 is predicting the mean of y;
        higher is better).
        """
        pred = self.predict(X)
        return r2_score(target(y, pred.size, who=type(self).__name__), pred)

    def rms_error(self, X: Any, y: Any) -> float:
        """RMS of ``y − predict(X)`` [N] (lower is better)."""
        pred = self.predict(X)
        return root_mean_square(target(y, pred.size, who=type(self).__name__) - pred)


class RegressorMixin(PredictorMixin):
    """The scikit-learn contract of an estimator fitted by ``fit(X, y)``: ``score`` (R²),
    ``rms_error`` [N], ``get_params`` and a repr of the settings.

    Subclasses list their settings (the ``__init__`` arguments, stored unchanged under the
    same names) in ``_params``, name one fitted attribute that exists only after ``fit`` in
    ``_fitted_marker``, and call `_check_is_fitted` before using fitted values.
    """

    _params: ClassVar[tuple[str, ...]] = ()
    _fitted_marker: ClassVar[str] = ""

    def _check_is_fitted(self) -> None:
        if self._fitted_marker and not hasattr(self, self._fitted_marker):
            raise NotFittedError(f"{type(self).__name__} is not fitted yet: call "
                                 "fit(X, y) first")

    def get_params(self, deep: bool = False) -> dict[str, Any]:
        """The settings given to ``__init__`` (scikit-learn's contract; ``deep`` is ignored)."""
        return {name: getattr(self, name) for name in self._params}

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"{type(self).__name__}({args})"
