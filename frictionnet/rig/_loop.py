"""The rig's side of one closed-loop period, shared by the compiled kernel and the Python
loop: sample the sensors, turn the controller's command into the valve opening (card
saturation, dead zone, computation delay), record the log row.

Pure scalar functions over floats and arrays, registered with numba
(``register_jitable``): the Python loop (`frictionnet.rig._runner`) calls them as they are,
the kernel (`frictionnet.rig._kernel`) compiles the same source.
"""

from __future__ import annotations

from numba.extending import register_jitable

from ..control import valve_deadzone
from ._log import LOG_COLUMNS
from ._sensors import _quantise, _sensor_step

__all__ = ["OUT_COLUMNS"]

#: Rows of the loops' output array (one row per log column, one column per sample): the
#: `LOG_COLUMNS` order, so the log's frame takes the rows without copying. The loops fill
#: every row but ``t`` and ``yd``.
OUT_COLUMNS = tuple(LOG_COLUMNS)
_Y, _PA, _PB, _U, _UC, _FAULT, _FHAT, _TY, _TV, _TA, _TPA, _TPB, _TF = (
    OUT_COLUMNS.index(name) for name in ("y", "pa", "pb", "u", "uc", "fault",
                                         "friction_estimate", "true_y", "true_v", "true_a",
                                         "true_pa", "true_pb", "true_friction"))

register_jitable(valve_deadzone)
register_jitable(_quantise)
register_jitable(_sensor_step)


@register_jitable
def _sense(first, x, noise_y, noise_pa, noise_pb, sp, st):
    """Raw measurements (ym, pam, pbm) and controller signals (yc, vc, pΔ) of state ``x``.

    ``noise_*`` are this sample's noise on y [m], pa [Pa] and pb [Pa]; ``sp``/``st`` as for
    `_sensor_step` (``st`` updated in place).
    """
    ym = _quantise(x[0] + noise_y, sp[7])
    pam = _quantise(x[2] + noise_pa, sp[8])
    pbm = _quantise(x[3] + noise_pb, sp[8])
    yc, vc, p_delta = _sensor_step(first, ym, pam, pbm, sp, st)
    return ym, pam, pbm, yc, vc, p_delta


@register_jitable
def _valve_opening(uc, valve, delay, k):
    """Valve opening ue [V] applied in period ``k`` for the command uc [V] computed in it.

    ``valve`` = (ce [V], cd [V], u_max [V]) of the card (saturation, then dead zone);
    ``delay`` holds the openings of the last N periods (N = its length, the computation
    delay in samples; updated in place): with N > 0 the opening of period k − N is applied
    (0 V before the first command arrives).
    """
    ucs = min(max(uc, -valve[2]), valve[2])
    ue = valve_deadzone(ucs, valve[0], valve[1])
    n = len(delay)
    if n == 0:
        return ue
    i = k % n
    applied = delay[i]
    delay[i] = ue
    return applied


@register_jitable
def _record(out, k, ym, pam, pbm, u, uc, fault, x, acc, fa, f_hat):
    """Write sample ``k`` into the output array (rows `OUT_COLUMNS`)."""
    out[_Y, k] = ym
    out[_PA, k] = pam
    out[_PB, k] = pbm
    out[_U, k] = u
    out[_UC, k] = uc
    out[_FAULT, k] = 1.0 if fault != 0 else 0.0
    out[_FHAT, k] = f_hat
    out[_TY, k] = x[0]
    out[_TV, k] = x[1]
    out[_TA, k] = acc
    out[_TPA, k] = x[2]
    out[_TPB, k] = x[3]
    out[_TF, k] = fa
