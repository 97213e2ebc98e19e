"""The whole closed loop (sensors, cascade controller, friction feed-forward, valve, plant) in
one numba kernel — the rig's fast path.

It compiles the *same* pure functions the real-time `CascadeController` runs in Python
(`control._law.cascade_law`, `deadzone_compensation`, `valve_deadzone` and
`_network_math.network_forward`) and the sensor helpers of `_sensors`; nothing of the law is
re-written here. The kernel has an explicit signature in which the friction right-hand side
is a first-class function (`FRICTION_RHS_TYPE`), so it is compiled once and cached on disk
(``cache=True``) for every friction model, built-in or user-written.

numba's cache is invalidated only by changes to *this* file, not to the functions it
inlines; `kernel` therefore keeps a digest of all the sources it depends on next to the
cache and drops a stale cache before compiling.
"""

from __future__ import annotations

import hashlib
import math
import threading
from pathlib import Path
from typing import Any

import numba
from numba import types

from .._network_math import network_forward
from ..control._law import LAW_PARAMS, cascade_law, deadzone_compensation, valve_deadzone
from ._friction import FRICTION_RHS_TYPE
from ._plant import _advance, _truth
from ._sensors import _quantise, _sensor_step

_AREA = LAW_PARAMS.index("area_m2")

# estimator modes of the kernel
EST_NONE, EST_NETWORK, EST_ORACLE = 0, 1, 2

# columns of the kernel's output array
OUT_COLUMNS = ("y", "pa", "pb", "u", "uc", "fault", "true_y", "true_v", "true_a",
               "true_pa", "true_pb", "true_friction", "friction_estimate")

_jit = numba.njit(cache=True)
_cascade_law = _jit(cascade_law)
_deadzone_compensation = _jit(deadzone_compensation)
_valve_deadzone = _jit(valve_deadzone)
_network_forward = _jit(network_forward)
_quantise_nb = _jit(_quantise)
_sensor_step_nb = _jit(_sensor_step)

_f8 = types.float64
_i8 = types.int64
_vec = types.Array(_f8, 1, "C")
_mat = types.Array(_f8, 2, "C")
_ro_mat = types.Array(_f8, 2, "C", readonly=True)

_SIGNATURE = _i8(
    _i8, _i8, _f8,                          # n samples, sub-steps per period, sub-step [s]
    _vec, FRICTION_RHS_TYPE, _vec,          # plant params, friction rhs, friction params
    _vec, _mat, _vec, _vec,                 # state (in/out), noise, sensor config, sensor state
    _mat, types.UniTuple(_f8, len(LAW_PARAMS)), _vec,  # (yd, vd, ad), law params, dead zone
    _vec, _i8, _vec, _f8,                   # valve (ce, cd, u_max), estimator mode, weights,
                                            # |y| limit
    _mat,                                   # output (n, len(OUT_COLUMNS))
)


def _closed_loop(n, n_sub, dt, pp, fric, fp, x, noise, sp, st, ref, law, dzp, valve, mode, w,
                y_limit, out):
    """Run ``n`` control periods; returns −1, or the index of the sample at which the
    true state stopped being finite or left |y| < y_limit (rows from there on are unset).
    """
    area = law[_AREA]
    ce, cd, lc, u_max = dzp[0], dzp[1], dzp[2], dzp[3]
    v_ce, v_cd, v_umax = valve[0], valve[1], valve[2]
    qy, qp = sp[7], sp[8]
    p_dd_prev = 0.0
    first = True
    for k in range(n):
        y, v, pa, pb = x[0], x[1], x[2], x[3]
        acc, fa = _truth(x, pp, fric, fp)
        # sensors
        ym = _quantise_nb(y + noise[k, 0], qy)
        pam = _quantise_nb(pa + noise[k, 1], qp)
        pbm = _quantise_nb(pb + noise[k, 2], qp)
        yc, vc, p_delta = _sensor_step_nb(k == 0, ym, pam, pbm, sp, st)
        # controller (CascadeController.step, compiled)
        f_hat = 0.0
        if mode == EST_NETWORK:
            f_hat = _network_forward(area * p_delta, vc, w)
        elif mode == EST_ORACLE:
            f_hat = fa
        u, p_dd, fault = _cascade_law(ref[k, 0], ref[k, 1], ref[k, 2], yc, vc, p_delta,
                                      p_dd_prev, first, f_hat, law)
        if fault == 0:
            p_dd_prev = p_dd
            first = False
            uc = _deadzone_compensation(u, ce, cd, lc, u_max)
        else:
            first = True
            uc = 0.0
        # valve card: saturation, dead zone
        ucs = min(max(uc, -v_umax), v_umax)
        ue = _valve_deadzone(ucs, v_ce, v_cd)
        row = out[k]
        row[0] = ym
        row[1] = pam
        row[2] = pbm
        row[3] = u
        row[4] = uc
        row[5] = 1.0 if fault != 0 else 0.0
        row[6] = y
        row[7] = v
        row[8] = acc
        row[9] = pa
        row[10] = pb
        row[11] = fa
        row[12] = f_hat
        if k + 1 < n:
            _advance(x, ue, dt, n_sub, pp, fric, fp)
            bad = abs(x[0]) >= y_limit
            for i in range(5):
                if not math.isfinite(x[i]):
                    bad = True
            if bad:
                return k + 1
    return -1


_DEPENDENCIES = ("control/_law.py", "_network_math.py", "rig/_friction.py", "rig/_plant.py",
                 "rig/_sensors.py", "rig/_kernel.py")
_LOCK = threading.Lock()
_KERNEL: list[Any] = []


def _digest() -> str:
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256(numba.__version__.encode())
    for rel in _DEPENDENCIES:
        h.update((root / rel).read_bytes())
    return h.hexdigest()


def kernel() -> Any:
    """The compiled `_closed_loop` (compiled or loaded from numba's disk cache on first use)."""
    with _LOCK:
        if not _KERNEL:
            disp = numba.njit(cache=True)(_closed_loop)
            cache = getattr(disp, "_cache", None)
            cache_dir = getattr(cache, "cache_path", None)  # numba's chosen cache folder
            stamp = Path(cache_dir or ".") / "_kernel.closed_loop.deps"
            digest = _digest()
            try:
                stale = stamp.read_text() != digest
            except OSError:
                stale = True
            if stale and cache is not None:
                cache.flush()  # drop every cached overload of the kernel
            disp.compile(_SIGNATURE)
            disp.disable_compile()
            if stale and cache_dir:
                try:
                    stamp.write_text(digest)
                except OSError:  # read-only cache folder: recompile next time, still correct
                    pass
            _KERNEL.append(disp)
        return _KERNEL[0]
