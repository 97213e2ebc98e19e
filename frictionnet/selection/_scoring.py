"""`score_prediction`: the scores of a friction estimate on data it was not fitted on.

The one definition of the held-out and validation scores: training (`train_network`,
`NetworkRegressor`), `compare_models` and ``fit-baseline --validate`` all call it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..estimators import r2_score, root_mean_square
from ._splits import extrapolation_report

__all__ = ["score_prediction"]


def score_prediction(friction_N: Any, estimate_N: Any, *, train_inputs: Any, test_inputs: Any,
                     true_friction_N: Any = None, force_N: Any = None,
                     acceleration_m_per_s2: Any = None, mass_kg: float | None = None
                     ) -> dict[str, float]:
    """Scores of a friction estimate F̂ against the friction target F on a test block.

    Parameters
    ----------
    friction_N : array (n,)
        The friction target F [N] (the patterns' ``friction``, FAc = e1 − M·ÿ).
    estimate_N : array (n,)
        The model's estimate F̂ [N] on the same samples.
    train_inputs : DataFrame or array (n_train, k)
        The model's inputs on the rows it was fitted on (force [N], velocity [m/s],
        position [m]; the model's columns in its order).
    test_inputs : DataFrame or array (n, k)
        The same inputs on the test block.
    true_friction_N : array (n,), optional
        The simulator's true friction [N], where the patterns carry it.
    force_N, acceleration_m_per_s2 : array (n,), optional
        Applied force τ [N] and acceleration ÿ [m/s²]; with ``mass_kg`` they give the error
        of the inverse model τ̂ = M·ÿ + F̂ (meant for models that do not read τ: with τ as an
        input that error would measure nothing).
    mass_kg : float, optional
        Moving mass M [kg] of that inverse model.

    Returns
    -------
    dict
        ``rms_friction_N`` (RMS of F − F̂ [N]), ``relative_error`` (‖F − F̂‖/‖F‖, a
        fraction), ``r2`` (R² of F̂ against F), ``extrapolation_fraction`` (share of the test
        samples with any input outside the training min–max range); with ``true_friction_N``
        also ``rms_true_friction_N`` [N]; with force, acceleration and mass also
        ``force_relative_error`` (‖τ − τ̂‖/‖τ‖).
    """
    f = np.asarray(friction_N, dtype=float)
    est = np.asarray(estimate_N, dtype=float)
    err = f - est
    norm = float(np.linalg.norm(f))
    ext = extrapolation_report(train_inputs, test_inputs, error=err)
    out = {"rms_friction_N": root_mean_square(err),
           "relative_error": float(np.linalg.norm(err) / norm) if norm > 0 else math.nan,
           "r2": r2_score(f, est),
           "extrapolation_fraction": ext["fraction"],
           "extrapolation_error_share": ext["error_share"] or 0.0,
           "extrapolation_distance": ext["max_distance"]}
    if true_friction_N is not None:
        true = np.asarray(true_friction_N, dtype=float)
        out["rms_true_friction_N"] = root_mean_square(true - est)
    if force_N is not None and acceleration_m_per_s2 is not None and mass_kg is not None:
        tau = np.asarray(force_N, dtype=float)
        tau_hat = float(mass_kg) * np.asarray(acceleration_m_per_s2, dtype=float) + est
        nt = float(np.linalg.norm(tau))
        out["force_relative_error"] = float(np.linalg.norm(tau - tau_hat) / nt) if nt > 0 \
            else math.nan
    return out
