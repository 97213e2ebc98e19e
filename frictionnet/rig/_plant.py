"""The rig's plant (SPEC §2): mechanics, chamber pressures, valve flow and the optional valve
spool, integrated by fixed-step RK4. Two hydraulic models share one state layout: the
two-chamber model (default) and the paper's load-pressure model (Eq. 1–4). All functions are
numba-compiled and cached once per installation (`frictionnet.rig._jit.CachedKernel`); the
friction right-hand side is passed in as a function (`FrictionModel`), a built-in model's is
run inline (`plant_period_builtin`, the Python loop's step for it).

Only the RK4 step and the right-hand side are inlined by numba (``inline="always"``, which
copies the callee's IR at every call site and makes typing superlinear in the copies); the
integration loop is one compiled function per friction model and the small helpers are plain
calls that LLVM inlines, so an empty cache compiles the closed loop in seconds.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import types
from numba.extending import overload
from scipy.linalg import expm

from ..params import CylinderParams, ValveParams
from ._friction import (
    FRICTION_RHS_TYPE,
    _compiled,
    _lugre_params,
    _lugre_rhs,
    _stribeck_params,
    _stribeck_rhs,
)
from ._jit import CachedKernel

__all__ = ["SQRT_LINEAR_BELOW_PA", "HYDRAULICS", "STATE_SIZE", "plant_params",
           "spool_mean_opening", "spool_preroll", "plant_period",
           "plant_period_builtin"]

#: Length of the plant state (y, ẏ, pa, pb, z, xv, ẋv).
STATE_SIZE = 7
#: Index of the spool block in the plant parameters: order, then exp(A·dt/2) and exp(A·dt)
#: row-major (2×2 each).
_SPOOL = 11
#: Index of 1/M [1/kg] (the acceleration multiplies by it rather than dividing by M).
_INV_MASS = 20
#: Index of the friction code: 1 LuGre, 2 static Stribeck (their right-hand sides compiled
#: into the plant), 0 any other model (called through its first-class function).
_FRICTION = 21


#: Below this pressure drop [Pa] the valve's √Δp is replaced by the linear secant Δp/√d0.
SQRT_LINEAR_BELOW_PA = 1e4

#: Hydraulic model name -> code used by the compiled functions.
HYDRAULICS = {"two-chamber": 0, "load-pressure": 1}

_SQRT2 = math.sqrt(2.0)


def spool_transition(valve: ValveParams, t_s: float) -> np.ndarray:
    """exp(A·t) of the spool's error dynamics (2×2) for ``valve`` over ``t_s`` [s].

    Order 1: ``[[exp(−ωv·t), 0], [0, 0]]`` (ẋv is not a state); order 2: the matrix
    exponential of ``A = [[0, 1], [−ωv², −2ζωv]]``; order 0: zeros (unused).
    """
    order = valve.spool_order
    if order == 0:
        return np.zeros((2, 2))
    w = float(valve.spool_bandwidth_rad_per_s)
    if order == 1:
        return np.array([[math.exp(-w * t_s), 0.0], [0.0, 0.0]])
    zeta = float(valve.spool_damping)
    return expm(np.array([[0.0, 1.0], [-w * w, -2.0 * zeta * w]]) * t_s)


def plant_params(cylinder: CylinderParams, hydraulics: str,
                 valve: ValveParams | None = None, substep_s: float = 1e-4,
                 friction: object = None) -> np.ndarray:
    """Pack the plant parameters for the compiled functions (float64 array).

    ``valve`` (spool dynamics) and ``substep_s`` (the RK4 step [s], for the spool's exact
    transition) matter only for a valve with ``spool_order`` > 0. ``friction``: the model
    whose right-hand side the plant will be given; a built-in one (LuGre, static Stribeck)
    is run inline (the same function, no call through a pointer).
    """
    c = cylinder
    head = [c.mass_kg, c.area_m2, c.volume_m3, c.bulk_modulus_Pa,
            c.supply_pressure_Pa, c.return_pressure_Pa, c.valve_gain,
            c.leakage_m3_per_s_Pa, c.load_force_N, float(HYDRAULICS[hydraulics]),
            SQRT_LINEAR_BELOW_PA]
    order = 0 if valve is None else valve.spool_order
    spool = [float(order)]
    for t in (0.5 * substep_s, substep_s):
        spool += (spool_transition(valve, t).ravel().tolist() if order
                  else [0.0, 0.0, 0.0, 0.0])
    return np.array(head + spool + [1.0 / c.mass_kg, _friction_code(friction)],
                    dtype=np.float64)


def _friction_code(friction: object) -> float:
    rhs = getattr(friction, "rhs", None)
    return 1.0 if rhs is _compiled("_lugre_rhs") else 2.0 if rhs is _compiled("_stribeck_rhs") \
        else 0.0


@numba.njit
def _signed_sqrt(d, d0):
    """sign(d)·√|d|, linear (d/√d0) for |d| < d0."""
    if d >= d0:
        return math.sqrt(d)
    if d <= -d0:
        return -math.sqrt(-d)
    return d / math.sqrt(d0)


_compiled("_lugre_rhs")      # compiles `_friction._stribeck`, which both right-hand sides call
_lugre_inline = numba.njit(inline="always")(_lugre_rhs)
_stribeck_inline = numba.njit(inline="always")(_stribeck_rhs)
_lugre_args = numba.njit(inline="always")(_lugre_params)
_stribeck_args = numba.njit(inline="always")(_stribeck_params)


@numba.njit(inline="always")
def _params_tuple(pp):
    """The plant parameters as a tuple of floats: the integration loop then holds no array
    (numba counts references to arrays, an atomic operation at each use of one).
    """
    return (pp[0], pp[1], pp[2], pp[3], pp[4], pp[5], pp[6], pp[7], pp[8], pp[9], pp[10],
            pp[11], pp[12], pp[13], pp[14], pp[15], pp[16], pp[17], pp[18], pp[19], pp[20],
            pp[21])


def _friction(fric, v, z, f_applied, fp):
    """``fric(v, z, f_applied, fp)``: a compiled right-hand side (a built-in model's, its
    parameters a tuple) or a first-class function; with ``fric`` None (compiled for the
    built-in models only, see `plant_period_builtin`) never reached.
    """


@overload(_friction, inline="always")
def _friction_impl(fric, v, z, f_applied, fp):
    if isinstance(fric, types.NoneType):
        return lambda fric, v, z, f_applied, fp: (math.nan, math.nan)
    return lambda fric, v, z, f_applied, fp: fric(v, z, f_applied, fp)


@numba.njit(inline="always")
def _mechanics(v, pa, pb, z, pp, fric, fp):
    """(acceleration [m/s²], friction FA [N], dz/dt) of the piston (independent of the valve)."""
    f_applied = pp[1] * (pa - pb) - pp[8]
    fa, dz = _friction(fric, v, z, f_applied, fp)
    return (f_applied - fa) * pp[_INV_MASS], fa, dz


@numba.njit(inline="always")
def _rhs(y, v, pa, pb, z, ue, pp, fric, fp):
    """Time derivatives of the state; also returns the friction force FA [N]."""
    area, volume, beta = pp[1], pp[2], pp[3]
    ps, p0, ks, cl, d0 = pp[4], pp[5], pp[6], pp[7], pp[10]
    acc, fa, dz = _mechanics(v, pa, pb, z, pp, fric, fp)
    ql = cl * (pa - pb)
    if pp[9] < 0.5:  # two chambers
        va = 0.5 * volume + area * y
        vb = 0.5 * volume - area * y
        k = _SQRT2 * ks * ue
        if ue >= 0.0:
            qa = k * _signed_sqrt(ps - pa, d0)
            qb = k * _signed_sqrt(pb - p0, d0)
        else:
            qa = k * _signed_sqrt(pa - p0, d0)
            qb = k * _signed_sqrt(ps - pb, d0)
        dpa = beta / va * (qa - area * v - ql)
        dpb = beta / vb * (-qb + area * v + ql)
    else:  # the paper's load-pressure model
        pd = pa - pb
        half = 0.5 * volume
        ay = area * y
        f_y = beta * volume / (half * half - ay * ay)
        if ue >= 0.0:
            g = _signed_sqrt(ps - p0 - pd, d0)
        else:
            g = _signed_sqrt(ps - p0 + pd, d0)
        dpd = f_y * (-area * v + ks * g * ue - ql)
        dpa = 0.5 * dpd
        dpb = -0.5 * dpd
    return v, acc, dpa, dpb, dz, fa


@numba.njit
def _advance(x, ue, dt, n_sub, pp, fric, fp):
    """Advance the state array ``x`` in place by ``n_sub`` RK4 steps of ``dt`` at command ue.

    The valve opening the flow sees is ue itself (ideal valve) or the spool position, whose
    exact path the stages read (docs/SPEC.md §2, *valve spool*). A built-in friction model
    (``pp``'s friction code) runs inline, its parameters a tuple; any other through ``fric``.
    """
    c = _params_tuple(pp)
    s = (x[0], x[1], x[2], x[3], x[4], x[5], x[6])
    code = c[_FRICTION]
    if code == 1.0:
        s = _substeps_lugre(s, ue, dt, n_sub, c, fp)
    elif code == 2.0:
        s = _substeps_stribeck(s, ue, dt, n_sub, c, fp)
    else:
        s = _substeps_any(s, ue, dt, n_sub, c, fric, fp)
    for i in range(5):
        x[i] = s[i]
    if c[_SPOOL] > 0.5:
        x[5] = s[5]
        x[6] = s[6]


# One compiled function per friction model (numba types each once; the right-hand side is
# inlined in each): the built-in models' run with their parameters as a tuple, any other
# through its first-class function.
@numba.njit
def _substeps_lugre(s, ue, dt, n_sub, pp, fp):
    return _substeps(s, ue, dt, n_sub, pp, _lugre_inline, _lugre_args(fp))


@numba.njit
def _substeps_stribeck(s, ue, dt, n_sub, pp, fp):
    return _substeps(s, ue, dt, n_sub, pp, _stribeck_inline, _stribeck_args(fp))


@numba.njit
def _substeps_any(s, ue, dt, n_sub, pp, fric, fp):
    return _substeps(s, ue, dt, n_sub, pp, fric, fp)


@numba.njit(inline="always")
def _substeps(s, ue, dt, n_sub, pp, fric, fp):
    """``n_sub`` RK4 steps of ``dt`` at command ue from the state tuple ``s``; returns the new
    state tuple (the spool's entries unchanged for an ideal valve).
    """
    y, v, pa, pb, z, xv, xvd = s
    spool = pp[_SPOOL] > 0.5
    o1 = oh = o4 = ue  # an ideal valve: the stages see ue itself
    for _ in range(n_sub):
        if spool:  # the stages see the spool's path: start, middle, end of the sub-step
            o1 = xv
            oh, xv, xvd = _spool_step(xv, xvd, ue, pp)
            o4 = xv
        y, v, pa, pb, z = _rk4_step(y, v, pa, pb, z, o1, oh, o4, dt, pp, fric, fp)
    return y, v, pa, pb, z, xv, xvd


@numba.njit(inline="always")
def _rk4_step(y, v, pa, pb, z, u1, uh, u4, dt, pp, fric, fp):
    """One RK4 step of ``dt`` of the plant; the valve opening is u1 at the step's start, uh
    at its middle and u4 at its end (all ue for an ideal valve, the spool's path otherwise).
    """
    h = 0.5 * dt
    c = dt / 6.0
    k1y, k1v, k1a, k1b, k1z, _f = _rhs(y, v, pa, pb, z, u1, pp, fric, fp)
    k2y, k2v, k2a, k2b, k2z, _f = _rhs(y + h * k1y, v + h * k1v, pa + h * k1a,
                                       pb + h * k1b, z + h * k1z, uh, pp, fric, fp)
    k3y, k3v, k3a, k3b, k3z, _f = _rhs(y + h * k2y, v + h * k2v, pa + h * k2a,
                                       pb + h * k2b, z + h * k2z, uh, pp, fric, fp)
    k4y, k4v, k4a, k4b, k4z, _f = _rhs(y + dt * k3y, v + dt * k3v, pa + dt * k3a,
                                       pb + dt * k3b, z + dt * k3z, u4, pp, fric, fp)
    return (y + c * (k1y + 2.0 * (k2y + k3y) + k4y), v + c * (k1v + 2.0 * (k2v + k3v) + k4v),
            pa + c * (k1a + 2.0 * (k2a + k3a) + k4a), pb + c * (k1b + 2.0 * (k2b + k3b) + k4b),
            z + c * (k1z + 2.0 * (k2z + k3z) + k4z))


@numba.njit(inline="always")
def _spool_step(xv, xvd, ue, pp):
    """One RK4 sub-step of the spool at command ue (exact transition): the opening at the
    half step, then the position and velocity at its end.
    """
    e = xv - ue
    oh = ue + (pp[_SPOOL + 1] * e + pp[_SPOOL + 2] * xvd)
    return (oh, ue + (pp[_SPOOL + 5] * e + pp[_SPOOL + 6] * xvd),
            pp[_SPOOL + 7] * e + pp[_SPOOL + 8] * xvd)


@numba.njit
def spool_preroll(x, ue_history, n_sub, pp):
    """Run the spool alone (x[5], x[6]) through the commands ``ue_history``, one period
    each (a window's start state: the spool is a linear filter of past commands).
    """
    if pp[_SPOOL] < 0.5:
        return
    xv, xvd = x[5], x[6]
    for k in range(ue_history.size):
        for _ in range(n_sub):
            _oh, xv, xvd = _spool_step(xv, xvd, ue_history[k], pp)
    x[5] = xv
    x[6] = xvd


@numba.njit(cache=True)
def _spool_mean_opening(ue, n_sub, pp):
    """Mean valve opening over each period [V] when the command ue[k] is held over it (the
    spool from rest at ue[0]; Simpson's rule on each sub-step, as RK4 samples it).
    """
    out = np.empty(ue.size)
    xv, xvd = ue[0], 0.0
    for k in range(ue.size):
        acc = 0.0
        for _ in range(n_sub):
            o1 = xv
            oh, xv, xvd = _spool_step(xv, xvd, ue[k], pp)
            acc += (o1 + 4.0 * oh + xv) / 6.0
        out[k] = acc / n_sub
    return out


def spool_mean_opening(ue_V: np.ndarray, valve: ValveParams, ts_s: float,
                       substep_s: float = 1e-4) -> np.ndarray:
    """Mean opening per sample period [V] of a valve with spool dynamics driven by the held
    command ``ue_V``: what the chamber flows see.

    Parameters
    ----------
    ue_V : ndarray
        The valve opening held over each period [V] (after saturation and dead zone).
    valve : ValveParams
        The valve (``spool_order``, bandwidth, damping).
    ts_s : float
        Sample period [s].
    substep_s : float
        Longest integration sub-step [s].

    Returns
    -------
    ndarray
        The mean spool opening over each period [V] (``ue_V`` itself, not a copy, for
        ``spool_order`` 0).
    """
    ue = np.ascontiguousarray(ue_V, dtype=np.float64)
    if valve.spool_order == 0 or ue.size == 0:
        return ue
    n_sub = max(1, math.ceil(ts_s / substep_s - 1e-9))
    pp = plant_params(CylinderParams(), "two-chamber", valve, substep_s=ts_s / n_sub)
    return _spool_mean_opening(ue, n_sub, pp)


@numba.njit
def _truth(x, pp, fric, fp):
    """(acceleration [m/s²], friction [N]) of state ``x`` (independent of the valve)."""
    c = _params_tuple(pp)
    code = c[_FRICTION]
    if code == 1.0:
        r = _mechanics(x[1], x[2], x[3], x[4], c, _lugre_inline, _lugre_args(fp))
    elif code == 2.0:
        r = _mechanics(x[1], x[2], x[3], x[4], c, _stribeck_inline, _stribeck_args(fp))
    else:
        r = _mechanics(x[1], x[2], x[3], x[4], c, fric, fp)
    return r[0], r[1]


@numba.njit
def _plant_period(x, ue, dt, n_sub, pp, fric, fp, y_limit):
    """Generic runner's per-period call: advance, then return (ok, acc, friction) of the
    new state; ``ok`` is False when the state is not finite or |y| ≥ y_limit.
    """
    if n_sub > 0:
        _advance(x, ue, dt, n_sub, pp, fric, fp)
    ok = True
    for i in range(x.size):
        if not math.isfinite(x[i]):
            ok = False
    if ok and abs(x[0]) >= y_limit:
        ok = False
    if not ok:
        return False, 0.0, 0.0
    acc, fa = _truth(x, pp, fric, fp)
    return True, acc, fa


_vec = types.Array(types.float64, 1, "C")
#: `_plant_period` compiled for the Python loop (the closed-loop kernel inlines its own).
plant_period = CachedKernel(
    _plant_period.py_func,
    types.Tuple((types.boolean, types.float64, types.float64))(
        _vec, types.float64, types.float64, types.int64, _vec, FRICTION_RHS_TYPE, _vec,
        types.float64),
    dependencies=("rig/_plant.py", "rig/_friction.py", "rig/_jit.py"), name="_plant.period")


def _plant_period_builtin(x, ue, dt, n_sub, pp, fp, y_limit):
    """`_plant_period` for a built-in friction model (``pp``'s friction code 1 or 2: its
    right-hand side inlined); no friction function crosses the Python boundary, which costs
    a conversion of ~0.1 ms per call (the Python loop calls once per control period).
    """
    return _plant_period(x, ue, dt, n_sub, pp, None, fp, y_limit)


#: `plant_period` for the built-in friction models (LuGre, static Stribeck).
plant_period_builtin = CachedKernel(
    _plant_period_builtin,
    types.Tuple((types.boolean, types.float64, types.float64))(
        _vec, types.float64, types.float64, types.int64, _vec, _vec, types.float64),
    dependencies=("rig/_plant.py", "rig/_friction.py", "rig/_jit.py"),
    name="_plant.period_builtin")
