"""Pure scalar control-law functions (SPEC §3), written once.

They use only the ``math`` module and float arithmetic, so the same source runs in a
Python real-time loop (via `CascadeController`) and, compiled with numba, inside the
simulated rig's closed-loop kernel. `cascade_step` is the controller's whole period (law,
fault handling, dead-zone compensation); it calls only the other functions of this module,
so a compiler that is told about them (``numba.extending.register_jitable`` in the rig)
compiles the very source the real-time controller runs.
"""

from __future__ import annotations

from math import isfinite, sqrt

__all__ = ["LAW_PARAMS", "FAULT_NONE", "FAULT_MEASUREMENT", "FAULT_ESTIMATE", "cascade_law",
           "cascade_step", "deadzone_compensation", "valve_deadzone"]

# Order of the values in the ``params`` tuple of `cascade_law` (see `CascadeController`).
LAW_PARAMS = (
    "mass_kg",
    "area_m2",
    "volume_m3",
    "bulk_modulus_Pa",
    "supply_pressure_Pa",
    "valve_gain",
    "kp_per_s",
    "kd_N_s_per_m",
    "lambda_per_s",
    "ts_s",
    "y_clamp_m",
    "eps_p_Pa",
    "u_max_V",
    "y_fault_m",
    "p_fault_Pa",
    "v_fault_m_per_s",
)

FAULT_NONE = 0
FAULT_MEASUREMENT = 1  # NaN/inf or out-of-range position / pressure / velocity
FAULT_ESTIMATE = 2  # friction estimate not finite


def cascade_law(yd, vd, ad, y, v, p_delta, p_delta_d_prev, first_step, f_hat, params):
    """One step of the cascade controller, Eq. 7–9 (before dead-zone compensation).

    Parameters
    ----------
    yd, vd, ad : float
        Desired position [m], velocity [m/s] and acceleration [m/s²].
    y, v : float
        Measured position [m] and velocity [m/s].
    p_delta : float
        Measured load pressure pa − pb [Pa].
    p_delta_d_prev : float
        Desired load pressure of the previous step [Pa].
    first_step : bool
        True on the first step (ṗΔd is then taken as 0).
    f_hat : float
        Friction estimate F̂A [N] (0 for plain CC).
    params : tuple of float
        Values in the order of ``LAW_PARAMS``.

    Returns
    -------
    u : float
        Valve command before dead-zone compensation, saturated to ±u_max [V].
    p_delta_d : float
        Desired load pressure of this step [Pa] (pass back as ``p_delta_d_prev``).
    fault : int
        0 when healthy; `FAULT_MEASUREMENT` or `FAULT_ESTIMATE` when the command was forced
        to 0 V because an input was unusable. ``p_delta_d`` is then the previous value.
    """
    (mass, area, volume, beta, ps, ks, kp, kd, lam, ts,
     y_clamp, eps_p, u_max, y_fault, p_fault, v_fault) = params
    # all six finite: x − x is 0.0 for a finite x and NaN for ±inf or NaN (no overflow)
    if not ((y - y) + (v - v) + (p_delta - p_delta) + (yd - yd) + (vd - vd) + (ad - ad)
            == 0.0):
        return 0.0, p_delta_d_prev, FAULT_MEASUREMENT
    if abs(y) > y_fault or abs(p_delta) > p_fault or abs(v) > v_fault:
        return 0.0, p_delta_d_prev, FAULT_MEASUREMENT
    if not isfinite(f_hat):
        return 0.0, p_delta_d_prev, FAULT_ESTIMATE
    # mechanical subsystem: Slotine–Li (Eq. 5–7)
    e = y - yd
    ar = ad - lam * (v - vd)
    s = (v - vd) + lam * e
    p_delta_d = (mass * ar + f_hat - kd * s) / area
    dp_delta_d = 0.0 if first_step else (p_delta_d - p_delta_d_prev) / ts
    # hydraulic subsystem: inverse pressure dynamics (Eq. 8–9), f(y) guarded at the ends
    yc = y                           # min(max(y, -y_clamp), y_clamp), without the calls
    if yc < -y_clamp:
        yc = -y_clamp
    elif yc > y_clamp:
        yc = y_clamp
    half_v = 0.5 * volume
    ay = area * yc
    f_y = beta * volume / (half_v * half_v - ay * ay)
    w = (dp_delta_d - kp * (p_delta - p_delta_d)) / f_y + area * v
    if w >= 0.0:
        drop = ps - p_delta
    else:
        drop = ps + p_delta
    if drop < eps_p:
        drop = eps_p
    u = w / (ks * sqrt(drop))
    if not (isfinite(u) and isfinite(p_delta_d)):
        # finite but absurd inputs (e.g. a 1e300 desired acceleration) overflowed: NaN/inf
        # would pass the saturation below unchanged, so treat them as a bad measurement
        return 0.0, p_delta_d_prev, FAULT_MEASUREMENT
    if u > u_max:
        u = u_max
    elif u < -u_max:
        u = -u_max
    return u, p_delta_d, FAULT_NONE


