"""The mechanical fit: mass, Stribeck friction levels, viscous coefficient and load force
from A·pΔ = M·ÿ + FA + FL, the friction model run along the measured velocity.
"""

from __future__ import annotations

import contextlib
import logging
import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np

from ..errors import InputError
from ..params import CylinderParams
from ..rig import LuGreFriction, StribeckFriction
from ._result import Findings, entry
from ._settings import IdentifySettings
from ._signals import Signals, lowpass
from ._stats import autocorr_time, jackknife_std, ls_std

__all__ = ["MechanicsFit", "fit_mechanics", "fit_dynamic", "fit_static", "lugre_states",
           "viscous_field", "N_BLOCKS"]

#: Time blocks of the jackknife standard deviations.
N_BLOCKS = 10



def viscous_field(friction: Any) -> str:
    """The viscous coefficient's field of a friction model."""
    return "sigma2_N_s_per_m" if isinstance(friction, LuGreFriction) else "viscous_N_s_per_m"


@dataclass(frozen=True)
class MechanicsFit:
    """What the mechanical step gives the later ones.

    Attributes
    ----------
    values, std : dict
        Estimates and standard deviations of the fitted parameters.
    cylinder, friction : dict
        Field changes of the twin's cylinder and friction model.
    force, acceleration : ndarray
        The fit's filtered A·pΔ [N] and ÿ [m/s²] (start states of the open-loop replay).
    fit_kw : dict
        The free groups, for a re-fit (`fit_dynamic`).
    """

    values: dict[str, float]
    std: dict[str, float]
    cylinder: dict[str, float]
    friction: dict[str, float]
    force: np.ndarray
    acceleration: np.ndarray
    fit_kw: dict[str, Any]


