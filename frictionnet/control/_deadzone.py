"""Array versions of the valve dead zone and its compensation (SPEC §2–3, Eq. 23), for
analysis and plots (≈ 0.3 µs per element), not for the control loop. They apply the scalar
functions of `_law` element-wise (`numpy.frompyfunc`), so the piecewise definition exists
exactly once.
"""

from __future__ import annotations

import numpy as np

from ..params import ValveParams
from ._law import deadzone_compensation, valve_deadzone

__all__ = ["compensate_deadzone", "apply_valve_deadzone"]

_COMPENSATE = np.frompyfunc(deadzone_compensation, 5, 1)
_DEADZONE = np.frompyfunc(valve_deadzone, 3, 1)


def compensate_deadzone(
    u_V: np.ndarray | float,
    *,
    valve: ValveParams = ValveParams(),  # noqa: B008 (frozen, immutable)
    lc_V: float = 0.05,
) -> np.ndarray:
    """Dead-zone compensation uc(u) of Eq. 23 (corrected), saturated to ±u_max, element-wise.

    Parameters
    ----------
    u_V : array_like
        Controller command u [V].
    valve : ValveParams
        Dead-zone edges ce, cd [V] and saturation u_max [V].
    lc_V : float
        Half-width of the linear blend around 0 V [V].

    Returns
    -------
    ndarray of float
        Compensated command uc [V], same shape as ``u_V``.
    """
    u = np.asarray(u_V, dtype=float)
    out = _COMPENSATE(u, float(valve.ce_V), float(valve.cd_V), float(lc_V),
                      float(valve.u_max_V))
    return np.asarray(out, dtype=float)


def apply_valve_deadzone(
    uc_V: np.ndarray | float,
    *,
    valve: ValveParams = ValveParams(),  # noqa: B008 (frozen, immutable)
) -> np.ndarray:
    """The valve's effective opening ue(uc) [V] (SPEC §2), element-wise.

    Parameters
    ----------
    uc_V : array_like
        Command at the valve card [V].
    valve : ValveParams
        Dead-zone edges ce, cd [V].

    Returns
    -------
    ndarray of float
        ue [V]: uc − cd above cd, uc − ce below ce, 0 in between.
    """
    uc = np.asarray(uc_V, dtype=float)
    return np.asarray(_DEADZONE(uc, float(valve.ce_V), float(valve.cd_V)), dtype=float)
