"""Statistics of the fits: fit %, autocorrelation time, least-squares and jackknife standard
deviations.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["fit_percent", "autocorr_time", "jackknife_std", "ls_std", "gapless"]


def fit_percent(x: np.ndarray, x_hat: np.ndarray) -> float:
    """Fit % = 100·(1 − ‖x − x̂‖/‖x − mean x‖) (100 perfect, 0 as good as the mean).

    Parameters
    ----------
    x : array_like
        The measured signal.
    x_hat : array_like
        Its prediction (same shape).

    Returns
    -------
    float
        The fit [%]; NaN when ``x`` is constant.
    """
    x = np.asarray(x, dtype=float)
    x_hat = np.asarray(x_hat, dtype=float)
    den = float(np.linalg.norm(x - x.mean()))
    if den == 0.0:
        return math.nan
    return float(100.0 * (1.0 - np.linalg.norm(x - x_hat) / den))


def autocorr_time(r: np.ndarray, max_lag: int) -> float:
    """Integrated autocorrelation time 1 + 2·Σ (1 − k/K)·ρ_k (Bartlett window), ≥ 1 [samples]."""
    r = r - r.mean()
    n = r.size
    max_lag = int(min(max_lag, n // 4))
    if max_lag < 1:
        return 1.0
    nfft = 1 << int(math.ceil(math.log2(2 * n)))
    f = np.fft.rfft(r, nfft)
    acf = np.fft.irfft(f * np.conj(f), nfft)[: max_lag + 1]
    rho = acf / acf[0]
    k = np.arange(1, max_lag + 1)
    tau = 1.0 + 2.0 * float(np.sum((1.0 - k / (max_lag + 1)) * rho[1:]))
    return max(1.0, tau)


def gapless(values: np.ndarray, sel: np.ndarray) -> np.ndarray:
    """Residual values placed back on the time grid (0 elsewhere) for the autocorrelation."""
    full = np.zeros(sel.size)
    full[sel] = values
    return full[np.flatnonzero(sel)[0]: np.flatnonzero(sel)[-1] + 1]


def ls_std(J: np.ndarray, r: np.ndarray, tau: float) -> np.ndarray:
    """Standard deviations √diag(σ²·τ·(JᵀJ)⁻¹) of a least-squares fit with Jacobian ``J`` and
    residual ``r`` whose autocorrelation time is ``tau`` samples (columns scaled first).
    """
    sigma2 = float(r @ r) / max(1, r.size - J.shape[1])
    scale = np.linalg.norm(J, axis=0)
    scale[scale == 0] = 1.0
    cov = sigma2 * tau * np.linalg.pinv((J / scale).T @ (J / scale)) / np.outer(scale, scale)
    return np.sqrt(np.clip(np.diag(cov), 0.0, None))


def jackknife_std(J: np.ndarray, r: np.ndarray, block: np.ndarray, n_blocks: int
                  ) -> np.ndarray:
    """Delete-one-block jackknife standard deviations of the LS step on (J, r).

    Rows are grouped in ``n_blocks`` time blocks (``block`` holds each row's block); each
    replicate refits the linearised problem without one block. Captures the spread of the
    estimate over the log, noise in the regressors included, which σ²·(JᵀJ)⁻¹ misses.
    """
    scale = np.linalg.norm(J, axis=0)
    scale[scale == 0] = 1.0
    Js = J / scale
    g = Js.T @ Js
    b = Js.T @ r
    reps = []
    for i in range(n_blocks):
        m = block == i
        if not m.any():
            continue
        gi = g - Js[m].T @ Js[m]
        bi = b - Js[m].T @ r[m]
        reps.append(np.linalg.lstsq(gi, bi, rcond=None)[0] / scale)
    reps = np.array(reps)
    k = reps.shape[0]
    if k < 2:
        return np.zeros(J.shape[1])
    return np.sqrt((k - 1) / k * np.sum((reps - reps.mean(axis=0)) ** 2, axis=0))
