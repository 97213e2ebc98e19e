"""Identify an actuator's parameters from one logged run (a digital twin of the rig).

The rig model (two chambers, a valve with a dead zone, friction) is linear in most of its
unknowns once the measured signals are filtered and differentiated without phase lag, so one
logged run (t, y, pa, pb and the valve command uc) gives a twin by least squares:

Mechanics (inverse-dynamics least squares)
    ``A·pΔ = M·ÿ + FA + FL``. A first fit on the fast sliding samples (|ẏ| ≥ 0.03 m/s,
    position and force through the same 15 Hz zero-phase Butterworth, central differences;
    `frictionnet.baselines.StribeckBaseline` with the mass estimated) gives the Coulomb
    level that starts the full fit. The full fit runs the rig's friction model along the
    measured velocity — a wide-band (200 Hz) zero-phase derivative of position, because
    breakaway, stick-slip and reversals are fast — the LuGre bristle state
    ``ż = ẏ − σ0·|ẏ|·z/gs(ẏ)`` (exact update per sample; σ0, σ1 as given) or the static
    curve ``gs(ẏ)·tanh(ẏ/ε)`` (the measured force inside the stick band), with
    ``gs = Fc + (Fs − Fc)·exp(−(ẏ/vs)²)``. Every column — A·pΔ, ÿ, ẏ, the model's friction
    — goes through the same 20 Hz zero-phase low-pass (parallel filtering). The equation is
    linear in (M, σ2, FL) for given (Fc, Fs, vs): variable projection with
    `scipy.optimize.least_squares` on the three (multi-start over vs and Fs/Fc). The fit is
    repeated with the velocity bandwidth ×1.75; the change of each estimate enters its
    standard deviation (the model error of a band-limited velocity — it dominates for the
    breakaway level and the Stribeck velocity). The offset is the sum FL + friction
    asymmetry (one log cannot split them) and goes to the twin's load force.

Chambers (equation error on the pressure derivatives)
    ``(va/β)·ṗa = Qa − A·ẏ − Cl·(pa − pb)`` and ``(vb/β)·ṗb = −Qb + A·ẏ + Cl·(pa − pb)``,
    ``va = v/2 + A·y``, ``vb = v/2 − A·y``, ``Qa = √2·Ks·ue·√(ps − pa)``,
    ``Qb = √2·Ks·ue·√(pb − p0)`` for ue ≥ 0 (``√(pa − p0)``, ``√(ps − pb)`` for ue < 0),
    ``ue = uc − cd`` above cd, ``uc − ce`` below ce, 0 in between (uc saturated to ±u_max).
    For fixed dead-zone edges (ce, cd) both equations are linear in (1/β, Ks, Cl): one
    stacked least squares with the target A·ẏ. The edges enter non-linearly and are found by
    a bounded search (a grid, then `scipy.optimize.minimize_scalar`, one edge at a time,
    twice) of the stacked residual; their 2σ interval is the profile of that residual.
    Two details decide whether this works:

    1. the command is held over each sample period, so uc[k] is paired with the forward
       differences over [t_k, t_k+1] and the mid-interval states ((x[k] + x[k+1])/2);
       central differences around t_k mix two commands and move the edges by ~0.2 V and β
       by ~50 % even on noise-free signals;
    2. ṗ of a noisy pressure in a regressor biases 1/β (errors in variables): the pressures
       are pre-filtered (zero-phase, ``pre_cutoff_hz`` = 300 Hz), then every regressor column
       and the target go through the same zero-phase low-pass (``chamber_cutoff_hz`` = 8 Hz,
       parallel filtering).

Refinement by simulation error (``refine=True``, the default)
    The equation error pairs the *samples* of pΔ with the second difference of the sampled
    position; under a held command the oil column rings between samples, and the mass comes
    out 1–5 % low. The mass and the bulk modulus are then re-estimated by output error: the
    logged command replayed on the twin over 0.1 s windows of fast sliding, each window's
    start state estimated with them (`frictionnet.rig._refine`, which documents the method).

Left out of both fits: samples within ``stroke_margin`` of the stroke ends (the usable stroke
of the controller's guard, 0.9·v/(2A)), at saturation (|uc| ≥ u_max), during controller
faults (a ``fault`` column), each widened by the filters' settling time.

Standard deviations are the larger of σ²·(JᵀJ)⁻¹ (J the regressors, or the Jacobian for
the nonlinear parameters), inflated by the residual's integrated autocorrelation time (the
filtered residual is far from white), and a delete-one-block jackknife over ten time blocks
of the log (which also sees the noise in the regressors that the formula misses).

What one log cannot separate is reported as *assumed* (kept from the starting parameters),
not guessed: the volume v (only β/v is identifiable, so v is taken as given and β
estimated), the supply and return pressures and the area, the split of FL and the friction
offset (only their sum), the LuGre bristle stiffness σ0 and damping σ1 (they only show in
presliding — small, slow moves — which this method leaves out), and the smooth-sign and
stick settings of the static model.

Validation of the twin
    (a) *open loop*: the logged command is replayed on the twin over short windows, each
    re-started from the logged state (filtered y, ẏ, pa, pb; the LuGre state from the
    friction force), `replay_open_loop`; fit % = ``100·(1 − ‖x − x̂‖/‖x − mean x‖)`` of
    velocity and load pressure, both sides low-passed alike at 15 Hz;
    (b) *closed loop*: the logged reference is tracked on the twin by this project's
    cascade controller (`CascadeController`, the gains and believed parameters of the run
    when the log says them); fit % of the tracking error y − yd, of pΔ and of uc, and the
    tracking-error RMS of log and twin (a fit % of y itself says nothing in closed loop: the
    controller keeps y ≈ yd).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numba
import numpy as np
import pandas as pd

from ..control import CascadeController, CascadeGains, apply_valve_deadzone
from ..errors import InputError, ParameterError
from ..params import CylinderParams, ValveParams, positive_number
from ..trajectory import Trajectory, reference_trajectory
from ._friction import LuGreFriction, StribeckFriction
from ._log import SimulationLog
from ._plant import spool_mean_opening
from ._refine import refine_by_simulation_error
from ._replay import replay_open_loop
from ._runner import simulate
from ._sensors import SensorParams

__all__ = ["identify", "IdentificationResult", "FREE_GROUPS", "fit_percent"]

_log = logging.getLogger(__name__)

#: Parameter groups that `identify` can estimate (``free=``).
FREE_GROUPS = ("mass", "friction", "bulk_modulus", "valve_gain", "leakage", "deadzone")

_SQRT2 = math.sqrt(2.0)

_VALVE_FIELDS = ("ce_V", "cd_V", "u_max_V")


def _table_key(name: str) -> str:
    """Rig-file ``table.key`` of a parameter name (``"cylinder.mass_kg"``)."""
    if name in {f.name for f in dataclasses.fields(CylinderParams)}:
        return f"cylinder.{name}"
    if name in _VALVE_FIELDS:
        return f"valve.{name}"
    return f"friction.{name}"


def fit_percent(x: np.ndarray, x_hat: np.ndarray) -> float:
    """Fit % = 100·(1 − ‖x − x̂‖/‖x − mean x‖) (100 perfect, 0 as good as the mean)."""
    x = np.asarray(x, dtype=float)
    x_hat = np.asarray(x_hat, dtype=float)
    den = float(np.linalg.norm(x - x.mean()))
    if den == 0.0:
        return math.nan
    return float(100.0 * (1.0 - np.linalg.norm(x - x_hat) / den))


@dataclass(frozen=True)
class IdentificationResult:
    """Parameters identified from a log (`identify`), with their standard deviations.

    Attributes
    ----------
    cylinder, valve, friction, sensors, gains
        The twin: the starting parameters with the identified ones replaced.
    estimates : dict
        Identified parameter -> ``{"value", "std", "start", "unit", "source"}`` (SI units;
        ``std`` a standard deviation, ``source`` the equation it came from). The dead-zone
        edges also carry ``"interval_2sigma"`` (the profile of the chamber residual).
    assumed : dict
        Parameter -> why it was kept from the starting parameters.
    validation : dict
        ``"open_loop"`` and ``"closed_loop"`` fit % and RMS figures (empty when not run).
    details : dict
        Fit settings and figures: samples used, relative errors, filter settings, run time.
    traces : dict
        The validation's signals, for `plot_identification` (not in `to_dict`):
        ``"open_loop"`` — ``t_s`` (n_windows, n_steps) and the compared log/twin velocity
        [m/s] and load pressure [Pa] (``v_log``, ``v_twin``, ``p_log``, ``p_twin``);
        ``"closed_loop"`` — ``t_s``, ``e_log_m``, ``e_twin_m`` (tracking errors y − yd).
    """

    cylinder: CylinderParams
    valve: ValveParams
    friction: Any
    sensors: SensorParams
    gains: CascadeGains
    estimates: dict[str, dict[str, Any]]
    assumed: dict[str, str]
    validation: dict[str, Any] = field(default_factory=dict)
    details: dict[str, Any] = field(default_factory=dict)
    traces: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    def value(self, name: str) -> float:
        """Identified value of ``name`` (a key of `estimates`)."""
        return float(self.estimates[name]["value"])

    def std(self, name: str) -> float:
        """Standard deviation of ``name``."""
        return float(self.estimates[name]["std"])

    def to_rig(self, start: Any = None, *, source: str = "") -> Any:
        """The twin as a `RigConfig`: ``start``'s sensors and controller, the computation
        delay the identification used, the identified parameters, and a `Provenance`
        listing identified and assumed ones.
        """
        from ._config import Provenance, RigConfig

        base = start if start is not None else RigConfig()
        prov = Provenance(identified=tuple(_table_key(k) for k in self.estimates),
                          assumed=tuple(_table_key(k) for k in self.assumed
                                        if k not in self.estimates),
                          source=source,
                          std={_table_key(k): abs(e["std"]) for k, e in self.estimates.items()
                               if math.isfinite(e["std"])})
        delay = (self.details.get("settings") or {}).get("delay_samples")
        return base.replace(cylinder=self.cylinder, valve=self.valve, friction=self.friction,
                            provenance=prov, delay_samples=int(
                                base.delay_samples if delay is None else delay))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready report: twin parameters, estimates, assumed parameters, validation."""
        return {
            "twin": {"cylinder": self.cylinder.to_dict(), "valve": self.valve.to_dict(),
                     "friction": self.friction.to_dict(), "sensors": self.sensors.to_dict(),
                     "controller": self.gains.to_dict()},
            "estimates": self.estimates,
            "assumed": self.assumed,
            "validation": self.validation,
            "details": self.details,
        }