def fit_mechanics(sig: Signals, keep: np.ndarray, cylinder: CylinderParams, friction: Any,
                  groups: set[str], settings: IdentifySettings,
                  findings: Findings) -> MechanicsFit:
    """Step 1 of `identify`: the static start fit, the dynamic fit and its repetition at
    1.75× the state-velocity bandwidth (the change enters each σ); records the estimates,
    the assumed parameters and ``details["mechanics"]`` in ``findings``.
    """
    s = settings
    viscous = viscous_field(friction)
    fit_kw = {"free_mass": "mass" in groups, "free_friction": "friction" in groups,
              "n_blocks": N_BLOCKS}
    # the sliding samples' static fit (StribeckBaseline) starts the dynamic fit
    try:
        static = fit_static(sig, keep, cylinder, cutoff_hz=s.mech_cutoff_hz,
                            min_speed=max(s.min_speed_m_per_s, 0.03), **fit_kw)
        fc_start = static["values"].get("coulomb_N")
        start_fit = {"coulomb_N": fc_start, "samples": static.get("n"),
                     "doubts": static.get("doubts", [])}
    except InputError as exc:  # little fast sliding: start from the given friction instead
        fc_start = None
        start_fit = {"skipped": str(exc)}
    mech = fit_dynamic(sig, keep, cylinder, friction, cutoff_hz=s.friction_cutoff_hz,
                       state_cutoff_hz=s.state_cutoff_hz, coulomb_start_N=fc_start, **fit_kw)
    if mech["values"] and "friction" in groups:
        # model error: the friction model follows a band-limited velocity; the change of
        # the estimates with that bandwidth (×1.75) enters each standard deviation
        levels = [mech["values"][k] for k in ("coulomb_N", "static_N",
                                               "stribeck_velocity_m_per_s")]
        alt = fit_dynamic(sig, keep, cylinder, friction, cutoff_hz=s.friction_cutoff_hz,
                          state_cutoff_hz=1.75 * s.state_cutoff_hz, start_levels=levels,
                          **fit_kw)
        for k, v in mech["values"].items():
            mech["std"][k] = math.hypot(mech["std"][k], abs(alt["values"][k] - v))
        mech["model"] += ("; std includes the change with the state-velocity bandwidth "
                          f"{s.state_cutoff_hz:g} → {1.75 * s.state_cutoff_hz:g} Hz")
    estimates, assumed = findings.estimates, findings.assumed
    new_cyl: dict[str, float] = {}
    new_fric: dict[str, float] = {}
    mv, ms = mech["values"], mech["std"]
    if mv:
        src = "mechanics: A·pΔ = M·ÿ + FA + FL (" + mech["model"] + ")"
        findings.details["mechanics"] = {"model": mech["model"], "samples": mech["n"],
                                         "relative_error": mech["relative_error"],
                                         "autocorrelation_time_samples": mech["tau"],
                                         "static_start_fit": start_fit}
    if "mass" in groups:
        new_cyl["mass_kg"] = mv["mass_kg"]
        estimates["mass_kg"] = entry(mv["mass_kg"], ms["mass_kg"], cylinder.mass_kg, "kg", src)
    else:
        assumed["mass_kg"] = "given (not free)"
    fric_names = ("coulomb_N", "static_N", "stribeck_velocity_m_per_s", viscous)
    if "friction" not in groups:
        for f in (*fric_names, "load_force_N"):
            assumed[f] = "given (not free)"
        return MechanicsFit(values=mv, std=ms, cylinder=new_cyl, friction=new_fric,
                            force=mech["force"], acceleration=mech["acceleration"],
                            fit_kw=fit_kw)
    units = {"coulomb_N": "N", "static_N": "N", "stribeck_velocity_m_per_s": "m/s",
             viscous: "N·s/m"}
    fc = max(mv["coulomb_N"], 1e-6)
    new_fric = {"coulomb_N": fc, "static_N": max(mv["static_N"], fc),
                "stribeck_velocity_m_per_s": max(mv["stribeck_velocity_m_per_s"], 1e-6),
                viscous: max(mv[viscous], 0.0)}
    for name in fric_names:
        estimates[name] = entry(mv[name], ms[name], getattr(friction, name), units[name], src)
    new_cyl["load_force_N"] = mv["load_force_N"]
    estimates["load_force_N"] = entry(
        mv["load_force_N"], ms["load_force_N"], cylinder.load_force_N, "N", src,
        note="FL + friction offset: one log only gives their sum; the twin puts it in "
             "the load force")
    if isinstance(friction, LuGreFriction):
        assumed["sigma0_N_per_m"] = ("LuGre bristle stiffness: only presliding data "
                                     "(small, slow moves) shows it; kept from the start")
        assumed["sigma1_N_s_per_m"] = ("LuGre bristle damping: only presliding data "
                                       "shows it; kept from the start")
    else:
        for f in ("smooth_sign_m_per_s", "stick_velocity_m_per_s", "stick_damping_N_s_per_m"):
            assumed[f] = "static-model setting; kept from the start"
    return MechanicsFit(values=mv, std=ms, cylinder=new_cyl, friction=new_fric,
                        force=mech["force"], acceleration=mech["acceleration"], fit_kw=fit_kw)


