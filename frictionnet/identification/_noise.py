"""The sensors' noise, measured from the log: the white-noise floor of the position and of the
volume-weighted pressure sum va·pa + vb·pb, whose chamber dynamics cancel.

Position: the real motion has little power in the upper part of the band (a double
integration of the force), so the spectrum there is the sensor's white noise. Pressures: the
real chamber pressures do move fast (the valve chatters with the noise the loop feeds back),
but in opposite directions: va·ṗa + vb·ṗb = β·(Qa − Qb) nearly vanishes, so the high
frequencies of (va·pa + vb·pb) are the two sensors' noise alone.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..params import CylinderParams
from ._signals import Signals

__all__ = ["measure_noise", "NOISE_BAND"]

#: The band [fractions of the Nyquist frequency] whose median spectral density is the floor:
#: above most of the motion, below the top where the loop's own reaction to the noise (a
#: velocity from backward differences) takes some of it back (−5 … −10 % at 0.8–1.0).
NOISE_BAND = (0.5, 0.8)

#: Relative accuracy of the position estimate on simulated closed-loop logs (0.91–1.11 of
#: the truth over six rigs, delays and noise levels: the loop's reaction to the noise moves
#: the floor); the pressure estimate is within 2.5 %. The σ reported is at least this.
_METHOD_ACCURACY = 0.10


def _floor(x: np.ndarray, ts: float) -> tuple[float, float]:
    """White-noise standard deviation of ``x`` from the median Welch density in `NOISE_BAND`,
    and its relative standard error.
    """
    from scipy.signal import welch

    nperseg = int(min(256, max(16, x.size // 8)))
    f, p = welch(x, fs=1.0 / ts, nperseg=nperseg)
    nyq = 0.5 / ts
    band = (f > NOISE_BAND[0] * nyq) & (f < NOISE_BAND[1] * nyq)
    density = float(np.median(p[band]))
    segments = max(1, 2 * x.size // nperseg - 1)   # 50 % overlap
    # each bin averages ~segments periodograms (χ² with ~2·segments d.o.f.); the median of
    # n_bins of them has a relative σ of about 1.25/√(n_bins·segments) on the density
    rel = 0.5 * 1.25 / math.sqrt(max(1, int(band.sum())) * segments)
    return math.sqrt(max(density, 0.0) * nyq), rel


def _two_figures(x: float) -> float:
    return float(f"{x:.2g}")


def measure_noise(sig: Signals, cylinder: CylinderParams) -> dict[str, Any]:
    """Position and pressure sensor noise of the log (standard deviations per sample).

    Parameters
    ----------
    sig : Signals
        The log.
    cylinder : CylinderParams
        Area and volume (the chambers' volumes weight the pressure sum).

    Returns
    -------
    dict
        ``position_noise_m`` [m] and ``pressure_noise_Pa`` [Pa] (two significant figures),
        their ``std`` (at least the method's accuracy, 10 %), the unrounded ``raw`` values,
        ``band_Hz`` and ``method``.
    """
    ts = sig.ts
    sy, ry = _floor(sig.y, ts)
    half = 0.5 * cylinder.volume_m3
    wa = (half + cylinder.area_m2 * sig.y) / half
    wb = (half - cylinder.area_m2 * sig.y) / half
    sp, rp = _floor(wa * sig.pa + wb * sig.pb, ts)
    sp /= math.sqrt(float(np.mean(wa * wa + wb * wb)))  # two independent sensors, weighted
    nyq = 0.5 / ts
    return {"position_noise_m": _two_figures(sy), "pressure_noise_Pa": _two_figures(sp),
            "std": {"position_noise_m": max(ry, _METHOD_ACCURACY) * sy,
                    "pressure_noise_Pa": max(rp, _METHOD_ACCURACY) * sp},
            "raw": {"position_noise_m": sy, "pressure_noise_Pa": sp},
            "band_Hz": [NOISE_BAND[0] * nyq, NOISE_BAND[1] * nyq],
            "method": "white-noise floor (median Welch density) of y and of the "
                      "volume-weighted pressure sum va·pa + vb·pb (chamber dynamics cancel)"}