def deadzone_compensation(u, ce, cd, lc, u_max):
    """Valve dead-zone compensation, Eq. 23 as corrected in SPEC §3, then ±u_max saturation.

    Parameters
    ----------
    u : float
        Controller command [V].
    ce, cd : float
        Dead-zone edges [V] (ce < 0 < cd; paper: −0.5 V, 0.9 V).
    lc : float
        Half-width of the linear blend around 0 [V] (paper: 0.05 V).
    u_max : float
        Saturation [V].

    Returns
    -------
    float
        Compensated command uc [V]; continuous in u, and valve_deadzone(uc) == u for |u| > lc.
    """
    if u < -lc:
        uc = u + ce
    elif u < 0.0:
        uc = ((lc - ce) / lc) * u
    elif u <= lc:
        uc = ((cd + lc) / lc) * u
    else:
        uc = u + cd
    if uc > u_max:
        uc = u_max
    elif uc < -u_max:
        uc = -u_max
    return uc


def cascade_step(yd, vd, ad, y, v, p_delta, p_delta_d_prev, first_step, f_hat, params,
                 deadzone):
    """One control period of the cascade controller: `cascade_law`, then the dead-zone
    compensation on a healthy step and the fault rule (0 V, keep pΔd, restart ṗΔd).

    Parameters
    ----------
    yd, vd, ad, y, v, p_delta, p_delta_d_prev, first_step, f_hat, params
        As for `cascade_law`.
    deadzone : sequence of 4 floats
        (ce [V], cd [V], lc [V], u_max [V]) for `deadzone_compensation`.

    Returns
    -------
    u : float
        Law command [V] (0 on a fault).
    uc : float
        Compensated valve command [V] (0 on a fault).
    p_delta_d : float
        Desired load pressure [Pa] to pass back as ``p_delta_d_prev`` (the previous value on
        a fault).
    first_next : bool
        ``first_step`` for the next period (True after a fault).
    fault : int
        `FAULT_NONE`, `FAULT_MEASUREMENT` or `FAULT_ESTIMATE`.
    """
    u, p_dd, fault = cascade_law(yd, vd, ad, y, v, p_delta, p_delta_d_prev, first_step,
                                 f_hat, params)
    if fault == 0:
        uc = deadzone_compensation(u, deadzone[0], deadzone[1], deadzone[2], deadzone[3])
        return u, uc, p_dd, False, fault
    return u, 0.0, p_dd, True, fault


def valve_deadzone(uc, ce, cd):
    """The valve's dead zone (SPEC §2): the effective opening ue [V] for a command uc [V]."""
    if uc > cd:
        return uc - cd
    if uc < ce:
        return uc - ce
    return 0.0

