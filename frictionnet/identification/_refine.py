"""Refinement of a twin's mass and bulk modulus by simulation (output) error: the logged
command replayed on the twin over short windows of fast sliding (docs/SPEC.md §9).
"""

from __future__ import annotations

import dataclasses
import logging
import math
from typing import Any

import numpy as np

from ..params import CylinderParams, ValveParams
from ..rig import LuGreFriction, RigConfig, SensorParams, replay_open_loop
from ._result import Findings
from ._signals import Signals

__all__ = ["refine_by_simulation_error", "refine_twin", "REFINED"]

_log = logging.getLogger(__name__)

#: Parameters the output error refines (fields of `CylinderParams`).
REFINED = ("mass_kg", "bulk_modulus_Pa")

#: Scale of each start-state component for the sensitivities: y [m], ẏ [m/s], pa, pb [Pa].
_STATE_SCALE = np.array([1e-5, 2e-3, 2e4, 2e4])


def _sliding_state(friction: Any, v: np.ndarray) -> np.ndarray:
    """Friction state at steady sliding: the LuGre deflection z, 0 for static models."""
    if isinstance(friction, LuGreFriction):
        return (friction.steady_state(v) - friction.sigma2_N_s_per_m * v) \
            / friction.sigma0_N_per_m
    return np.zeros_like(v)


