"""Open-loop replay of a logged valve opening on the rig's plant, over short windows.

Used to validate an identified twin and to refine it by simulation error: each window
starts from a logged state and the command is applied with a zero-order hold, integrated by
the rig's own RK4 plant (`frictionnet.rig._plant`, ⌈ts/0.1 ms⌉ sub-steps per sample,
two-chamber model), through the valve's spool dynamics when it has them (the spool starts
each window where the preceding commands left it). The kernel is compiled once per
installation (`frictionnet.rig._jit.CachedKernel`: an explicit signature with the friction
right-hand side as a first-class function, numba's disk cache).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import types

from ..errors import ParameterError
from ..params import CylinderParams, ValveParams, positive_number
from ._friction import FRICTION_RHS_TYPE
from ._jit import CachedKernel
from ._plant import _advance, plant_params, spool_preroll

__all__ = ["replay_open_loop"]

#: RK4 sub-step bound [s], as in the closed-loop runner.
_MAX_SUBSTEP_S = 1e-4

#: Periods of command history run through the spool before each window.
_SPOOL_PREROLL = 500


def _replay(x0, starts, ue, n_steps, dt, n_sub, pp, fric, fp, out):
    x = np.zeros(7)  # y, ẏ, pa, pb, z, spool position, spool velocity
    for w in range(starts.size):
        for i in range(5):
            x[i] = x0[w, i]
        s = starts[w]
        # the spool (if any) is a linear filter of the past commands: its start state is
        # the response to the preceding ones, from rest
        s0 = max(0, s - _SPOOL_PREROLL)
        x[5] = ue[s0]
        x[6] = 0.0
        spool_preroll(x, ue[s0:s], n_sub, pp)
        for k in range(n_steps):
            for i in range(4):
                out[w, k, i] = x[i]
            if k + 1 < n_steps:
                _advance(x, ue[s + k], dt, n_sub, pp, fric, fp)
                ok = True
                for i in range(5):
                    if not math.isfinite(x[i]):
                        ok = False
                if not ok:
                    for j in range(k + 1, n_steps):
                        for i in range(4):
                            out[w, j, i] = np.nan
                    break


_f8 = types.float64
_i8 = types.int64
_SIGNATURE = types.none(
    types.Array(_f8, 2, "C"), types.Array(_i8, 1, "C"), types.Array(_f8, 1, "C"),  # x0, starts, ue
    _i8, _f8, _i8,                                  # samples per window, sub-step [s], sub-steps
    types.Array(_f8, 1, "C"), FRICTION_RHS_TYPE, types.Array(_f8, 1, "C"),  # plant, friction
    types.Array(_f8, 3, "C"),                       # out (windows, samples, 4)
)
_kernel = CachedKernel(_replay, _SIGNATURE, name="_replay.replay",
                       dependencies=("rig/_replay.py", "rig/_plant.py", "rig/_friction.py",
                                     "rig/_jit.py"))


def replay_open_loop(*, cylinder: CylinderParams, friction: Any, x0: np.ndarray,
                     starts: np.ndarray, ue_V: np.ndarray, n_steps: int, ts_s: float,
                     substeps: int | None = None, valve: ValveParams | None = None
                     ) -> np.ndarray:
    """Replay the valve opening ue on the plant over windows, each from its own state.

    Parameters
    ----------
    cylinder : CylinderParams
        Plant parameters (two-chamber hydraulics).
    friction : FrictionModel
        Friction model (``rhs``, ``params_array()``).
    x0 : ndarray, shape (n_windows, 5)
        Start state of each window: y [m], ẏ [m/s], pa [Pa], pb [Pa], friction state z.
    starts : ndarray of int, shape (n_windows,)
        Sample index at which each window starts.
    ue_V : ndarray
        Effective valve opening per sample [V] (after saturation and dead zone), held over
        [t_k, t_k+1].
    n_steps : int
        Samples per window.
    ts_s : float
        Sample period [s].
    substeps : int, optional
        RK4 steps per sample; default ⌈ts/0.1 ms⌉.
    valve : ValveParams, optional
        The valve, for its spool dynamics (``spool_order`` > 0); None or ``spool_order`` 0:
        the flow follows ue at once.

    Returns
    -------
    ndarray, shape (n_windows, n_steps, 4)
        y, ẏ, pa, pb at each sample of each window (NaN after a divergence).
    """
    starts = np.ascontiguousarray(starts, dtype=np.int64)
    x0 = np.ascontiguousarray(x0, dtype=np.float64)
    ue = np.ascontiguousarray(ue_V, dtype=np.float64)
    if x0.shape != (starts.size, 5):
        raise ParameterError("x0", f"expected shape ({starts.size}, 5), got {x0.shape}")
    if n_steps < 1 or (starts.size and (starts.min() < 0 or starts.max() + n_steps > ue.size)):
        raise ParameterError("starts", "windows must lie inside the command array")
    ts_s = positive_number("ts_s", ts_s)
    n_sub = substeps or max(1, math.ceil(ts_s / _MAX_SUBSTEP_S - 1e-9))
    pp = plant_params(cylinder, "two-chamber", valve, substep_s=ts_s / n_sub,
                      friction=friction)
    fp = np.ascontiguousarray(friction.params_array(), dtype=np.float64)
    out = np.full((starts.size, int(n_steps), 4), np.nan)
    _kernel()(x0, starts, ue, int(n_steps), ts_s / n_sub, int(n_sub), pp, friction.rhs, fp, out)
    return out
