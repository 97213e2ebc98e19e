"""Tracking metrics of one closed-loop log (SPEC §8 plus plateau, motion and effort figures)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..trajectory import Trajectory

__all__ = ["tracking_metrics", "METRIC_UNITS"]

METRIC_UNITS = {
    "rms_error_m": "m",
    "max_error_m": "m",
    "max_error_motion_m": "m",
    "rms_error_motion_m": "m",
    "steady_state_error_m": "m",
    "rms_command_v": "V",
    "mean_abs_command_rate_v_per_s": "V/s",
    "control_effort_v2s": "V²·s",
    "fault_samples": "-",
}


def _plateaus(trajectory: Trajectory) -> list[tuple[float, float, float]]:
    """(start [s], end [s], position [m]) of each rest of the trajectory.

    Adjacent rests at the same position are one plateau (a sampled reference holds its
    position over many samples).
    """
    tk, yk = trajectory.t_knots_s, trajectory.y_knots_m
    out: list[tuple[float, float, float]] = []
    for i in range(len(tk) - 1):
        if yk[i] != yk[i + 1]:
            continue
        if out and out[-1][1] == tk[i] and out[-1][2] == yk[i]:
            out[-1] = (out[-1][0], tk[i + 1], yk[i])
        else:
            out.append((tk[i], tk[i + 1], yk[i]))
    return out


def tracking_metrics(
    frame: pd.DataFrame,
    trajectory: Trajectory,
    *,
    settle_fraction: float = 0.2,
) -> dict[str, float | list[float]]:
    """Tracking figures of a closed-loop log.

    The tracking error is true position − desired position (``true_y − yd``) when the log
    has the simulator's truth, measured position − desired otherwise.

    Parameters
    ----------
    frame : DataFrame
        A log with columns ``t`` [s], ``yd`` [m], ``u`` [V] and ``true_y`` or ``y`` [m].
    trajectory : Trajectory
        The desired trajectory (its rests define the plateaus, its moves the motion phases).
    settle_fraction : float
        The steady-state error of a plateau is the mean error over its last
        ``settle_fraction`` of its duration.

    Returns
    -------
    dict
        ``rms_error_m``, ``max_error_m`` (whole run), ``rms_error_motion_m`` and
        ``max_error_motion_m`` (while |ẏd| > 0), ``steady_state_error_m`` (list, one signed
        value per plateau [m]), ``max_steady_state_error_m``, ``rms_command_v`` (of ``u``),
        ``mean_abs_command_rate_v_per_s`` (a chattering measure), ``control_effort_v2s``
        (∫u² dt), ``fault_samples``.
    """
    t = frame["t"].to_numpy()
    y = frame["true_y"].to_numpy() if "true_y" in frame else frame["y"].to_numpy()
    err = y - frame["yd"].to_numpy()
    u = frame["u"].to_numpy()
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    _, vd, _ = trajectory.sample(t)
    moving = np.abs(vd) > 0.0
    steady = []
    for t0, t1, _ in _plateaus(trajectory):
        sel = (t >= t1 - settle_fraction * (t1 - t0)) & (t < t1)
        if np.any(sel):
            steady.append(float(np.mean(err[sel])))
    fault = frame["fault"].to_numpy() if "fault" in frame else np.zeros_like(t)
    return {
        "rms_error_m": float(np.sqrt(np.mean(err**2))),
        "max_error_m": float(np.max(np.abs(err))),
        "rms_error_motion_m": float(np.sqrt(np.mean(err[moving] ** 2))) if moving.any() else 0.0,
        "max_error_motion_m": float(np.max(np.abs(err[moving]))) if moving.any() else 0.0,
        "steady_state_error_m": steady,
        "max_steady_state_error_m": float(np.max(np.abs(steady))) if steady else 0.0,
        "rms_command_v": float(np.sqrt(np.mean(u**2))),
        "mean_abs_command_rate_v_per_s": float(np.mean(np.abs(np.diff(u))) / dt) if dt else 0.0,
        "control_effort_v2s": float(np.sum(u**2) * dt),
        "fault_samples": int(np.count_nonzero(fault)),
    }