# -- signals ------------------------------------------------------------------------------

@dataclass(frozen=True)
class _Signals:
    t: np.ndarray
    y: np.ndarray
    pa: np.ndarray
    pb: np.ndarray
    uc: np.ndarray
    yd: np.ndarray | None
    fault: np.ndarray
    ts: float
    metadata: dict[str, Any]
    delay: int = 0

    @property
    def uc_applied(self) -> np.ndarray:
        """The command that reaches the valve in each period: uc delayed by ``delay``
        samples (0 V before the first command arrives), as the rig's card applies it.
        """
        if self.delay == 0:
            return self.uc
        return np.concatenate([np.zeros(min(self.delay, self.uc.size)),
                               self.uc[: max(0, self.uc.size - self.delay)]])

    def valve_opening(self, valve: ValveParams) -> np.ndarray:
        """The opening ue [V] ``valve`` saw in each period: `uc_applied` saturated to
        ±u_max, dead zone removed (what the replays apply).
        """
        return apply_valve_deadzone(np.clip(self.uc_applied, -valve.u_max_V, valve.u_max_V),
                                    valve=valve)

    @cached_property
    def smooth_y(self) -> np.ndarray:
        """Y [m] through a zero-phase 50 Hz low-pass: the replays' start states."""
        return _lowpass(self.y, 50.0, self.ts)

    @cached_property
    def smooth_velocity(self) -> np.ndarray:
        """ẏ [m/s], central differences of `smooth_y` (start states, window selection)."""
        return np.gradient(self.smooth_y, self.ts)


def _signals(log: Any) -> _Signals:
    metadata: dict[str, Any] = {}
    if isinstance(log, SimulationLog):
        frame, metadata = log.frame, dict(log.metadata)
    elif isinstance(log, pd.DataFrame):
        frame = log
    elif hasattr(log, "frame") and isinstance(log.frame, pd.DataFrame):
        frame, metadata = log.frame, dict(getattr(log, "metadata", {}) or {})
    else:
        raise ParameterError("log", f"expected a SimulationLog or a DataFrame, got "
                                    f"{type(log).__name__}")

    def col(name: str, required: bool = True) -> np.ndarray | None:
        if name not in frame.columns:
            if required:
                raise InputError(f"log: missing column {name!r} (identification needs t, y, "
                                 "pa, pb and uc or u)")
            return None
        x = pd.to_numeric(frame[name], errors="coerce").to_numpy(dtype=float)
        bad = ~np.isfinite(x)
        if bad.any():
            raise InputError(f"log: row {int(np.argmax(bad)) + 1}, column {name!r}: not a "
                             "finite number")
        return x

    t, y, pa, pb = col("t"), col("y"), col("pa"), col("pb")
    uc = col("uc", required=False)
    if uc is None:
        uc = col("u", required=False)
    if uc is None:
        raise InputError("log: missing column 'uc' (or 'u'): the valve command is needed")
    yd = col("yd", required=False)
    fault = col("fault", required=False)
    if t.size < 2000:
        raise InputError(f"log: {t.size} samples, too few to identify (need ≥ 2000, a few "
                         "seconds of motion)")
    dt = np.diff(t)
    if not np.all(dt > 0):
        k = int(np.argmax(~(dt > 0))) + 1
        raise InputError(f"log: row {k + 1}, column 't': time must strictly increase")
    ts = float(np.median(dt))
    if np.any(np.abs(dt - ts) > 0.01 * ts):
        k = int(np.argmax(np.abs(dt - ts) > 0.01 * ts)) + 1
        raise InputError(f"log: row {k + 1}, column 't': irregular sampling (step "
                         f"{dt[k - 1]:.6g} s, median {ts:.6g} s)")
    return _Signals(t=t, y=y, pa=pa, pb=pb, uc=uc, yd=yd,
                    fault=np.zeros(t.size, bool) if fault is None else fault != 0,
                    ts=ts, metadata=metadata)


def _lowpass(x: np.ndarray, cutoff_hz: float, ts: float, order: int = 4) -> np.ndarray:
    from scipy.signal import butter, sosfiltfilt

    sos = butter(order, cutoff_hz, fs=1.0 / ts, output="sos")
    return sosfiltfilt(sos, x, axis=0)


def _dilate(bad: np.ndarray, n: int) -> np.ndarray:
    """Widen every True sample by ``n`` samples on both sides."""
    if n <= 0 or not bad.any():
        return bad
    kernel = np.ones(2 * n + 1)
    return np.convolve(bad.astype(float), kernel, mode="same") > 0.5