def fit_static(sig: Signals, keep: np.ndarray, cylinder: CylinderParams, *,
                   free_mass: bool, free_friction: bool, cutoff_hz: float,
                   min_speed: float, n_blocks: int) -> dict[str, Any]:
    """Mass and static friction curve (`StribeckBaseline`) from the sliding samples: the
    Coulomb level that starts `fit_dynamic`.
    """
    from ..data import get_differentiator
    from ..estimators import StribeckBaseline

    diff = get_differentiator("butter-central", cutoff_hz=cutoff_hz, order=4,
                              edge=int(round(3.0 / (cutoff_hz * sig.ts))))
    _, vel, acc = diff.differentiate(sig.y, sig.ts)
    force = diff.smooth(cylinder.area_m2 * (sig.pa - sig.pb), sig.ts)
    edge = diff.edge_samples(sig.ts)
    ok = keep.copy()
    ok[:edge] = ok[-edge:] = False
    out: dict[str, Any] = {"velocity": vel, "acceleration": acc, "force": force,
                           "values": {}, "std": {}}
    if not free_friction and not free_mass:
        return out
    target = force if free_mass else force - cylinder.mass_kg * acc
    sel = ok & (np.abs(vel) >= min_speed)
    if np.count_nonzero(sel & (vel > 0)) < 200 or np.count_nonzero(sel & (vel < 0)) < 200:
        raise InputError("log: column 'y': too little motion in both directions above "
                         f"{min_speed} m/s to identify friction")
    # the filtered columns are band-limited: ~10 samples per period of the cut-off carry all
    # their information (as in the dynamic and chamber fits)
    step = max(1, int(0.1 / (cutoff_hz * sig.ts)))
    rows = np.flatnonzero(sel)[::step]
    frame = {"force": target[rows], "velocity": vel[rows], "acceleration": acc[rows],
             "friction": target[rows]}
    # only its Coulomb level is used (the start of the dynamic fit): its doubts about other
    # parameters go to the report's details, not to the user as warnings
    with _quiet(logging.getLogger(StribeckBaseline.fit.__module__)):
        fit = StribeckBaseline(estimate_mass=free_mass, decimate=1).fit(frame, target[rows])
    resid = fit.predict(frame) - target[rows]
    # the residual is correlated over ~1/(2·fc) s: inflate the LS standard deviations
    tau = autocorr_time(resid, max(1, int(3.0 / (cutoff_hz * sig.ts * step))))
    infl = math.sqrt(tau)
    rename = {"viscous_Ns_per_m": "viscous_N_s_per_m", "offset_N": "load_force_N"}
    values = {rename.get(k, k): float(fit.params_[k]) for k in fit.std_}
    std = {rename.get(k, k): v * infl for k, v in fit.std_.items()}
    out.update(values=values, std=std, tau=tau, n=int(rows.size), doubts=list(fit.warnings_),
               relative_error=float(fit.relative_error_),
               model="static Stribeck curve, sliding samples (StribeckBaseline)")
    return out


@contextlib.contextmanager
def _quiet(logger: logging.Logger) -> Iterator[None]:
    """Drop ``logger``'s warnings for the time of the block."""
    def drop(record: logging.LogRecord) -> bool:
        return record.levelno < logging.WARNING

    logger.addFilter(drop)
    try:
        yield
    finally:
        logger.removeFilter(drop)


@numba.njit(cache=True)
def lugre_states(v, dt, fc, fs, vs, s0):
    """LuGre bristle state z and ż along a velocity record (exact update for v held)."""
    n = v.size
    z_out = np.empty(n)
    dz_out = np.empty(n)
    z = 0.0
    # above this (v/vs)², (Fs − Fc)·exp(−(v/vs)²) is below a twentieth of Fc's last place:
    # gs is Fc to the last bit, and exp need not be evaluated (the rig's friction does the same)
    d = abs(fs - fc)
    rr_max = 0.0 if d == 0.0 else min(746.0, math.log(8.0 * d / np.spacing(abs(fc))) + 1.0)
    for k in range(n):
        vk = v[k]
        r = vk / vs
        rr = r * r
        gs = fc + (fs - fc) * 0.0 if rr > rr_max else fc + (fs - fc) * math.exp(-rr)
        rate = s0 * abs(vk) / gs
        z_out[k] = z
        dz_out[k] = vk - rate * z
        if rate * dt > 1e-12:
            zss = math.copysign(gs / s0, vk)
            z = zss + (z - zss) * math.exp(-rate * dt)
        else:
            z += vk * dt
    return z_out, dz_out