def refine_by_simulation_error(*, y_m: np.ndarray, pa_Pa: np.ndarray, pb_Pa: np.ndarray,
                               velocity_m_per_s: np.ndarray, ue_V: np.ndarray, ts_s: float,
                               keep: np.ndarray, cylinder: CylinderParams, friction: Any,
                               valve: ValveParams | None = None,
                               names: tuple[str, ...] = REFINED, window_s: float = 0.1,
                               min_speed_m_per_s: float = 0.05, max_iterations: int = 10,
                               noise: tuple[float, float, float] = (2e4, 2e4, 5e-6),
                               fixed_std: dict[str, float] | None = None,
                               max_windows: int = 400, n_blocks: int = 10) -> dict[str, Any]:
    """Output-error refinement of ``names`` over windows of fast sliding.

    The unknowns are the parameters (log-scaled) and each window's start state (y, ẏ, pa,
    pb; the friction state at its sliding steady state). Gauss–Newton on all of them at once
    with finite-difference sensitivities, the window states eliminated by their Schur
    complement; each channel (pa, pb, y) is weighted by the RMS of its residual, re-estimated
    every iteration; a step that raises the cost is halved; windows that diverge are dropped.
    σ: the larger of σ²·S⁻¹ and a delete-one-block jackknife, plus the propagated σ of the
    fixed parameters (``fixed_std``).

    Parameters
    ----------
    y_m, pa_Pa, pb_Pa : ndarray
        The logged position [m] and chamber pressures [Pa], raw.
    velocity_m_per_s : ndarray
        A zero-phase estimate of ẏ [m/s] (window selection and start states).
    ue_V : ndarray
        The valve opening the rig saw in each period [V] (saturated, dead zone removed,
        delayed as applied).
    ts_s : float
        Sample period [s].
    keep : ndarray of bool
        Samples usable for identification (windows lie wholly inside them).
    cylinder, friction
        The twin to refine (its other parameters stay fixed).
    valve : ValveParams, optional
        The twin's valve, for its spool dynamics (the dead zone is already in ``ue_V``).
    names : tuple of str
        Fields to refine (positive quantities) of `CylinderParams` or of the friction
        model; with ``coulomb_N`` and not ``static_N`` the breakaway level keeps its ratio
        to the Coulomb level.
    window_s : float
        Window length [s].
    min_speed_m_per_s : float
        Every sample of a window slides at least this fast [m/s].
    max_iterations : int
        Gauss–Newton iterations.
    noise : (float, float, float)
        Starting channel weights: pa, pb [Pa] and y [m] noise levels (re-estimated).
    fixed_std : dict, optional
        Standard deviations of parameters held fixed (fields of ``cylinder`` or
        ``friction``, e.g. the friction levels from the equation error): their effect on
        the refined ones, through the same sensitivities, enters the standard deviations.
    max_windows : int
        At most this many windows, evenly spread over the log (bounds the cost on long
        logs; 400 windows of 0.1 s pin the mass to a fraction of a per cent).
    n_blocks : int
        Time blocks of the jackknife.

    Returns
    -------
    dict
        ``values`` and ``std`` per name, or ``rejected`` (why nothing was refined), and
        ``windows``, ``window_s``, ``min_speed_m_per_s``, ``iterations``, ``cost_start``,
        ``cost_end`` (weighted mean square residual, with the final weights),
        ``residual_rms`` per channel.
    """
    n_win = max(20, int(round(window_s / ts_s)))
    n = y_m.size
    margin = max(50, n_win // 2)
    fast = np.abs(velocity_m_per_s) >= min_speed_m_per_s
    ok = fast & keep
    cand = np.arange(margin, n - n_win - margin, n_win)
    starts = np.array([s for s in cand if ok[s: s + n_win].all()], dtype=np.int64)
    if starts.size > max_windows:  # a long log: evenly spread windows bound the cost
        starts = starts[np.linspace(0, starts.size - 1, max_windows).round().astype(int)]
    info: dict[str, Any] = {"windows": int(starts.size), "window_s": n_win * ts_s,
                            "min_speed_m_per_s": min_speed_m_per_s}
    if starts.size < 2 * n_blocks:
        info["rejected"] = (f"{starts.size} windows of {n_win * ts_s:g} s sliding faster "
                            f"than {min_speed_m_per_s:g} m/s (need ≥ {2 * n_blocks})")
        return info
    idx = starts[:, None] + np.arange(n_win)[None, :]
    meas = np.stack([pa_Pa[idx], pb_Pa[idx], y_m[idx]], axis=2)  # (W, n, 3)
    x0 = np.column_stack([y_m[starts], velocity_m_per_s[starts], pa_Pa[starts],
                          pb_Pa[starts], _sliding_state(friction, velocity_m_per_s[starts])])
    cyl_fields = {f.name for f in dataclasses.fields(CylinderParams)}
    theta0 = np.array([getattr(cylinder if k in cyl_fields else friction, k) for k in names],
                      dtype=float)
    w = 1.0 / np.asarray(noise, dtype=float)
    n_p = len(names)

    def raw(log_theta: np.ndarray, x: np.ndarray, other: dict[str, float] | None = None
            ) -> np.ndarray:
        values = {**dict(zip(names, theta0 * np.exp(log_theta), strict=True)), **(other or {})}
        cyl = dataclasses.replace(cylinder, **{k: v for k, v in values.items()
                                               if k in cyl_fields})
        fv = {k: v for k, v in values.items() if k not in cyl_fields}
        if "coulomb_N" in fv and "static_N" not in fv:  # the breakaway keeps its ratio
            fv["static_N"] = friction.static_N * fv["coulomb_N"] / friction.coulomb_N
        fric = dataclasses.replace(friction, **fv)
        out = replay_open_loop(cylinder=cyl, friction=fric, x0=x, starts=starts,
                               ue_V=ue_V, n_steps=n_win, ts_s=ts_s, valve=valve)
        return np.stack([out[:, :, 2], out[:, :, 3], out[:, :, 0]], axis=2) - meas

    def cost(r: np.ndarray, alive: np.ndarray) -> float:
        return float(np.mean((r[alive] * w) ** 2))

    lt = np.zeros(n_p)
    r = raw(lt, x0)
    alive = np.all(np.isfinite(r), axis=(1, 2))
    if alive.sum() < 2 * n_blocks:
        info["rejected"] = "the replay diverged in most windows"
        return info
    # the start states from the log are noisy: first a fit of the states alone
    r_start = None
    iterations = 0
    h_t, h_x = 1e-4, 1e-3
    S = g = None
    per: list[tuple[int, np.ndarray, np.ndarray]] = []
    for it in range(max_iterations + 1):
        states_only = it == 0
        jt = []
        if not states_only:
            for i in range(n_p):
                d = lt.copy()
                d[i] += h_t
                jt.append((raw(d, x0) - r) / h_t)
        jx = []
        for i in range(4):
            xx = x0.copy()
            xx[:, i] += h_x * _STATE_SCALE[i]
            jx.append((raw(lt, xx) - r) / h_x)
        W = starts.size
        R = (r * w).reshape(W, -1)
        Jx = np.stack([j * w for j in jx], axis=3).reshape(W, -1, 4)
        Jt = (np.stack([j * w for j in jt], axis=3).reshape(W, -1, n_p) if jt
              else np.zeros((W, R.shape[1], 0)))
        good = alive & np.all(np.isfinite(Jx), axis=(1, 2)) & np.all(np.isfinite(Jt),
                                                                    axis=(1, 2))
        alive = good
        n_t = Jt.shape[2]
        S = np.zeros((n_t, n_t))
        g = np.zeros(n_t)
        per = []
        solves = {}
        for k in np.flatnonzero(alive):
            A, B, rr = Jx[k], Jt[k], R[k]
            inv = np.linalg.inv(A.T @ A + 1e-9 * np.eye(4))
            AtB, Atr = A.T @ B, A.T @ rr
            s_k = B.T @ B - AtB.T @ inv @ AtB
            g_k = B.T @ rr - AtB.T @ inv @ Atr
            S += s_k
            g += g_k
            per.append((int(starts[k] * n_blocks // n), s_k, g_k))
            solves[k] = (inv, AtB, Atr, A, B)
        if states_only:
            dt_ = np.zeros(0)
        else:
            try:
                dt_ = -np.linalg.solve(S, g)
            except np.linalg.LinAlgError:
                info["rejected"] = "the parameters are not determined by these windows"
                return info
        dx = np.zeros((W, 4))
        for k, (inv, AtB, Atr, _, _) in solves.items():
            dx[k] = -inv @ (Atr + AtB @ dt_)
        c_old = cost(r, alive)
        if it == 1:
            r_start = r
        step = 1.0
        full = dt_ if dt_.size else np.zeros(n_p)
        for _ in range(5):  # step halving
            lt_new = lt + step * full
            x_new = x0.copy()
            x_new[:, :4] += step * dx * _STATE_SCALE
            r_new = raw(lt_new, x_new)
            fin = np.all(np.isfinite(r_new), axis=(1, 2))
            both = alive & fin  # the same windows on both sides; a few may diverge
            if both.sum() >= 0.95 * alive.sum() and cost(r_new, both) <= cost(r, both):
                break
            step *= 0.5
        else:
            break  # no descent: converged (or stuck) at the current point
        lt, x0, r = lt_new, x_new, r_new
        _log.debug("iteration %d: step %g, cost %.6g -> %.6g, parameters %s", it, step, c_old,
                   cost(r_new, alive & fin), theta0 * np.exp(lt))
        alive &= fin
        # re-weight each channel by its residual RMS (the log's noise levels)
        rms = np.sqrt(np.mean(r[alive] ** 2, axis=(0, 1)))
        w = 1.0 / np.maximum(rms, 1e-300)
        if not states_only:
            iterations = it
            if np.max(np.abs(step * full)) < 1e-5:
                break
    if S is None or S.shape[0] != n_p or not np.all(np.isfinite(lt)) or alive.sum() < 2 * n_blocks:
        info["rejected"] = "the Gauss–Newton iteration failed"
        return info
    theta = theta0 * np.exp(lt)
    sigma2 = cost(r, alive)
    # the replay error after the start-state fit, at the equation-error parameters, with
    # the same (final) channel weights
    cost_start = cost(r_start, alive) if r_start is not None else math.nan
    try:
        s_inv = np.linalg.inv(S)
    except np.linalg.LinAlgError:
        info["rejected"] = "the parameters are not determined by these windows"
        return info
    ls_std = np.sqrt(np.clip(np.diag(s_inv) * sigma2, 0.0, None))
    # delete-one-block jackknife of the last Gauss–Newton step (log-scaled parameters)
    reps = []
    for b in range(n_blocks):
        mine = [p for p in per if p[0] == b]
        if not mine:
            continue
        s_b = S - sum(p[1] for p in mine)
        g_b = g - sum(p[2] for p in mine)
        try:
            reps.append(-np.linalg.solve(s_b, g_b))
        except np.linalg.LinAlgError:  # one block carries a parameter: no replicate
            continue
    reps = np.array(reps).reshape(-1, n_p)
    k = reps.shape[0]
    jk_std = (np.sqrt((k - 1) / k * np.sum((reps - reps.mean(axis=0)) ** 2, axis=0))
              if k >= 2 else np.zeros(n_p))
    # the fixed parameters' uncertainty, propagated: dθ/dp = −S⁻¹·(Schur-projected
    # sensitivity of the residual to p)
    propagated = {}
    for name, sd in (fixed_std or {}).items():
        base = getattr(cylinder if name in cyl_fields else friction, name)
        if not (sd > 0 and math.isfinite(sd)) or name in names:
            continue
        h = 1e-3 * abs(base) if base else 1e-3 * sd
        rp = raw(lt, x0, {name: base + h})
        gp = np.zeros(n_p)
        for k, (inv, AtB, _, A, B) in solves.items():
            jp = ((rp[k] - r[k]) * w).ravel() / h
            if np.all(np.isfinite(jp)):
                gp += B.T @ jp - AtB.T @ inv @ (A.T @ jp)
        propagated[name] = -s_inv @ gp * sd
    prop_var = sum((d ** 2 for d in propagated.values()), np.zeros(n_p))
    std_rel = np.sqrt(np.maximum(ls_std, jk_std) ** 2 + prop_var)
    _log.debug("std (relative): formula %s, jackknife %s, propagated %s", ls_std, jk_std,
               np.sqrt(prop_var))
    rms = np.sqrt(np.mean(r[alive] ** 2, axis=(0, 1)))
    info.update(values=dict(zip(names, map(float, theta), strict=True)),
                std=dict(zip(names, map(float, theta * std_rel), strict=True)),
                windows=int(alive.sum()), iterations=iterations,
                cost_start=float(cost_start), cost_end=float(sigma2),
                propagated_std={p: dict(zip(names, map(float, theta * np.abs(d)),
                                            strict=True)) for p, d in propagated.items()},
                residual_rms={"pa_Pa": float(rms[0]), "pb_Pa": float(rms[1]),
                              "y_m": float(rms[2])})
    _log.debug("output-error refinement: %s", info)
    return info


def refine_twin(sig: Signals, keep: np.ndarray, twin: RigConfig, names: list[str],
                findings: Findings, *, window_s: float, min_speed: float) -> RigConfig:
    """Step 4 of `identify`: `refine_by_simulation_error` of ``names`` (fields of the
    cylinder) on ``twin``; kept only when the values stay within ×2 of the equation error's
    and lower the replay error. Updates the estimates and ``details["simulation_error"]``.

    Returns
    -------
    RigConfig
        The refined twin, or ``twin`` when the refinement is skipped or rejected.
    """
    cylinder = twin.cylinder
    sensors: SensorParams = twin.sensors
    noise = (sensors.pressure_noise_Pa or 2e4, sensors.pressure_noise_Pa or 2e4,
             sensors.position_noise_m or 5e-6)
    estimates = findings.estimates
    out = refine_by_simulation_error(
        y_m=sig.y, pa_Pa=sig.pa, pb_Pa=sig.pb, velocity_m_per_s=sig.smooth_velocity,
        ue_V=sig.valve_opening(twin.valve), ts_s=sig.ts, keep=keep, cylinder=cylinder,
        friction=twin.friction, valve=twin.valve, names=tuple(names), window_s=window_s,
        min_speed_m_per_s=min_speed, noise=noise,
        fixed_std={k: e["std"] for k, e in estimates.items() if k not in names
                   and k not in ("ce_V", "cd_V", "leakage_m3_per_s_Pa")
                   and (hasattr(cylinder, k) or hasattr(twin.friction, k))})
    if "rejected" not in out:
        far = [k for k in names if not 0.5 <= out["values"][k] / getattr(cylinder, k) <= 2.0]
        if far:
            out["rejected"] = "moved more than ×2 from the equation error in " + ", ".join(far)
        elif not out["cost_end"] < out["cost_start"]:
            out["rejected"] = "did not lower the replay error"
    findings.details["simulation_error"] = out
    if "rejected" in out:
        out["rejected"] += "; the equation-error estimates are kept"
        _log.info("simulation-error refinement: %s", out["rejected"])
        return twin
    for k in names:
        e = estimates[k]
        e["equation_error"] = {"value": e["value"], "std": e["std"]}
        e["value"] = out["values"][k]
        e["std"] = out["std"][k]
        e["source"] += (f"; refined by simulation error ({out['windows']} windows of "
                        f"{out['window_s']:g} s, open-loop replay)")
    return twin.replace(cylinder=dataclasses.replace(cylinder, **out["values"]))