def _autocorr_time(r: np.ndarray, max_lag: int) -> float:
    """Integrated autocorrelation time 1 + 2·Σ (1 − k/K)·ρ_k (Bartlett window), ≥ 1."""
    r = r - r.mean()
    n = r.size
    max_lag = int(min(max_lag, n // 4))
    if max_lag < 1:
        return 1.0
    nfft = 1 << int(math.ceil(math.log2(2 * n)))
    f = np.fft.rfft(r, nfft)
    acf = np.fft.irfft(f * np.conj(f), nfft)[: max_lag + 1]
    rho = acf / acf[0]
    k = np.arange(1, max_lag + 1)
    tau = 1.0 + 2.0 * float(np.sum((1.0 - k / (max_lag + 1)) * rho[1:]))
    return max(1.0, tau)


# -- mechanics ----------------------------------------------------------------------------

def _fit_mechanics(sig: _Signals, keep: np.ndarray, cylinder: CylinderParams, *,
                   free_mass: bool, free_friction: bool, cutoff_hz: float,
                   min_speed: float, n_blocks: int) -> dict[str, Any]:
    """Mass and static friction curve (`StribeckBaseline`) from the sliding samples."""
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
    frame = {"force": target[sel], "velocity": vel[sel], "acceleration": acc[sel],
             "friction": target[sel]}
    fit = StribeckBaseline(estimate_mass=free_mass).fit(frame)
    resid = fit.predict(frame) - target[sel]
    # the residual is correlated over ~1/(2·fc) s: inflate the LS standard deviations
    tau = _autocorr_time(_gapless(resid, sel), int(3.0 / (cutoff_hz * sig.ts)))
    infl = math.sqrt(tau)
    rename = {"viscous_Ns_per_m": "viscous_N_s_per_m", "offset_N": "load_force_N"}
    values = {rename.get(k, k): float(getattr(fit, k)) for k in fit.std}
    std = {rename.get(k, k): v * infl for k, v in fit.std.items()}
    out.update(values=values, std=std, tau=tau, n=int(np.count_nonzero(sel)),
               relative_error=float(fit.relative_error),
               model="static Stribeck curve, sliding samples (StribeckBaseline)")
    return out


def _gapless(values: np.ndarray, sel: np.ndarray) -> np.ndarray:
    """Residual values placed back on the time grid (0 elsewhere) for the autocorrelation."""
    full = np.zeros(sel.size)
    full[sel] = values
    return full[np.flatnonzero(sel)[0]: np.flatnonzero(sel)[-1] + 1]


@numba.njit(cache=True)
def _lugre_states(v, dt, fc, fs, vs, s0):
    """LuGre bristle state z and ż along a velocity record (exact update for v held)."""
    n = v.size
    z_out = np.empty(n)
    dz_out = np.empty(n)
    z = 0.0
    for k in range(n):
        vk = v[k]
        r = vk / vs
        gs = fc + (fs - fc) * math.exp(-r * r)
        rate = s0 * abs(vk) / gs
        z_out[k] = z
        dz_out[k] = vk - rate * z
        if rate * dt > 1e-12:
            zss = math.copysign(gs / s0, vk)
            z = zss + (z - zss) * math.exp(-rate * dt)
        else:
            z += vk * dt
    return z_out, dz_out


def _jackknife_std(J: np.ndarray, r: np.ndarray, block: np.ndarray, n_blocks: int
                   ) -> np.ndarray:
    """Delete-one-block jackknife standard deviations of the LS step on (J, r).

    Rows are grouped in ``n_blocks`` time blocks (``block`` holds each row's block); each
    replicate refits the linearised problem without one block. Captures the spread of the
    estimate over the log, noise in the regressors included, which σ²·(JᵀJ)⁻¹ misses.
    """
    scale = np.linalg.norm(J, axis=0)
    scale[scale == 0] = 1.0
    Js = J / scale
    g = Js.T @ Js
    b = Js.T @ r
    reps = []
    for i in range(n_blocks):
        m = block == i
        if not m.any():
            continue
        gi = g - Js[m].T @ Js[m]
        bi = b - Js[m].T @ r[m]
        reps.append(np.linalg.lstsq(gi, bi, rcond=None)[0] / scale)
    reps = np.array(reps)
    k = reps.shape[0]
    if k < 2:
        return np.zeros(J.shape[1])
    return np.sqrt((k - 1) / k * np.sum((reps - reps.mean(axis=0)) ** 2, axis=0))


def _fit_dynamic(sig: _Signals, keep: np.ndarray, cylinder: CylinderParams,
                 friction: LuGreFriction | StribeckFriction, *, free_mass: bool,
                 free_friction: bool, cutoff_hz: float, state_cutoff_hz: float,
                 n_blocks: int, coulomb_start_N: float | None = None,
                 instrument_y: np.ndarray | None = None,
                 levels: np.ndarray | None = None) -> dict[str, Any]:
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
    (IDIM-IV), the Stribeck ``levels`` (Fc, Fs, vs) held.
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
            z, dz = _lugre_states(v_state, sig.ts, fc, fs, vs, s0)
            f_nl = s0 * z + s1 * dz
        else:
            r = v_state / vs
            f_nl = (fc + (fs - fc) * np.exp(-r * r)) * np.tanh(
                v_state / friction.smooth_sign_m_per_s)
            f_nl = np.where(stick, f_stick, f_nl)
        target = force - diff.smooth(f_nl, sig.ts)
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
        # multi-start over the Stribeck velocity and the breakaway ratio (local minima)
        best = None
        for vs0 in (0.3, 1.0, 3.0):
            for ratio in (1.1, 1.6):
                x0 = np.array([p0[0], ratio * p0[0], vs0 * p0[2]])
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
    tau = _autocorr_time(r, int(3.0 / (cutoff_hz * sig.ts)))
    std: dict[str, float] = {}
    if Z is not None and X.shape[1]:
        # IV covariance σ²·τ·(ZᵀX)⁻¹ ZᵀZ (XᵀZ)⁻¹ of the linear part (levels held)
        sigma2 = float(r @ r) / max(1, r.size - X.shape[1])
        zx_inv = np.linalg.inv(Z.T @ X)
        cov = sigma2 * tau * zx_inv @ (Z.T @ Z) @ zx_inv.T
        std = dict(zip(lin_names, np.sqrt(np.clip(np.diag(cov), 0.0, None)), strict=True))
    elif J.shape[1]:
        sigma2 = float(r @ r) / max(1, r.size - J.shape[1])
        scale = np.linalg.norm(J, axis=0)
        scale[scale == 0] = 1.0
        cov = sigma2 * tau * np.linalg.pinv((J / scale).T @ (J / scale)) / np.outer(scale,
                                                                                    scale)
        ls_std = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        block = (rows * n_blocks) // sig.t.size
        jk_std = _jackknife_std(J, r, block, n_blocks)
        std = dict(zip(names, np.maximum(ls_std, jk_std), strict=True))
    return {"velocity": vel, "acceleration": acc, "force": force, "values": values,
            "std": std, "tau": tau, "n": int(rows.size),
            "relative_error": float(np.linalg.norm(r) / max(np.linalg.norm(force[rows]),
                                                            1e-300)),
            "model": ("LuGre state along the measured velocity (σ0, σ1 assumed)" if lugre
                      else "static Stribeck curve along the measured velocity")}


# -- chambers -----------------------------------------------------------------------------

def _signed_sqrt(d: np.ndarray) -> np.ndarray:
    return np.sign(d) * np.sqrt(np.abs(d))


class _Chambers:
    """Stacked chamber regression for a given pair of dead-zone edges."""

    def __init__(self, sig: _Signals, keep: np.ndarray, cylinder: CylinderParams,
                 valve: ValveParams, *, pre_cutoff_hz: float, cutoff_hz: float,
                 free: dict[str, bool]) -> None:
        ts = sig.ts
        c = cylinder
        pa = _lowpass(sig.pa, pre_cutoff_hz, ts)
        pb = _lowpass(sig.pb, pre_cutoff_hz, ts)
        y = _lowpass(sig.y, pre_cutoff_hz, ts)
        # forward differences over [t_k, t_k+1], mid-interval states; command uc[k]
        dpa, dpb = np.diff(pa) / ts, np.diff(pb) / ts
        v = np.diff(y) / ts
        pam, pbm, ym = 0.5 * (pa[1:] + pa[:-1]), 0.5 * (pb[1:] + pb[:-1]), 0.5 * (y[1:] + y[:-1])
        ucs = np.clip(sig.uc_applied[:-1], -valve.u_max_V, valve.u_max_V)
        self.ucs = ucs
        # a valve with spool dynamics: the flows see the spool's mean opening over each
        # period, a linear filter of the held opening (applied after the dead zone)
        self.valve = valve
        va = 0.5 * c.volume_m3 + c.area_m2 * ym
        vb = 0.5 * c.volume_m3 - c.area_m2 * ym
        ps, p0 = c.supply_pressure_Pa, c.return_pressure_Pa
        # √Δp factors for an opening of each sign
        self.ga_pos, self.ga_neg = _signed_sqrt(ps - pam), _signed_sqrt(pam - p0)
        self.gb_pos, self.gb_neg = _signed_sqrt(pbm - p0), _signed_sqrt(ps - pbm)
        self.ts, self.cutoff_hz = ts, cutoff_hz
        self.free = free
        self.known = {"inv_beta": 1.0 / c.bulk_modulus_Pa, "ks": c.valve_gain,
                      "cl": c.leakage_m3_per_s_Pa}
        filt = self._filt
        target = filt(c.area_m2 * v)
        dp = pam - pbm
        # (column name, chamber a column, chamber b column), filtered
        self.cols_a = {"inv_beta": filt(-va * dpa), "cl": filt(-dp)}
        self.cols_b = {"inv_beta": filt(vb * dpb), "cl": filt(-dp)}
        self.target = target
        # rows used: the interval k is good when both ends are good, widened by the settling
        # of the parallel filter
        good = keep[:-1] & keep[1:]
        good &= ~_dilate(~good, int(round(1.5 / (cutoff_hz * ts))))
        n_edge = int(round(3.0 / (cutoff_hz * ts)))
        good[:n_edge] = good[-n_edge:] = False
        # the filtered columns are band-limited: ~12 samples per period of the cut-off
        # carry all their information
        step = max(1, int(0.1 / (cutoff_hz * ts)))
        self.rows = np.flatnonzero(good)[::step]
        if self.rows.size < 100:
            raise InputError(f"log: only {self.rows.size} usable samples for the chamber "
                             "equations (stroke ends, saturation, faults left out)")
        self.names = [n for n in ("inv_beta", "ks", "cl") if free[n]]

    def _filt(self, x: np.ndarray) -> np.ndarray:
        return _lowpass(x, self.cutoff_hz, self.ts)

    def _spool(self, x: np.ndarray) -> np.ndarray:
        return spool_mean_opening(x, self.valve, self.ts)

    def _flow_cols(self, ce: float, cd: float) -> tuple[np.ndarray, np.ndarray]:
        u = self.ucs
        ue = self._spool(np.where(u > cd, u - cd, np.where(u < ce, u - ce, 0.0)))
        pos = ue >= 0
        qa = _SQRT2 * ue * np.where(pos, self.ga_pos, self.ga_neg)
        qb = _SQRT2 * ue * np.where(pos, self.gb_pos, self.gb_neg)
        return self._filt(qa), self._filt(qb)

    def _edge_cols(self, ce: float, cd: float) -> tuple[np.ndarray, ...]:
        """∂(flow column)/∂cd and ∂/∂ce (filtered), for the edges' covariance."""
        u = self.ucs
        above = self._spool((u > cd).astype(float))
        below = self._spool((u < ce).astype(float))
        out = []
        for ind, ga, gb in ((above, self.ga_pos, self.gb_pos), (below, self.ga_neg,
                                                                self.gb_neg)):
            out += [self._filt(-_SQRT2 * ind * ga), self._filt(-_SQRT2 * ind * gb)]
        return tuple(out)

    def system(self, ce: float, cd: float) -> tuple[np.ndarray, np.ndarray, list[str]]:
        qa, qb = self._flow_cols(ce, cd)
        r = self.rows
        cols_a = {**self.cols_a, "ks": qa}
        cols_b = {**self.cols_b, "ks": qb}
        ya, yb = self.target[r].copy(), self.target[r].copy()
        for name in ("inv_beta", "ks", "cl"):
            if not self.free[name]:  # known: move to the target side
                ya -= self.known[name] * cols_a[name][r]
                yb -= self.known[name] * cols_b[name][r]
        X = np.vstack([np.column_stack([cols_a[n][r] for n in self.names]),
                       np.column_stack([cols_b[n][r] for n in self.names])]) \
            if self.names else np.zeros((2 * r.size, 0))
        return X, np.concatenate([ya, yb]), self.names

    def solve(self, ce: float, cd: float) -> tuple[np.ndarray, float, np.ndarray, np.ndarray]:
        X, y, _ = self.system(ce, cd)
        if X.shape[1] == 0:
            return np.zeros(0), float(y @ y), X, y
        scale = np.linalg.norm(X, axis=0)
        scale[scale == 0] = 1.0
        theta, *_ = np.linalg.lstsq(X / scale, y, rcond=None)
        theta = theta / scale
        r = y - X @ theta
        return theta, float(r @ r), X, y

    def cost(self, ce: float, cd: float) -> float:
        """Stacked residual ‖y − Xθ‖² at the LS θ (normal equations: fast, for the search)."""
        X, y, _ = self.system(ce, cd)
        if X.shape[1] == 0:
            return float(y @ y)
        scale = np.linalg.norm(X, axis=0)
        scale[scale == 0] = 1.0
        Xs = X / scale
        g = Xs.T @ Xs
        b = Xs.T @ y
        try:
            theta = np.linalg.solve(g, b)
        except np.linalg.LinAlgError:
            theta = np.linalg.lstsq(Xs, y, rcond=None)[0]
        # edges whose fit needs 1/β ≤ 0 or Ks ≤ 0 are not physical: worse than no model
        for name in ("inv_beta", "ks"):
            if name in self.names and not theta[self.names.index(name)] > 0:
                return 10.0 * float(y @ y)
        return max(float(y @ y - b @ theta), 0.0)


def _search_edges(ch: _Chambers, valve: ValveParams, *, free: bool, span_V: float
                  ) -> tuple[float, float, dict[str, Any]]:
    """Dead-zone edges minimising the stacked residual: a 2-D grid, then Nelder–Mead."""
    from scipy.optimize import minimize

    ce, cd = valve.ce_V, valve.cd_V
    if not free:
        return ce, cd, {}
    lo_ce = max(min(ce - span_V, 2.0 * ce), -0.5 * valve.u_max_V)
    hi_cd = min(max(cd + span_V, 2.0 * cd), 0.5 * valve.u_max_V)
    bounds = {"ce": (lo_ce, 0.0), "cd": (0.0, hi_cd)}
    n_eval = 0

    s_ref = [1.0]

    def f(x: np.ndarray) -> float:
        nonlocal n_eval
        n_eval += 1
        return ch.cost(min(max(x[0], lo_ce), 0.0), min(max(x[1], 0.0), hi_cd)) / s_ref[0]

    g_ce = np.linspace(lo_ce, 0.0, 13)
    g_cd = np.linspace(0.0, hi_cd, 13)
    costs = np.array([[f(np.array([a, b])) for b in g_cd] for a in g_ce])
    s_ref[0] = max(float(costs.min()), 1e-300)
    costs = costs / s_ref[0]
    step = max(g_ce[1] - g_ce[0], g_cd[1] - g_cd[0])
    # the residual's valley is narrow and not always convex: Nelder–Mead from the three
    # best grid points, the best result
    best = None
    for flat in np.argsort(costs, axis=None)[:3]:
        i, j = np.unravel_index(int(flat), costs.shape)
        x0 = np.array([g_ce[i], g_cd[j]])
        simplex = np.array([x0, x0 + [0.5 * step, 0.0], x0 + [0.0, 0.5 * step]])
        res = minimize(f, x0, method="Nelder-Mead", bounds=[bounds["ce"], bounds["cd"]],
                       options={"initial_simplex": simplex, "xatol": 5e-4, "fatol": 1e-7,
                                "maxfev": 200})
        if best is None or res.fun < best.fun:
            best = res
    ce, cd = float(best.x[0]), float(best.x[1])
    return ce, cd, {"evaluations": n_eval, "bounds_V": bounds}


def _profile_interval(ch: _Chambers, name: str, ce: float, cd: float, s_min: float,
                      threshold: float, bounds: tuple[float, float]) -> tuple[float, float]:
    """Edge values whose stacked residual stays within ``threshold``·s_min (the other fixed)."""
    from scipy.optimize import brentq

    best = ce if name == "ce" else cd

    def excess(x: float) -> float:
        c = ch.cost(x, cd) if name == "ce" else ch.cost(ce, x)
        return c - threshold * s_min

    out = []
    for direction, limit in ((-1, bounds[0]), (1, bounds[1])):
        step, x = 0.002, best
        found = None
        while (x - limit) * direction < 0:
            x_new = best + direction * step
            if (x_new - limit) * direction >= 0:
                x_new = limit
            if excess(x_new) > 0:
                found = brentq(excess, min(x, x_new), max(x, x_new), xtol=1e-4)
                break
            x, step = x_new, 2.0 * step
        out.append(limit if found is None else float(found))
    return out[0], out[1]


# -- the public entry point ---------------------------------------------------------------

def _check_free(free: Iterable[str] | None) -> set[str]:
    if free is None:
        return set(FREE_GROUPS)
    if isinstance(free, str):
        free = [s for s in free.split(",") if s.strip()]
    out = set()
    for name in free:
        name = name.strip()
        if name not in FREE_GROUPS:
            raise ParameterError("free", f"unknown parameter group {name!r} (known: "
                                         f"{', '.join(FREE_GROUPS)})")
        out.add(name)
    return out


def _entry(value: float, std: float, start: float, unit: str, source: str,
           **extra: Any) -> dict[str, Any]:
    return {"value": float(value), "std": float(std), "start": float(start), "unit": unit,
            "source": source, **{k: (list(map(float, v)) if isinstance(v, tuple | list)
                                     else v) for k, v in extra.items()}}


def identify(
    log: Any,
    *,
    cylinder: CylinderParams = CylinderParams(),  # noqa: B008 (frozen, immutable)
    valve: ValveParams = ValveParams(),  # noqa: B008
    friction: LuGreFriction | StribeckFriction = LuGreFriction(),  # noqa: B008
    sensors: SensorParams = SensorParams(),  # noqa: B008
    gains: CascadeGains = CascadeGains(),  # noqa: B008
    free: Iterable[str] | str | None = None,
    validate: bool = True,
    controller_cylinder: CylinderParams | None = None,
    controller_valve: ValveParams | None = None,
    trajectory: Any = None,
    mech_cutoff_hz: float = 15.0,
    friction_cutoff_hz: float = 20.0,
    state_cutoff_hz: float = 200.0,
    min_speed_m_per_s: float = 3e-3,
    pre_cutoff_hz: float = 300.0,
    chamber_cutoff_hz: float = 8.0,
    stroke_margin: float = 0.9,
    edge_span_V: float = 1.5,
    window_s: float = 1.0,
    seed: int = 0,
    delay_samples: int | None = None,
    instrumental_variables: bool = False,
    iv_iterations: int = 2,
    refine: bool = True,
    refine_window_s: float = 0.1,
    refine_min_speed_m_per_s: float = 0.05,
) -> IdentificationResult:
    """Estimate an actuator's parameters from one logged run and validate the twin.

    Method, equations and what stays assumed: see the module docstring.

    Parameters
    ----------
    log : SimulationLog or pandas.DataFrame
        Columns ``t`` [s], ``y`` [m], ``pa``, ``pb`` [Pa], ``uc`` (or ``u``) [V] the command
        at the valve card, optionally ``yd`` [m] (the reference, for the closed-loop
        validation) and ``fault`` (non-zero rows are left out). Uniform sampling.
    cylinder, valve, friction, sensors, gains
        The starting parameters (a rig file's); the fixed ones stay as given. ``friction``
        is a `LuGreFriction` or a `StribeckFriction`; the twin keeps its type.
    free : iterable of str, str or None
        Groups to estimate, any of `FREE_GROUPS` (``"mass"``, ``"friction"``,
        ``"bulk_modulus"``, ``"valve_gain"``, ``"leakage"``, ``"deadzone"``); a str is split
        at commas; None (default) estimates all.
    validate : bool
        Run the open- and closed-loop validation (needs ``yd`` or a trajectory for the
        closed loop).
    controller_cylinder, controller_valve : optional
        What the controller of the logged run believed, for the closed-loop replay;
        default: the log's metadata (a `SimulationLog`), else the starting parameters.
    trajectory : Trajectory, optional
        The logged run's reference; default: the log metadata's knots, else the ``yd``
        column.
    mech_cutoff_hz : float
        Zero-phase low-pass of the sliding-samples static fit that starts the friction
        fit [Hz].
    friction_cutoff_hz : float
        Zero-phase low-pass (parallel filter) of the mechanical fit [Hz].
    state_cutoff_hz : float
        Bandwidth of the velocity the friction model is run along [Hz] (the fit is repeated
        at 1.75× this bandwidth and the change enters the standard deviations).
    min_speed_m_per_s : float
        Samples slower than this are left out of the static start fit [m/s].
    pre_cutoff_hz, chamber_cutoff_hz : float
        Pressure pre-filter and parallel filter of the chamber fit [Hz].
    stroke_margin : float
        Samples with |y| above this fraction of v/(2A) are left out.
    edge_span_V : float
        The dead-zone edges are searched within ±max(span, |edge|) of the start [V].
    window_s : float
        Window length of the open-loop replay [s].
    seed : int
        Sensor-noise seed of the closed-loop replay.
    delay_samples : int, optional
        Computation delay of the logged rig [whole samples]: the command logged at sample k
        reached the valve at k + delay_samples. The chamber fit and the open-loop replay
        use the command so delayed, the closed-loop replay runs the twin with this delay.
        Default: the log metadata's ``rig.delay_samples`` (a `SimulationLog`), else 0.
    instrumental_variables : bool
        Re-solve the linear part of the mechanical fit (M, viscous coefficient, offset; the
        Stribeck levels held) by instrumental variables (IDIM-IV): the instruments are the
        same columns computed from a noise-free closed-loop simulation of the current twin
        with the logged reference and controller (needs ``yd`` or a trajectory; skipped
        otherwise). Default False: it lowers the mean mass error only slightly
        (docs/SPEC.md §9).
    iv_iterations : int
        Simulate → re-solve iterations of the instrumental-variable step.
    refine : bool
        Refine the mass and the bulk modulus (those of them that are free) by simulation
        error: the logged command replayed on the twin over short windows of fast sliding,
        each window's start state estimated with them (`frictionnet.rig._refine`). Kept
        only when it lowers the replay error. Default True: it removes the 1–5 % mass bias
        of the equation error, which decides the compensated tracking error the twin
        predicts.
    refine_window_s : float
        Length of the refinement's windows [s].
    refine_min_speed_m_per_s : float
        The refinement's windows slide at least this fast throughout [m/s].

    Returns
    -------
    IdentificationResult

    Raises
    ------
    InputError
        Missing or bad columns, too little usable motion.
    ParameterError
        A bad setting (the message names it).
    """
    t_start = time.perf_counter()
    groups = _check_free(free)
    if not isinstance(friction, LuGreFriction | StribeckFriction):
        raise ParameterError("friction", "identification supports LuGreFriction and "
                                         f"StribeckFriction, got {type(friction).__name__}")
    for name, val in (("mech_cutoff_hz", mech_cutoff_hz), ("pre_cutoff_hz", pre_cutoff_hz),
                      ("chamber_cutoff_hz", chamber_cutoff_hz), ("window_s", window_s),
                      ("edge_span_V", edge_span_V), ("refine_window_s", refine_window_s),
                      ("refine_min_speed_m_per_s", refine_min_speed_m_per_s)):
        positive_number(name, val)
    if not 0 < stroke_margin < 1:
        raise ParameterError("stroke_margin", f"must be in (0, 1), got {stroke_margin}")
    if isinstance(iv_iterations, bool) or not isinstance(iv_iterations, int | np.integer) \
            or iv_iterations < 0:
        raise ParameterError("iv_iterations", f"must be an integer ≥ 0, got {iv_iterations!r}")
    if not (math.isfinite(min_speed_m_per_s) and min_speed_m_per_s >= 0):
        raise ParameterError("min_speed_m_per_s", f"must be ≥ 0, got {min_speed_m_per_s}")
    sig = _signals(log)
    if delay_samples is None:
        delay_samples = (sig.metadata.get("rig") or {}).get("delay_samples", 0) or 0
    if isinstance(delay_samples, bool) or not isinstance(delay_samples, int | np.integer) \
            or delay_samples < 0:
        raise ParameterError("delay_samples", f"must be an integer ≥ 0, got {delay_samples!r}")
    sig = dataclasses.replace(sig, delay=int(delay_samples))
    nyq = 0.5 / sig.ts
    for name, val in (("mech_cutoff_hz", mech_cutoff_hz), ("pre_cutoff_hz", pre_cutoff_hz),
                      ("chamber_cutoff_hz", chamber_cutoff_hz)):
        if not val < nyq:
            raise ParameterError(name, f"must be below the Nyquist frequency {nyq:g} Hz")

    # samples left out: stroke ends, saturation, faults (widened by the filters' settling)
    stroke = stroke_margin * cylinder.singular_position_m
    bad = (np.abs(sig.y) >= stroke) | (np.abs(sig.uc_applied) >= valve.u_max_V) | sig.fault
    keep = ~_dilate(bad, int(round(0.05 / sig.ts)))
    details: dict[str, Any] = {
        "samples": int(sig.t.size), "sample_period_s": sig.ts,
        "left_out": {"stroke_end": int(np.count_nonzero(np.abs(sig.y) >= stroke)),
                     "saturation": int(np.count_nonzero(np.abs(sig.uc) >= valve.u_max_V)),
                     "fault": int(np.count_nonzero(sig.fault))},
        "settings": {"mech_cutoff_hz": mech_cutoff_hz, "min_speed_m_per_s": min_speed_m_per_s,
                     "pre_cutoff_hz": pre_cutoff_hz, "chamber_cutoff_hz": chamber_cutoff_hz,
                     "stroke_margin": stroke_margin, "edge_span_V": edge_span_V,
                     "free": sorted(groups), "delay_samples": sig.delay},
    }
    estimates: dict[str, dict[str, Any]] = {}
    assumed: dict[str, str] = {
        "area_m2": "given (geometry)",
        "volume_m3": "given: one log only determines β/v, so v is taken from the start",
        "supply_pressure_Pa": "given", "return_pressure_Pa": "given",
        "u_max_V": "given (valve card)",
    }

    # 1. mechanics: mass and friction
    n_blocks = 10
    lugre = isinstance(friction, LuGreFriction)
    viscous_field = "sigma2_N_s_per_m" if lugre else "viscous_N_s_per_m"
    fit_kw = {"free_mass": "mass" in groups, "free_friction": "friction" in groups,
              "n_blocks": n_blocks}
    # the sliding samples' static fit (StribeckBaseline) starts the dynamic fit
    try:
        static = _fit_mechanics(sig, keep, cylinder, cutoff_hz=mech_cutoff_hz,
                                min_speed=max(min_speed_m_per_s, 0.03), **fit_kw)
        fc_start = static["values"].get("coulomb_N")
    except InputError:  # little fast sliding: start from the given friction instead
        fc_start = None
    mech = _fit_dynamic(sig, keep, cylinder, friction, cutoff_hz=friction_cutoff_hz,
                        state_cutoff_hz=state_cutoff_hz, coulomb_start_N=fc_start, **fit_kw)
    if mech["values"] and "friction" in groups:
        # model error: the friction model follows a band-limited velocity; the change of
        # the estimates with that bandwidth (×1.75) enters each standard deviation
        alt = _fit_dynamic(sig, keep, cylinder, friction, cutoff_hz=friction_cutoff_hz,
                           state_cutoff_hz=1.75 * state_cutoff_hz, coulomb_start_N=fc_start,
                           **fit_kw)
        for k, v in mech["values"].items():
            mech["std"][k] = math.hypot(mech["std"][k], abs(alt["values"][k] - v))
        mech["model"] += ("; std includes the change with the state-velocity bandwidth "
                          f"{state_cutoff_hz:g} → {1.75 * state_cutoff_hz:g} Hz")
    new_cyl: dict[str, float] = {}
    new_fric: dict[str, float] = {}
    mv, ms = mech["values"], mech["std"]
    if mv:
        src = "mechanics: A·pΔ = M·ÿ + FA + FL (" + mech["model"] + ")"
        details["mechanics"] = {"model": mech["model"], "samples": mech["n"],
                                "relative_error": mech["relative_error"],
                                "autocorrelation_time_samples": mech["tau"]}
    if "mass" in groups:
        new_cyl["mass_kg"] = mv["mass_kg"]
        estimates["mass_kg"] = _entry(mv["mass_kg"], ms["mass_kg"], cylinder.mass_kg, "kg",
                                      src)
    else:
        assumed["mass_kg"] = "given (not free)"
    fric_names = ("coulomb_N", "static_N", "stribeck_velocity_m_per_s", viscous_field)
    if "friction" in groups:
        units = {"coulomb_N": "N", "static_N": "N", "stribeck_velocity_m_per_s": "m/s",
                 viscous_field: "N·s/m"}
        fc = max(mv["coulomb_N"], 1e-6)
        new_fric = {"coulomb_N": fc, "static_N": max(mv["static_N"], fc),
                    "stribeck_velocity_m_per_s": max(mv["stribeck_velocity_m_per_s"], 1e-6),
                    viscous_field: max(mv[viscous_field], 0.0)}
        for name in fric_names:
            estimates[name] = _entry(mv[name], ms[name], getattr(friction, name), units[name],
                                     src)
        new_cyl["load_force_N"] = mv["load_force_N"]
        estimates["load_force_N"] = _entry(
            mv["load_force_N"], ms["load_force_N"], cylinder.load_force_N, "N", src,
            note="FL + friction offset: one log only gives their sum; the twin puts it in "
                 "the load force")
        if lugre:
            assumed["sigma0_N_per_m"] = ("LuGre bristle stiffness: only presliding data "
                                         "(small, slow moves) shows it; kept from the start")
            assumed["sigma1_N_s_per_m"] = ("LuGre bristle damping: only presliding data "
                                           "shows it; kept from the start")
        else:
            for f in ("smooth_sign_m_per_s", "stick_velocity_m_per_s",
                      "stick_damping_N_s_per_m"):
                assumed[f] = "static-model setting; kept from the start"
    else:
        for f in (*fric_names, "load_force_N"):
            assumed[f] = "given (not free)"

    # 2. chambers: 1/β, Ks, Cl for given edges; the edges by a bounded search
    free_ch = {"inv_beta": "bulk_modulus" in groups, "ks": "valve_gain" in groups,
               "cl": "leakage" in groups}
    ce, cd = valve.ce_V, valve.cd_V
    if any(free_ch.values()) or "deadzone" in groups:
        ch = _Chambers(sig, keep, cylinder, valve, pre_cutoff_hz=pre_cutoff_hz,
                       cutoff_hz=chamber_cutoff_hz, free=free_ch)
        ce, cd, search = _search_edges(ch, valve, free="deadzone" in groups, span_V=edge_span_V)
        theta, s_min, X, y = ch.solve(ce, cd)
        resid = y - X @ theta if X.shape[1] else y
        n_rows = ch.rows.size
        # covariance: LS on (θ, edges) with the Jacobian, inflated by the autocorrelation
        tau = max(_autocorr_time(resid[:n_rows], int(3.0 / (chamber_cutoff_hz * sig.ts))),
                  _autocorr_time(resid[n_rows:], int(3.0 / (chamber_cutoff_hz * sig.ts))))
        names = list(ch.names)
        J = X
        ks_hat = theta[names.index("ks")] if "ks" in names else cylinder.valve_gain
        if "deadzone" in groups:
            d_cd_a, d_cd_b, d_ce_a, d_ce_b = ch._edge_cols(ce, cd)
            r = ch.rows
            J = np.column_stack([X, ks_hat * np.concatenate([d_ce_a[r], d_ce_b[r]]),
                                 ks_hat * np.concatenate([d_cd_a[r], d_cd_b[r]])])
            names = [*names, "ce", "cd"]
        dof = max(1, resid.size - J.shape[1])
        sigma2 = float(resid @ resid) / dof
        scale = np.linalg.norm(J, axis=0)
        scale[scale == 0] = 1.0
        cov = sigma2 * tau * np.linalg.pinv((J / scale).T @ (J / scale)) / np.outer(scale,
                                                                                    scale)
        ls_std = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        block = np.concatenate([ch.rows, ch.rows]) * n_blocks // sig.t.size
        jk_std = _jackknife_std(J, resid, block, n_blocks) if J.shape[1] else ls_std
        std = dict(zip(names, np.maximum(ls_std, jk_std), strict=True))
        val = dict(zip(ch.names, theta, strict=True))
        src = "chambers: (v/β)·ṗ = ±Q(ue) ∓ A·ẏ ∓ Cl·pΔ (stacked LS)"
        details["chambers"] = {
            "samples": int(n_rows), "relative_error": float(
                math.sqrt(s_min) / max(np.linalg.norm(y), 1e-300)),
            "autocorrelation_time_samples": tau, **search}
        if free_ch["inv_beta"]:
            inv_b = val["inv_beta"]
            if not inv_b > 0:
                raise InputError("log: the chamber regression gave a non-positive 1/β; the "
                                 "pressures do not follow the valve command (check the "
                                 "columns and their units, the computation delay "
                                 "delay_samples, the valve's spool dynamics, and that the "
                                 "log moves with the valve open beyond its dead zone)")
            beta = 1.0 / inv_b
            new_cyl["bulk_modulus_Pa"] = beta
            estimates["bulk_modulus_Pa"] = _entry(beta, std["inv_beta"] * beta * beta,
                                                  cylinder.bulk_modulus_Pa, "Pa", src,
                                                  note="with the volume v given")
        else:
            assumed["bulk_modulus_Pa"] = "given (not free)"
        if free_ch["ks"]:
            if not val["ks"] > 0:
                raise InputError("log: the chamber regression gave a non-positive valve "
                                 "gain; check the command column 'uc' and its sign")
            new_cyl["valve_gain"] = val["ks"]
            estimates["valve_gain"] = _entry(val["ks"], std["ks"], cylinder.valve_gain,
                                             "m⁴ V⁻¹ s⁻¹ N^-1/2", src)
        else:
            assumed["valve_gain"] = "given (not free)"
        if free_ch["cl"]:
            new_cyl["leakage_m3_per_s_Pa"] = max(val["cl"], 0.0)
            estimates["leakage_m3_per_s_Pa"] = _entry(val["cl"], std["cl"],
                                                      cylinder.leakage_m3_per_s_Pa,
                                                      "m³/(s·Pa)", src)
        else:
            assumed["leakage_m3_per_s_Pa"] = "given (not free)"
        if "deadzone" in groups:
            threshold = 1.0 + 4.0 * tau / max(1, y.size)
            for name, value, start in (("ce_V", ce, valve.ce_V), ("cd_V", cd, valve.cd_V)):
                key = name[:2]
                lo, hi = _profile_interval(ch, key, ce, cd, s_min, threshold,
                                           search["bounds_V"][key])
                interval = (min(lo, value - 2.0 * std[key]), max(hi, value + 2.0 * std[key]))
                estimates[name] = _entry(value, std[key], start, "V",
                                         "chambers: bounded search of the stacked residual",
                                         interval_2sigma=list(interval))
        else:
            assumed["ce_V"] = assumed["cd_V"] = "given (not free)"
    else:
        for f in ("bulk_modulus_Pa", "valve_gain", "leakage_m3_per_s_Pa", "ce_V", "cd_V"):
            assumed[f] = "given (not free)"

    twin_cyl = dataclasses.replace(cylinder, **new_cyl)
    twin_valve = dataclasses.replace(valve, ce_V=min(ce, 0.0), cd_V=max(cd, 0.0))
    twin_fric = dataclasses.replace(friction, **new_fric)
    lin_free = [k for k in ("mass_kg", viscous_field, "load_force_N") if k in mv]
    if instrumental_variables and iv_iterations > 0 and lin_free:
        setup = _closed_loop_setup(sig, gains, start_cylinder=cylinder, start_valve=valve,
                                   controller_cylinder=controller_cylinder,
                                   controller_valve=controller_valve, trajectory=trajectory)
        if setup is not None:
            quiet = dataclasses.replace(sensors, position_noise_m=0.0, pressure_noise_Pa=0.0)
            levels = (np.array([mv["coulomb_N"], mv["static_N"],
                                mv["stribeck_velocity_m_per_s"]])
                      if "friction" in groups else None)
            history: list[dict[str, float]] = []
            iv_val = {k: float(mv[k]) for k in lin_free}
            iv_std = {k: float(ms[k]) for k in lin_free}
            cyl_i, fric_i = twin_cyl, twin_fric
            failed = ""
            for _ in range(iv_iterations):
                try:
                    run = simulate(setup[0], setup[1], cylinder=cyl_i, valve=twin_valve,
                                   friction=fric_i, sensors=quiet, ts_s=sig.ts, seed=seed,
                                   duration_s=float(sig.t[-1] - sig.t[0]),
                                   y0_m=float(sig.y[0]), delay_samples=sig.delay)
                except InputError as exc:
                    failed = f"simulation failed: {exc}"
                    break
                y_sim = run.frame["y"].to_numpy()
                if y_sim.size < sig.t.size:
                    failed = "the simulation is shorter than the log"
                    break
                iv = _fit_dynamic(sig, keep, cylinder, friction, cutoff_hz=friction_cutoff_hz,
                                  state_cutoff_hz=state_cutoff_hz, levels=levels,
                                  instrument_y=y_sim[: sig.t.size], **fit_kw)
                # weak instruments (short logs) can throw the IV solution far off: it must
                # stay within 3σ of the least-squares one (and the mass positive)
                far = [k for k in lin_free if not abs(iv["values"][k] - mv[k]) <= 3.0 * ms[k]]
                if far or iv["values"].get("mass_kg", 1.0) <= 0:
                    failed = ("IV solution more than 3σ from least squares in "
                              + ", ".join(far or ["mass_kg"]))
                    break
                for k in lin_free:
                    iv_val[k] = float(iv["values"][k])
                    iv_std[k] = max(float(ms[k]), float(iv["std"][k]))
                history.append(dict(iv_val))
                cyl_i = dataclasses.replace(cyl_i, **{k: iv_val[k] for k in
                                                      ("mass_kg", "load_force_N") if k in iv_val})
                if viscous_field in iv_val:
                    fric_i = dataclasses.replace(fric_i, **{viscous_field:
                                                            max(iv_val[viscous_field], 0.0)})
            if failed:
                details["instrumental_variables"] = {
                    "rejected": failed + "; the least-squares estimates are kept",
                    "iterations": history}
            else:
                twin_cyl, twin_fric = cyl_i, fric_i
                for k in lin_free:
                    mv[k], ms[k] = iv_val[k], iv_std[k]
                    estimates[k]["value"] = iv_val[k]
                    estimates[k]["std"] = iv_std[k]
                    estimates[k]["source"] += ("; IDIM-IV (instruments from a noise-free "
                                               "closed-loop simulation of the twin)")
                details["instrumental_variables"] = {"iterations": history}
    refined = [k for k, g in (("mass_kg", "mass"), ("bulk_modulus_Pa", "bulk_modulus"))
               if g in groups]
    if refine and refined:
        twin_cyl = _refine_twin(sig, keep, twin_cyl, twin_valve, twin_fric, sensors,
                                refined, estimates, details, window_s=refine_window_s,
                                min_speed=refine_min_speed_m_per_s)
    details["identify_s"] = time.perf_counter() - t_start
    validation: dict[str, Any] = {}
    traces: dict[str, Any] = {}
    if validate:
        validation["open_loop"] = _validate_open_loop(sig, keep, mech, twin_cyl, twin_valve,
                                                      twin_fric, window_s=window_s,
                                                      traces=traces)
        validation["closed_loop"] = _validate_closed_loop(
            sig, twin_cyl, twin_valve, twin_fric, sensors, gains, start_cylinder=cylinder,
            start_valve=valve,
            controller_cylinder=controller_cylinder, controller_valve=controller_valve,
            trajectory=trajectory, seed=seed, traces=traces)
        details["validate_s"] = time.perf_counter() - t_start - details["identify_s"]
        poor = _poor_validation(validation)
        if poor:
            validation["warning"] = ("the twin does not reproduce the log: " + "; ".join(poor)
                                     + " — check the computation delay, the valve's spool "
                                       "dynamics and the start parameters")
            _log.warning("identify: %s", validation["warning"])
    return IdentificationResult(cylinder=twin_cyl, valve=twin_valve, friction=twin_fric,
                                sensors=sensors, gains=gains, estimates=estimates,
                                assumed=assumed, validation=validation, details=details,
                                traces=traces)


#: Validation figures below which a twin is reported as not reproducing its log.
_POOR = {"velocity_fit_percent": ("open_loop", 80.0, "open-loop velocity fit"),
         "load_pressure_fit_percent": ("open_loop", 60.0, "open-loop load-pressure fit"),
         "tracking_error_fit_percent": ("closed_loop", 50.0, "closed-loop tracking-error fit")}


def _poor_validation(validation: dict[str, Any]) -> list[str]:
    """The validation figures that say the twin is poor (fit % below `_POOR`'s limits, a
    tracking-error RMS of twin and log more than 25 % apart).
    """
    out = []
    for key, (part, limit, label) in _POOR.items():
        value = validation.get(part, {}).get(key)
        if value is not None and math.isfinite(value) and value < limit:
            out.append(f"{label} {value:.1f} % (< {limit:g} %)")
    ratio = validation.get("closed_loop", {}).get("tracking_error_rms_ratio")
    if ratio is not None and math.isfinite(ratio) and not 0.8 <= ratio <= 1.25:
        out.append(f"tracking-error RMS twin/log {ratio:.2f}")
    return out


def _refine_twin(sig: _Signals, keep: np.ndarray, cylinder: CylinderParams,
                 valve: ValveParams, friction: Any, sensors: SensorParams, names: list[str],
                 estimates: dict[str, dict[str, Any]], details: dict[str, Any], *,
                 window_s: float, min_speed: float) -> CylinderParams:
    """Output-error refinement of ``names`` (`refine_by_simulation_error`); updates
    ``estimates`` and ``details["simulation_error"]``, returns the refined cylinder (the
    given one when the refinement is skipped or rejected).
    """
    ue = sig.valve_opening(valve)
    noise = (sensors.pressure_noise_Pa or 2e4, sensors.pressure_noise_Pa or 2e4,
             sensors.position_noise_m or 5e-6)
    out = refine_by_simulation_error(
        y_m=sig.y, pa_Pa=sig.pa, pb_Pa=sig.pb,
        velocity_m_per_s=sig.smooth_velocity, ue_V=ue,
        ts_s=sig.ts, keep=keep, cylinder=cylinder, friction=friction, valve=valve,
        names=tuple(names),
        window_s=window_s, min_speed_m_per_s=min_speed, noise=noise,
        fixed_std={k: e["std"] for k, e in estimates.items() if k not in names
                   and k not in ("ce_V", "cd_V", "leakage_m3_per_s_Pa")})
    if "rejected" not in out:
        far = [k for k in names if not 0.5 <= out["values"][k] / getattr(cylinder, k) <= 2.0]
        if far:
            out["rejected"] = "moved more than ×2 from the equation error in " + ", ".join(far)
        elif not out["cost_end"] < out["cost_start"]:
            out["rejected"] = "did not lower the replay error"
    if "rejected" in out:
        out["rejected"] += "; the equation-error estimates are kept"
        _log.info("simulation-error refinement: %s", out["rejected"])
        details["simulation_error"] = out
        return cylinder
    for k in names:
        estimates[k]["equation_error"] = {"value": estimates[k]["value"],
                                          "std": estimates[k]["std"]}
        estimates[k]["value"] = out["values"][k]
        estimates[k]["std"] = out["std"][k]
        estimates[k]["source"] += (f"; refined by simulation error ({out['windows']} "
                                   f"windows of {out['window_s']:g} s, open-loop replay)")
    details["simulation_error"] = out
    return dataclasses.replace(cylinder, **out["values"])


# -- validation ---------------------------------------------------------------------------

def _validate_open_loop(sig: _Signals, keep: np.ndarray, mech: dict[str, Any],
                        cylinder: CylinderParams, valve: ValveParams, friction: Any, *,
                        window_s: float, compare_hz: float = 15.0,
                        traces: dict[str, Any] | None = None) -> dict[str, Any]:
    ts = sig.ts
    n_win = max(2, int(round(window_s / ts)))
    vel, y = sig.smooth_velocity, sig.smooth_y  # start states
    v_ref = np.gradient(_lowpass(sig.y, compare_hz, ts, order=2), ts)
    pa = _lowpass(sig.pa, 50.0, ts)  # start states
    pb = _lowpass(sig.pb, 50.0, ts)
    margin = int(round(0.2 / ts))
    starts = np.arange(margin, sig.t.size - n_win - margin, n_win)
    starts = np.array([s for s in starts if keep[s: s + n_win].all()], dtype=np.int64)
    if starts.size == 0:
        return {"windows": 0}
    fric_force = mech["force"] - cylinder.mass_kg * mech["acceleration"] - cylinder.load_force_N
    x0 = np.column_stack([y[starts], vel[starts], pa[starts], pb[starts],
                          _bristle_state(friction, vel[starts], fric_force[starts])])
    ue = sig.valve_opening(valve)
    sim = replay_open_loop(cylinder=cylinder, friction=friction, x0=x0, starts=starts,
                           ue_V=ue, n_steps=n_win, ts_s=ts, valve=valve)
    idx = (starts[:, None] + np.arange(n_win)[None, :]).ravel()
    # both sides through the same zero-phase low-pass (the log's noise and the replay's
    # stick-slip ripple above it are not the twin's business), window by window
    ok = np.all(np.isfinite(sim), axis=(1, 2))
    sim = np.nan_to_num(sim)
    def lp(x: np.ndarray) -> np.ndarray:  # along each window (axis 1)
        return _lowpass(x.T, compare_hz, ts, order=2).T if n_win > 30 else x

    v_hat = lp(sim[:, :, 1])
    p_hat = lp(sim[:, :, 2] - sim[:, :, 3])
    v_hat[~ok] = np.nan
    pd_raw = (sig.pa - sig.pb)[idx].reshape(starts.size, n_win)
    pd_log = lp(pd_raw)
    if traces is not None:
        traces["open_loop"] = {"t_s": sig.t[idx].reshape(starts.size, n_win),
                               "v_log": v_ref[idx].reshape(starts.size, n_win),
                               "v_twin": v_hat.copy(), "p_log": pd_log.copy(),
                               "p_twin": p_hat.copy()}
    v_hat, p_hat, pd_log = v_hat.ravel(), p_hat.ravel(), pd_log.ravel()
    good = np.isfinite(v_hat)
    idx, v_hat, p_hat, pd_log = idx[good], v_hat[good], p_hat[good], pd_log[good]
    return {"windows": int(starts.size), "window_s": n_win * ts,
            "velocity_fit_percent": fit_percent(v_ref[idx], v_hat),
            "load_pressure_fit_percent": fit_percent(pd_log, p_hat),
            "windows_diverged": int(np.count_nonzero(~ok)),
            "compared_below_hz": compare_hz,
            "reference": "log velocity: zero-phase low-pass + central differences; both sides "
                         f"low-passed at {compare_hz:g} Hz (zero-phase), window by window"}


def _bristle_state(friction: Any, v: np.ndarray, fa: np.ndarray) -> np.ndarray:
    """Initial LuGre bristle deflection z matching the friction force (0 for static models)."""
    if not isinstance(friction, LuGreFriction):
        return np.zeros_like(v)
    gs = friction.coulomb_N + (friction.static_N - friction.coulomb_N) * np.exp(
        -(v / friction.stribeck_velocity_m_per_s) ** 2)
    f_bristle = fa - friction.sigma2_N_s_per_m * v
    return np.clip(f_bristle, -gs, gs) / friction.sigma0_N_per_m


def _log_params(meta: Mapping[str, Any], cylinder: CylinderParams, valve: ValveParams
                ) -> tuple[CylinderParams, ValveParams]:
    """What the logged run's controller believed, from its metadata (else the given ones)."""
    law = (meta.get("controller") or {}).get("law_params") or {}
    dz = (meta.get("controller") or {}).get("deadzone") or {}
    cyl_fields = {f.name for f in dataclasses.fields(CylinderParams)}
    changes = {k: float(v) for k, v in law.items() if k in cyl_fields}
    try:
        cyl = dataclasses.replace(cylinder, **changes)
        val = dataclasses.replace(valve, **{k: float(dz[k]) for k in ("ce_V", "cd_V", "u_max_V")
                                            if k in dz})
    except (ParameterError, TypeError, ValueError):
        return cylinder, valve
    return cyl, val


def _closed_loop_setup(sig: _Signals, gains: CascadeGains, *, start_cylinder: CylinderParams,
                       start_valve: ValveParams, controller_cylinder: CylinderParams | None,
                       controller_valve: ValveParams | None, trajectory: Any
                       ) -> tuple[Any, Any, CylinderParams, ValveParams] | None:
    """The logged run's reference and controller (None without a reference)."""
    meta = sig.metadata
    traj = trajectory
    if traj is None:
        tmeta = meta.get("trajectory") or {}
        if tmeta.get("t_knots_s") and tmeta.get("y_knots_m"):
            traj = Trajectory(tuple(tmeta["t_knots_s"]), tuple(tmeta["y_knots_m"]),
                              name=str(tmeta.get("name", "logged")))
        elif sig.yd is not None:
            traj = reference_trajectory(sig.t, sig.yd, name="logged yd", source="log")
        else:
            return None
    ctrl_cyl, ctrl_valve = _log_params(meta, start_cylinder, start_valve)
    if controller_cylinder is not None:
        ctrl_cyl = controller_cylinder
    if controller_valve is not None:
        ctrl_valve = controller_valve
    if abs(gains.ts_s - sig.ts) > 1e-9 * sig.ts:
        gains = gains.with_(ts_s=sig.ts)
    controller = CascadeController(traj, cylinder=ctrl_cyl, valve=ctrl_valve, gains=gains)
    return controller, traj, ctrl_cyl, ctrl_valve


def _validate_closed_loop(sig: _Signals, cylinder: CylinderParams, valve: ValveParams,
                          friction: Any, sensors: SensorParams, gains: CascadeGains, *,
                          start_cylinder: CylinderParams, start_valve: ValveParams,
                          controller_cylinder: CylinderParams | None,
                          controller_valve: ValveParams | None, trajectory: Any,
                          seed: int, traces: dict[str, Any] | None = None) -> dict[str, Any]:
    setup = _closed_loop_setup(sig, gains, start_cylinder=start_cylinder,
                               start_valve=start_valve,
                               controller_cylinder=controller_cylinder,
                               controller_valve=controller_valve, trajectory=trajectory)
    if setup is None:
        return {"skipped": "no reference: the log has no 'yd' column"}
    controller, traj, ctrl_cyl, ctrl_valve = setup
    duration = float(sig.t[-1] - sig.t[0])
    try:
        twin = simulate(controller, traj, cylinder=cylinder, valve=valve, friction=friction,
                        sensors=sensors, ts_s=sig.ts, seed=seed, duration_s=duration,
                        y0_m=float(sig.y[0]), delay_samples=sig.delay)
    except InputError as exc:
        return {"failed": str(exc)}
    f = twin.frame
    n = min(len(f), sig.t.size)
    yd_log = sig.yd[:n] if sig.yd is not None else f["yd"].to_numpy()[:n]
    e_log = sig.y[:n] - yd_log
    e_twin = f["y"].to_numpy()[:n] - f["yd"].to_numpy()[:n]
    pd_log = _lowpass(sig.pa[:n] - sig.pb[:n], 50.0, sig.ts)
    pd_twin = _lowpass(f["pa"].to_numpy()[:n] - f["pb"].to_numpy()[:n], 50.0, sig.ts)
    rms_log = float(np.sqrt(np.mean(e_log ** 2)))
    rms_twin = float(np.sqrt(np.mean(e_twin ** 2)))
    if traces is not None:
        traces["closed_loop"] = {"t_s": sig.t[:n].copy(), "e_log_m": e_log, "e_twin_m": e_twin}
    return {
        "controller": "cascade (CC, no friction feed-forward)",
        "delay_samples": sig.delay,
        "controller_believes": {"cylinder": ctrl_cyl.to_dict(), "valve": ctrl_valve.to_dict()},
        "tracking_error_fit_percent": fit_percent(e_log, e_twin),
        "load_pressure_fit_percent": fit_percent(pd_log, pd_twin),
        # the command carries the sensor noise through the controller (another noise
        # realisation in the twin): compared below 20 Hz
        "command_fit_percent": fit_percent(_lowpass(sig.uc[:n], 20.0, sig.ts),
                                           _lowpass(f["uc"].to_numpy()[:n], 20.0, sig.ts)),
        "tracking_error_rms_log_m": rms_log,
        "tracking_error_rms_twin_m": rms_twin,
        "tracking_error_rms_ratio": rms_twin / rms_log if rms_log > 0 else math.nan,
    }
