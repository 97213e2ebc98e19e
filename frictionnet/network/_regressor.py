"""`NetworkRegressor`: a friction network fitted in memory, scikit-learn style — settings in
``__init__``, ``fit(X, y)`` trains (Lightning for SGD) and writes nothing, the NumPy
`NetworkEstimator` it produced is ``estimator_``.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import pandas as pd

from ..errors import InputError
from ..estimators import NetSpec, RegressorMixin, input_columns
from ._config import TrainConfig
from ._convert import make_estimator
from ._fit import estimator_metadata, fit_rows, torch_threads

__all__ = ["NetworkRegressor"]


def _frame(X: Any, y: Any, spec: NetSpec, who: str) -> pd.DataFrame:
    cols = input_columns(X, spec.inputs, who=who)
    frame = pd.DataFrame(dict(zip(spec.inputs, cols, strict=True)))
    target = np.asarray(y, dtype=float).ravel()
    if target.shape != (len(frame),):
        raise InputError(f"{who}: y has {target.size} values for {len(frame)} rows of X")
    frame["friction"] = target
    bad = ~np.isfinite(frame.to_numpy(float))
    if bad.any():
        row, col = (int(v[0]) for v in np.nonzero(bad))
        raise InputError(f"{who}: row {row} of {frame.columns[col]!r} is not finite")
    return frame


class NetworkRegressor(RegressorMixin):
    """A friction network (any `NetSpec`) trained in memory.

    Parameters
    ----------
    spec : NetSpec, optional
        The network (default the paper's 2-4-1 on force [N], velocity [m/s], Eq. 12).
    config : TrainConfig, optional
        How it is trained (default the paper's SGD + momentum and stopping rule). With
        ``config.validation.restarts > 1`` each restart is trained on the rows minus their
        inner validation rows (``inner_fraction`` of them in blocks spread across the rows)
        and the one with the lowest RMS error on those is kept.

    Attributes
    ----------
    estimator_ : NetworkEstimator
        The trained network as NumPy arrays (float64), with its metadata: what a controller
        loads and ``NetworkEstimator.save`` writes.
    stop_reason_ : str
        ``"target_error"`` or ``"max_iterations"`` (SGD's paper rule), ``"converged"``.
    n_iter_ : int
        Iterations of the chosen restart (SGD: passes over the training rows).
    train_error_ : float
        The paper's total output error Σ|err|/N (normalised) on the rows it was trained on.
    seed_ : int
        Seed of the chosen restart.
    restarts_ : list of dict
        Per restart: ``seed``, ``stop_reason``, ``iterations``, ``selection_score`` (RMS [N]
        on the inner block; None with one restart), ``fit_time_s``.
    history_ : list of float
        Total output error per iteration of the chosen restart.
    n_train_ : int
        Rows the chosen network was trained on.
    fit_time_s_ : float
        Wall time of every restart's training [s].

    Notes
    -----
    ``fit(X, y)`` writes nothing (no TensorBoard, no checkpoint, no weights): writing a run
    folder is `train_network`'s job. Importing this module imports torch and Lightning.

    Examples
    --------
    >>> reg = NetworkRegressor(NetSpec(inputs=("velocity",), hidden=(6,)),   # doctest: +SKIP
    ...                        TrainConfig(optimizer=OptimizerConfig(name="lm")))
    >>> reg.fit(frame[["velocity"]], frame["friction"]).score(X_test, y_test)  # doctest: +SKIP
    """

    _params: ClassVar[tuple[str, ...]] = ("spec", "config")
    _fitted_marker: ClassVar[str] = "estimator_"

    def __init__(self, spec: NetSpec | None = None, config: TrainConfig | None = None) -> None:
        self.spec = NetSpec() if spec is None else spec
        self.config = TrainConfig() if config is None else config

    @property
    def inputs(self) -> tuple[str, ...]:
        """The columns ``X`` holds, in order (``spec.inputs``)."""
        return self.spec.inputs

    def fit(self, X: Any, y: Any, *, validation_data: tuple[Any, Any] | None = None
            ) -> NetworkRegressor:
        """Train on every row of ``X`` (with restarts, minus the inner block); returns self.

        Parameters
        ----------
        X : array (n, n_inputs) or DataFrame
            The network's inputs (``spec.inputs``: force [N], velocity [m/s], position [m]).
        y : array (n,)
            The friction target [N].
        validation_data : (X_val, y_val), optional
            A block SGD evaluates at every validation interval (its error curve); never
            trained on and never used to choose anything.
        """
        if not isinstance(self.spec, NetSpec):
            raise InputError(f"NetworkRegressor: spec must be a NetSpec, got "
                             f"{type(self.spec).__name__}")
        if not isinstance(self.config, TrainConfig):
            raise InputError(f"NetworkRegressor: config must be a TrainConfig, got "
                             f"{type(self.config).__name__}")
        who = "NetworkRegressor.fit"
        rows = _frame(X, y, self.spec, who)
        monitor = None if validation_data is None else _frame(*validation_data, self.spec,
                                                              who + " validation_data")
        cfg = self.config
        with torch_threads(cfg.compute.threads):
            run = fit_rows(rows, self.spec, cfg, monitor=monitor)
        meta = {**estimator_metadata(run, self.spec, cfg), "training_data": "<memory>"}
        best = run.best
        self.estimator_ = make_estimator(*best.net.export(meta))
        self.stop_reason_ = best.reason
        self.n_iter_ = int(best.iterations)
        self.train_error_ = float(meta["final_train_error"])
        self.seed_ = int(meta["seed"])
        self.restarts_ = [{"seed": cfg.seed + r, "stop_reason": f.reason,
                           "iterations": int(f.iterations),
                           "selection_score": run.scores[r] if run.scores else None,
                           "fit_time_s": f.fit_time_s} for r, f in enumerate(run.fits)]
        self.history_ = list(best.history)
        self.n_train_ = int(len(best.dm.train_frame))
        self.fit_time_s_ = float(meta["train_time_s"])
        return self

    def predict(self, X: Any) -> np.ndarray:
        """The friction estimate F̂ [N] for every row of ``X`` (``estimator_.predict``)."""
        self._check_is_fitted()
        return self.estimator_.predict(X)
