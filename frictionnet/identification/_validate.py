"""Validation of a twin: the logged command replayed open loop window by window, the logged
reference tracked closed loop by the cascade controller, and the rule that calls a twin poor.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..control import CascadeGains
from ..errors import InputError, ParameterError
from ..params import CylinderParams, ValveParams
from ..rig import LuGreFriction, RigConfig, replay_open_loop, simulate
from ..trajectory import Trajectory, reference_trajectory
from ._signals import Signals, lowpass
from ._stats import fit_percent

__all__ = ["LoggedRun", "LoggedController", "logged_controller", "logged_run", "validate_twin",
           "poor_validation", "POOR_LIMITS", "GUESSED"]

_log = logging.getLogger(__name__)

#: Validation figures below which a twin is reported as not reproducing its log.
POOR_LIMITS = {"velocity_fit_percent": ("open_loop", 80.0, "open-loop velocity fit"),
               "load_pressure_fit_percent": ("open_loop", 60.0, "open-loop load-pressure fit"),
               "tracking_error_fit_percent": ("closed_loop", 50.0,
                                              "closed-loop tracking-error fit")}


@dataclass(frozen=True)
class LoggedController:
    """The controller that ran the logged run, as far as the log's metadata, the start rig
    file and the options tell, and where each part came from.

    Attributes
    ----------
    gains : CascadeGains
        Its gains, at the log's sample period.
    cylinder, valve : CylinderParams, ValveParams
        What it believed about the rig (the law's parameters, the dead-zone compensation).
    sources : dict
        ``"gains"`` and ``"beliefs"`` -> ``"options"``, ``"LOG.json"``, ``"start rig"`` or
        ``"paper preset (guessed)"``.
    """

    gains: CascadeGains
    cylinder: CylinderParams
    valve: ValveParams
    sources: dict[str, str]

    @property
    def guessed(self) -> bool:
        """Whether any part is the paper preset's, not the logged run's."""
        return any(v.endswith(GUESSED) for v in self.sources.values())

    def to_dict(self) -> dict[str, Any]:
        """For the report: sources, gains and beliefs."""
        return {"sources": dict(self.sources), "guessed": self.guessed,
                "gains": self.gains.to_dict(), "believes": {"cylinder": self.cylinder.to_dict(),
                                                            "valve": self.valve.to_dict()}}


#: The source of a controller part that nothing gave.
GUESSED = "paper preset (guessed)"


@dataclass(frozen=True)
class LoggedRun:
    """The logged run's reference and the controller that ran it."""

    trajectory: Any
    controller: LoggedController

    @property
    def cylinder(self) -> CylinderParams:
        """What the controller believed about the cylinder."""
        return self.controller.cylinder

    @property
    def valve(self) -> ValveParams:
        """What the controller believed about the valve."""
        return self.controller.valve

    @property
    def gains(self) -> CascadeGains:
        """The controller's gains."""
        return self.controller.gains

    def on(self, plant: RigConfig, sig: Signals) -> RigConfig:
        """``plant`` run by this controller, with the log's computation delay."""
        return plant.replace(gains=self.gains, controller_cylinder=self.cylinder,
                             controller_valve=self.valve, delay_samples=sig.delay)


def _metadata_gains(meta: Mapping[str, Any]) -> CascadeGains | None:
    """The controller gains recorded in a log's metadata (``controller.gains``), or None."""
    gains = (meta.get("controller") or {}).get("gains") if isinstance(
        meta.get("controller"), Mapping) else None
    if not isinstance(gains, Mapping):
        return None
    known = {f.name for f in dataclasses.fields(CascadeGains)}
    try:
        return CascadeGains(**{k: float(v) for k, v in gains.items() if k in known})
    except (ParameterError, TypeError, ValueError):
        return None


def _metadata_beliefs(meta: Mapping[str, Any], cylinder: CylinderParams, valve: ValveParams
                      ) -> tuple[CylinderParams, ValveParams] | None:
    """What the logged run's controller believed, from its metadata (``law_params``,
    ``deadzone``), the fields it does not give from ``cylinder``/``valve``; None without.
    """
    ctrl = meta.get("controller") if isinstance(meta.get("controller"), Mapping) else {}
    law = ctrl.get("law_params") if isinstance(ctrl.get("law_params"), Mapping) else {}
    dz = ctrl.get("deadzone") if isinstance(ctrl.get("deadzone"), Mapping) else {}
    cyl_fields = {f.name for f in dataclasses.fields(CylinderParams)}
    changes = {k: v for k, v in law.items() if k in cyl_fields}
    edges = {k: dz[k] for k in ("ce_V", "cd_V", "u_max_V") if k in dz}
    if not changes and not edges:
        return None
    try:
        cyl = dataclasses.replace(cylinder, **{k: float(v) for k, v in changes.items()})
        val = dataclasses.replace(valve, **{k: float(v) for k, v in edges.items()})
    except (ParameterError, TypeError, ValueError):
        return None
    return cyl, val


#: The gains that make a controller: given all, nothing of it is guessed.
_KEY_GAINS = ("kp_per_s", "kd_N_s_per_m", "lambda_per_s")


def logged_controller(sig: Signals, start: RigConfig, *, start_given: bool,
                      gains: CascadeGains | Mapping[str, float] | None = None
                      ) -> LoggedController:
    """The logged run's controller: the gains from ``gains`` (a `CascadeGains`, or some of
    its fields over the next source), else the log's metadata, else the start rig (when one
    was given), else the paper's; the beliefs from the metadata, else the start rig's
    (``controller_cylinder``/``controller_valve`` or its parameters), else the paper's.
    Parts nobody gave are marked `GUESSED`.
    """
    meta = sig.metadata
    paper = RigConfig()
    sources = {}
    if isinstance(gains, CascadeGains):
        g, sources["gains"] = gains, "options"
    else:
        if (logged := _metadata_gains(meta)) is not None:
            g, sources["gains"] = logged, "LOG.json"
        elif start_given:
            g, sources["gains"] = start.gains, "start rig"
        else:
            g, sources["gains"] = paper.gains, GUESSED
        if gains:
            g = g.with_(**dict(gains))
            base = sources["gains"]
            if base == GUESSED and all(k in gains for k in _KEY_GAINS):
                sources["gains"] = "options"
            else:
                sources["gains"] = f"options ({', '.join(sorted(gains))}) over {base}"
    if abs(g.ts_s - sig.ts) > 1e-9 * sig.ts:
        g = g.with_(ts_s=sig.ts)
    base = (start.believed_cylinder, start.believed_valve) if start_given else (
        paper.cylinder, paper.valve)
    beliefs = _metadata_beliefs(meta, *base)
    if beliefs is not None:
        sources["beliefs"] = "LOG.json"
    elif start_given:
        beliefs, sources["beliefs"] = base, "start rig"
    else:
        beliefs, sources["beliefs"] = base, GUESSED
    return LoggedController(gains=g, cylinder=beliefs[0], valve=beliefs[1], sources=sources)


def logged_run(sig: Signals, controller: LoggedController,
               trajectory: Any = None) -> LoggedRun | None:
    """The logged run's reference (``trajectory``, else the metadata's knots, else the ``yd``
    column; None without one) and its controller.
    """
    meta = sig.metadata
    traj = trajectory
    if traj is None:
        tmeta = meta.get("trajectory") if isinstance(meta.get("trajectory"), Mapping) else {}
        if tmeta.get("t_knots_s") and tmeta.get("y_knots_m"):
            traj = Trajectory(tuple(tmeta["t_knots_s"]), tuple(tmeta["y_knots_m"]),
                              name=str(tmeta.get("name", "logged")))
        elif sig.yd is not None:
            traj = reference_trajectory(sig.t, sig.yd, name="logged yd", source="log")
        else:
            return None
    return LoggedRun(trajectory=traj, controller=controller)


def _bristle_state(friction: Any, v: np.ndarray, fa: np.ndarray) -> np.ndarray:
    """Initial LuGre bristle deflection z matching the friction force (0 for static models)."""
    if not isinstance(friction, LuGreFriction):
        return np.zeros_like(v)
    gs = friction.coulomb_N + (friction.static_N - friction.coulomb_N) * np.exp(
        -(v / friction.stribeck_velocity_m_per_s) ** 2)
    f_bristle = fa - friction.sigma2_N_s_per_m * v
    return np.clip(f_bristle, -gs, gs) / friction.sigma0_N_per_m


def validate_open_loop(sig: Signals, keep: np.ndarray, force: np.ndarray,
                       acceleration: np.ndarray, twin: RigConfig, *, window_s: float,
                       compare_hz: float = 15.0, traces: dict[str, Any] | None = None
                       ) -> dict[str, Any]:
    """Replay the logged command on ``twin`` over windows of ``window_s``, each from the
    logged state (``force`` and ``acceleration``, the mechanical fit's filtered A·pΔ and ÿ,
    give the start friction state); fit % of velocity and load pressure below ``compare_hz``.
    """
    cylinder, valve, friction = twin.cylinder, twin.valve, twin.friction
    ts = sig.ts
    n_win = max(2, int(round(window_s / ts)))
    vel, y = sig.smooth_velocity, sig.smooth_y  # start states
    v_ref = np.gradient(lowpass(sig.y, compare_hz, ts, order=2), ts)
    pa = lowpass(sig.pa, 50.0, ts)  # start states
    pb = lowpass(sig.pb, 50.0, ts)
    margin = int(round(0.2 / ts))
    starts = np.arange(margin, sig.t.size - n_win - margin, n_win)
    starts = np.array([s for s in starts if keep[s: s + n_win].all()], dtype=np.int64)
    if starts.size == 0:
        return {"windows": 0}
    fric_force = force - cylinder.mass_kg * acceleration - cylinder.load_force_N
    x0 = np.column_stack([y[starts], vel[starts], pa[starts], pb[starts],
                          _bristle_state(friction, vel[starts], fric_force[starts])])
    sim = replay_open_loop(cylinder=cylinder, friction=friction, x0=x0, starts=starts,
                           ue_V=sig.valve_opening(valve), n_steps=n_win, ts_s=ts, valve=valve)
    idx = (starts[:, None] + np.arange(n_win)[None, :]).ravel()
    # both sides through the same zero-phase low-pass (the log's noise and the replay's
    # stick-slip ripple above it are not the twin's business), window by window
    ok = np.all(np.isfinite(sim), axis=(1, 2))
    sim = np.nan_to_num(sim)

    def lp(x: np.ndarray) -> np.ndarray:  # along each window (axis 1)
        return lowpass(x.T, compare_hz, ts, order=2).T if n_win > 30 else x

    v_hat = lp(sim[:, :, 1])
    p_hat = lp(sim[:, :, 2] - sim[:, :, 3])
    v_hat[~ok] = np.nan
    pd_log = lp((sig.pa - sig.pb)[idx].reshape(starts.size, n_win))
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


def validate_closed_loop(sig: Signals, twin: RigConfig, run: LoggedRun | None, *, seed: int,
                         traces: dict[str, Any] | None = None) -> dict[str, Any]:
    """Track the logged reference on ``twin`` with the logged run's controller; fit % of the
    tracking error, of pΔ and of uc, and the tracking-error RMS of log and twin.
    """
    if run is None:
        return {"skipped": "no reference: the log has no 'yd' column"}
    try:
        log = simulate(run.on(twin, sig), run.trajectory, seed=seed,
                       duration_s=float(sig.t[-1] - sig.t[0]), y0_m=float(sig.y[0]))
    except InputError as exc:
        return {"failed": str(exc)}
    f = log.frame
    n = min(len(f), sig.t.size)
    yd_log = sig.yd[:n] if sig.yd is not None else f["yd"].to_numpy()[:n]
    e_log = sig.y[:n] - yd_log
    e_twin = f["y"].to_numpy()[:n] - f["yd"].to_numpy()[:n]
    pd_log = lowpass(sig.pa[:n] - sig.pb[:n], 50.0, sig.ts)
    pd_twin = lowpass(f["pa"].to_numpy()[:n] - f["pb"].to_numpy()[:n], 50.0, sig.ts)
    rms_log = float(np.sqrt(np.mean(e_log ** 2)))
    rms_twin = float(np.sqrt(np.mean(e_twin ** 2)))
    if traces is not None:
        traces["closed_loop"] = {"t_s": sig.t[:n].copy(), "e_log_m": e_log, "e_twin_m": e_twin}
    return {
        "controller": "cascade (CC, no friction feed-forward)",
        "controller_sources": dict(run.controller.sources),
        "controller_guessed": run.controller.guessed,
        "gains": run.gains.to_dict(),
        "delay_samples": sig.delay,
        "controller_believes": {"cylinder": run.cylinder.to_dict(),
                                "valve": run.valve.to_dict()},
        "tracking_error_fit_percent": fit_percent(e_log, e_twin),
        "load_pressure_fit_percent": fit_percent(pd_log, pd_twin),
        # the command carries the sensor noise through the controller (another noise
        # realisation in the twin): compared below 20 Hz
        "command_fit_percent": fit_percent(lowpass(sig.uc[:n], 20.0, sig.ts),
                                           lowpass(f["uc"].to_numpy()[:n], 20.0, sig.ts)),
        "tracking_error_rms_log_m": rms_log,
        "tracking_error_rms_twin_m": rms_twin,
        "tracking_error_rms_ratio": rms_twin / rms_log if rms_log > 0 else math.nan,
    }


def poor_validation(validation: Mapping[str, Any], *, closed_loop: bool = True) -> list[str]:
    """The validation figures that say the twin is poor (a fit % below `POOR_LIMITS`, a
    tracking-error RMS of twin and log more than 25 % apart); empty for a good twin.
    ``closed_loop=False`` leaves the closed-loop figures out (a guessed controller).
    """
    out = []
    for key, (part, limit, label) in POOR_LIMITS.items():
        if part == "closed_loop" and not closed_loop:
            continue
        value = validation.get(part, {}).get(key)
        if value is not None and math.isfinite(value) and value < limit:
            out.append(f"{label} {value:.1f} % (< {limit:g} %)")
    ratio = validation.get("closed_loop", {}).get("tracking_error_rms_ratio")
    if closed_loop and ratio is not None and math.isfinite(ratio) and not 0.8 <= ratio <= 1.25:
        out.append(f"tracking-error RMS twin/log {ratio:.2f}")
    return out


def validate_twin(sig: Signals, keep: np.ndarray, force: np.ndarray,
                  acceleration: np.ndarray, twin: RigConfig, run: LoggedRun | None, *,
                  window_s: float, seed: int) -> tuple[dict[str, Any], dict[str, Any]]:
    """Open- and closed-loop validation of ``twin``; (validation figures, traces). A poor
    twin gets a ``"warning"`` (also logged) naming the usual causes.
    """
    traces: dict[str, Any] = {}
    validation = {"open_loop": validate_open_loop(sig, keep, force, acceleration, twin,
                                                  window_s=window_s, traces=traces),
                  "closed_loop": validate_closed_loop(sig, twin, run, seed=seed,
                                                      traces=traces)}
    guessed = run is not None and run.controller.guessed
    poor = poor_validation(validation, closed_loop=not guessed)
    if guessed and "tracking_error_fit_percent" in validation["closed_loop"]:
        parts = [k for k, v in run.controller.sources.items() if v.endswith(GUESSED)]
        validation["closed_loop"]["note"] = (
            f"the logged run's controller {' and '.join(parts)} are not known (no LOG.json "
            "and no start rig file): the closed loop replayed the paper's; its figures do "
            "not judge the twin")
        _log.warning("identify: closed-loop validation: %s; give the rig file of the "
                     "logged run's controller (--rig) or its gains (--kp, --kd, --lambda)",
                     validation["closed_loop"]["note"])
    if poor:
        validation["warning"] = ("the twin does not reproduce the log: " + "; ".join(poor)
                                 + " — check the computation delay, the valve's spool "
                                   "dynamics and the start parameters")
        _log.warning("identify: %s", validation["warning"])
    return validation, traces
