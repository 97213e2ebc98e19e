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
from ._sensors import _quantise, _sensor_step

__all__ = ["OUT_COLUMNS"]

#: Columns of the loops' output array, in order.
OUT_COLUMNS = ("y", "pa", "pb", "u", "uc", "fault", "true_y", "true_v", "true_a",
               "true_pa", "true_pb", "true_friction", "friction_estimate")

register_jitable(valve_deadzone)
register_jitable(_quantise)
register_jitable(_sensor_step)


@register_jitable
def _sense(first, x, noise_row, sp, st):
    """Raw measurements (ym, pam, pbm) and controller signals (yc, vc, pΔ) of state ``x``.

    ``noise_row`` is this sample's (y [m], pa [Pa], pb [Pa]) noise; ``sp``/``st`` as for
    `_sensor_step` (``st`` updated in place).
    """
    ym = _quantise(x[0] + noise_row[0], sp[7])
    pam = _quantise(x[2] + noise_row[1], sp[8])
    pbm = _quantise(x[3] + noise_row[2], sp[8])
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
def _record(row, ym, pam, pbm, u, uc, fault, x, acc, fa, f_hat):
    """Write one output row (`OUT_COLUMNS`)."""
    row[0] = ym
    row[1] = pam
    row[2] = pbm
    row[3] = u
    row[4] = uc
    row[5] = 1.0 if fault != 0 else 0.0
    row[6] = x[0]
    row[7] = x[1]
    row[8] = acc
    row[9] = x[2]
    row[10] = x[3]
    row[11] = fa
    row[12] = f_hat
