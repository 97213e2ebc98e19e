"""The whole closed loop (sensors, cascade controller, friction feed-forward, valve, plant) in
one numba kernel — the rig's fast path.

It compiles the same pure functions the Python loop runs (`frictionnet.control.cascade_step`,
`frictionnet.estimators.network_forward`, the period pieces of `_loop`, the plant of
`_plant`); the friction right-hand side is a first-class argument (`FRICTION_RHS_TYPE`), so the
kernel is compiled once per installation and cached on disk for every friction model
(`frictionnet.rig._jit.CachedKernel`: numba's cache sees changes to this file only, so it
keeps a digest of every source the kernel inlines and drops a stale cache).
"""

from __future__ import annotations

import math

import numpy as np
from numba import types
from numba.extending import register_jitable

from ..control import LAW_PARAMS, cascade_law, cascade_step, deadzone_compensation
from ..estimators import network_forward
from ._friction import FRICTION_RHS_TYPE
from ._jit import CachedKernel
from ._loop import OUT_COLUMNS, _record, _sense, _valve_opening
from ._plant import _plant_period

__all__ = ["kernel", "OUT_COLUMNS"]

_AREA = LAW_PARAMS.index("area_m2")

for _fn in (cascade_law, deadzone_compensation, cascade_step, network_forward):
    register_jitable(_fn)

_f8 = types.float64
_i8 = types.int64
_vec = types.Array(_f8, 1, "C")
_ro_vec = types.Array(_f8, 1, "C", readonly=True)
_ro_ivec = types.Array(_i8, 1, "C", readonly=True)
_mat = types.Array(_f8, 2, "C")

_SIGNATURE = _i8(
    _i8, _i8, _f8,                          # n samples, sub-steps per period, sub-step [s]
    _vec, FRICTION_RHS_TYPE, _vec,          # plant params, friction rhs, friction params
    _vec, _mat, _vec, _vec,                 # state (in/out), noise, sensor config, sensor state
    _mat, types.UniTuple(_f8, len(LAW_PARAMS)),  # (yd, vd, ad) per sample, law params
    types.UniTuple(_f8, 4), _vec,           # dead-zone compensation, valve card (ce, cd, umax)
    _i8, _ro_vec, _ro_ivec, _ro_ivec,       # estimator mode, weights, arch, input codes
    _vec, _vec, _vec,                       # network inputs and scratch, delay line
    _f8, _mat,                              # |y| limit, output (len(OUT_COLUMNS), n)
)


def _closed_loop(n, n_sub, dt, pp, fric, fp, x, noise, sp, st, ref, law, dz, valve, mode, w,
                 arch, codes, xin, buf, delay, y_limit, out):
    """Run ``n`` control periods; returns −1, or the index of the sample at which the
    true state stopped being finite or left |y| < y_limit (rows from there on are unset).
    """
    area = law[_AREA]
    n_in = codes.size
    p_dd = 0.0
    first = True
    # n_sub typed int64 (a literal 0 would compile a second specialisation of the plant)
    ok, acc, fa = _plant_period(x, 0.0, dt, np.int64(0), pp, fric, fp, y_limit)
    for k in range(n):
        ym, pam, pbm, yc, vc, p_delta = _sense(k == 0, x, noise[k, 0], noise[k, 1],
                                                      noise[k, 2], sp, st)
        f_hat = 0.0
        if mode == 1:
            for i in range(n_in):
                c = codes[i]
                xin[i] = area * p_delta if c == 0 else (vc if c == 1 else yc)
            f_hat = network_forward(xin, w, arch, buf)
        elif mode == 2:
            f_hat = fa
        u, uc, p_dd, first, fault = cascade_step(ref[k, 0], ref[k, 1], ref[k, 2], yc, vc,
                                                 p_delta, p_dd, first, f_hat, law, dz)
        if fault != 0 and not math.isfinite(f_hat):  # as ControlOutput: non-finite -> 0
            f_hat = 0.0
        ue = _valve_opening(uc, valve, delay, k)
        _record(out, k, ym, pam, pbm, u, uc, fault, x, acc, fa, f_hat)
        if k + 1 < n:
            ok, acc, fa = _plant_period(x, ue, dt, n_sub, pp, fric, fp, y_limit)
            if not ok:
                return k + 1
    return -1


_DEPENDENCIES = ("control/_law.py", "estimators/_netspec.py", "rig/_friction.py",
                 "rig/_plant.py", "rig/_sensors.py", "rig/_loop.py", "rig/_log.py",
                 "rig/_kernel.py", "rig/_jit.py")

#: The compiled `_closed_loop` (compiled or loaded from numba's disk cache on first use).
kernel = CachedKernel(_closed_loop, _SIGNATURE, dependencies=_DEPENDENCIES,
                      name="_kernel.closed_loop")