def fit_dynamic(sig: Signals, keep: np.ndarray, cylinder: CylinderParams,
                 friction: LuGreFriction | StribeckFriction, *, free_mass: bool,
                 free_friction: bool, cutoff_hz: float, state_cutoff_hz: float,
                 n_blocks: int, coulomb_start_N: float | None = None,
                 instrument_y: np.ndarray | None = None,
                 levels: np.ndarray | None = None,
                 start_levels: np.ndarray | None = None) -> dict[str, Any]:
    """Mass, Stribeck levels, viscous coefficient and offset, the friction model run along
    the measured (wide-band) velocity.

    LuGre: the bristle state is integrated along the velocity (σ0, σ1 assumed), so the
    breakaway and the reversals — where friction is not a function of velocity — are part
    of the fit: ``A·pΔ = M·ÿ + σ0·z + σ1·ż + σ2·ẏ + FL``. Static model:
    ``gs(ẏ)·tanh(ẏ/ε)`` sample by sample, the measured force inside the stick band. Both
    are linear in (M, σ2, FL) for given (Fc, Fs, vs) (variable projection,
    scipy.optimize.least_squares on the three), and every column is low-passed with the
    same zero-phase filter (parallel filtering).

    With ``instrument_y`` (the position of a noise-free closed-loop simulation of the current
    twin, same reference and controller) the linear part is solved by instrumental
    variables, θ = (Zᵀ X)⁻¹ Zᵀ y, Z the same columns computed from the simulated position
    (IDIM-IV), the Stribeck ``levels`` (Fc, Fs, vs) held. ``start_levels`` (Fc, Fs, vs)
    replaces the multi-start by one start there.
    """
    from scipy.optimize import least_squares

    from ..data import get_differentiator

    edge = int(round(3.0 / (cutoff_hz * sig.ts)))
    diff = get_differentiator("butter-central", cutoff_hz=cutoff_hz, order=4, edge=edge)
    _, vel, acc = diff.differentiate(sig.y, sig.ts)
    force = diff.smooth(cylinder.area_m2 * (sig.pa - sig.pb), sig.ts)
    # the bristle state needs the fast velocity (stick-slip, reversals): integrate it along
    # a wide-band velocity, then low-pass its force like every other column
    hi = get_differentiator("butter-central", cutoff_hz=min(state_cutoff_hz, 0.45 / sig.ts),
                            order=4, edge=edge)
    v_state = hi.differentiate(sig.y, sig.ts)[1]
    ok = keep.copy()
    ok[:edge] = ok[-edge:] = False
    rows = np.flatnonzero(ok)[:: max(1, int(0.1 / (cutoff_hz * sig.ts)))]
    s0 = getattr(friction, "sigma0_N_per_m", 0.0)
    s1 = getattr(friction, "sigma1_N_s_per_m", 0.0)
    lin_names = (["mass_kg"] if free_mass else []) + (
        ["sigma2_N_s_per_m" if isinstance(friction, LuGreFriction) else "viscous_N_s_per_m",
         "load_force_N"] if free_friction else [])

    lugre = isinstance(friction, LuGreFriction)
    visc_name = "sigma2_N_s_per_m" if lugre else "viscous_N_s_per_m"
    visc0 = getattr(friction, visc_name)
    if not lugre:
        force_hi = hi.smooth(cylinder.area_m2 * (sig.pa - sig.pb), sig.ts)
        stick = np.abs(v_state) < friction.stick_velocity_m_per_s
        f_stick = force_hi - visc0 * v_state - cylinder.load_force_N

    def parts(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        fc, fs, vs = p
        if lugre:
            z, dz = lugre_states(v_state, sig.ts, fc, fs, vs, s0)
            f_nl = s0 * z + s1 * dz
        else:
            r = v_state / vs
            f_nl = (fc + (fs - fc) * np.exp(-r * r)) * np.tanh(
                v_state / friction.smooth_sign_m_per_s)
            f_nl = np.where(stick, f_stick, f_nl)
        target = force - lowpass(f_nl, cutoff_hz, sig.ts)  # = diff.smooth, designed once
        if not free_mass:
            target = target - cylinder.mass_kg * acc
        if not free_friction:
            target = target - visc0 * vel - cylinder.load_force_N
        cols = ([acc] if free_mass else []) + ([vel, np.ones_like(vel)] if free_friction
                                               else [])
        X = np.column_stack(cols)[rows] if cols else np.zeros((rows.size, 0))
        return X, target[rows]

    Z = None
    if instrument_y is not None:
        _, vel_z, acc_z = diff.differentiate(instrument_y, sig.ts)
        zcols = ([acc_z] if free_mass else []) + ([vel_z, np.ones_like(vel_z)]
                                                  if free_friction else [])
        Z = np.column_stack(zcols)[rows] if zcols else None

    def lin(p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        X, y = parts(p)
        if X.shape[1] == 0:
            return np.zeros(0), y, X
        if Z is not None:
            sc = np.linalg.norm(X, axis=0)
            sc[sc == 0] = 1.0
            beta = np.linalg.solve(Z.T @ (X / sc), Z.T @ y) / sc
        else:
            beta = np.linalg.lstsq(X, y, rcond=None)[0]
        return beta, y - X @ beta, X

    fc0 = coulomb_start_N if coulomb_start_N and coulomb_start_N > 1.0 else friction.coulomb_N
    p0 = np.array([fc0, friction.static_N, friction.stribeck_velocity_m_per_s])
    if levels is not None:
        p = np.asarray(levels, dtype=float)
    elif free_friction:
        # multi-start over the Stribeck velocity and the breakaway ratio (local minima); one
        # start from ``start_levels`` (a neighbouring fit's solution)
        starts = [np.array([p0[0], ratio * p0[0], vs0 * p0[2]]) for vs0 in (0.3, 1.0, 3.0)
                  for ratio in (1.1, 1.6)] if start_levels is None else [
            np.clip(np.asarray(start_levels, dtype=float), [1.0, 1.0, 1e-4], [np.inf, np.inf,
                                                                              1.0])]
        best = None
        for x0 in starts:
            sol = least_squares(lambda p: lin(p)[1], x0, bounds=([1.0, 1.0, 1e-4],
                                                                 [np.inf, np.inf, 1.0]),
                                x_scale=np.abs(x0), method="trf", diff_step=1e-4,
                                max_nfev=60)
            if best is None or sol.cost < best.cost:
                best = sol
        p = best.x
    else:
        p = p0
    beta, r, X = lin(p)
    # Jacobian of the residual in all parameters at the solution (β held for the nonlinear)
    cols = []
    if free_friction:
        for i in range(3):
            dp = np.zeros(3)
            dp[i] = 1e-4 * abs(p[i])
            Xp, yp = parts(p + dp)
            cols.append(-((yp - Xp @ beta) - r) / dp[i])
    J = np.column_stack([*cols, X]) if cols or X.shape[1] else np.zeros((r.size, 0))
    names = (["coulomb_N", "static_N", "stribeck_velocity_m_per_s"] if free_friction else []
             ) + lin_names
    values = dict(zip(names, [*(p if free_friction else []), *beta], strict=True))
    tau = autocorr_time(r, int(3.0 / (cutoff_hz * sig.ts)))
    std: dict[str, float] = {}
    if Z is not None and X.shape[1]:
        # IV covariance σ²·τ·(ZᵀX)⁻¹ ZᵀZ (XᵀZ)⁻¹ of the linear part (levels held)
        sigma2 = float(r @ r) / max(1, r.size - X.shape[1])
        zx_inv = np.linalg.inv(Z.T @ X)
        cov = sigma2 * tau * zx_inv @ (Z.T @ Z) @ zx_inv.T
        std = dict(zip(lin_names, np.sqrt(np.clip(np.diag(cov), 0.0, None)), strict=True))
    elif J.shape[1]:
        block = (rows * n_blocks) // sig.t.size
        std = dict(zip(names, np.maximum(ls_std(J, r, tau),
                                         jackknife_std(J, r, block, n_blocks)), strict=True))
    return {"velocity": vel, "acceleration": acc, "force": force, "values": values,
            "std": std, "tau": tau, "n": int(rows.size),
            "relative_error": float(np.linalg.norm(r) / max(np.linalg.norm(force[rows]),
                                                            1e-300)),
            "model": ("LuGre state along the measured velocity (σ0, σ1 assumed)" if lugre
                      else "static Stribeck curve along the measured velocity")}
