"""The figure of an identification's validation (open- and closed-loop replay, PNG)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from .._io import atomic_path
from ..errors import ParameterError

__all__ = ["plot_identification"]


def _joined(t: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Windows (rows) as one line broken by NaN between windows (each replay restarts)."""
    pad = np.full((t.shape[0], 1), np.nan)
    return (np.hstack([t, pad]).ravel(), np.hstack([x, pad]).ravel())


def plot_identification(result: Any, path: str | os.PathLike[str], *,
                        span_s: float = 6.0) -> Path:
    """Three panels of an identification's validation (PNG at ``path``, written atomically).

    Top and middle: open-loop replay of the logged command on the twin, window by window
    (each re-started from the logged state) over the first ``span_s`` seconds of replayed
    windows — velocity [m/s] and load pressure pΔ [bar], log and twin, both as compared
    (low-passed alike). Bottom: closed-loop replay of the logged reference with the cascade
    controller — the tracking error y − yd [mm] of the log and of the twin over the run.
    The fit % and RMS figures of ``result.validation`` are in the titles.

    Parameters
    ----------
    result : IdentificationResult
        An `identify` result with the validation run (``validate=True``).
    path : path-like
        The PNG file.
    span_s : float
        Length of the open-loop stretch shown [s].

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ParameterError
        ``result`` has no validation traces (identified with ``validate=False``).
    """
    ol_tr = result.traces.get("open_loop")
    cl_tr = result.traces.get("closed_loop")
    if ol_tr is None and cl_tr is None:
        raise ParameterError("result", "no validation to plot (identified with "
                                       "validate=False)")
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    ol = result.validation.get("open_loop", {})
    cl = result.validation.get("closed_loop", {})
    fig, axes = plt.subplots(3, 1, figsize=(10, 10), constrained_layout=True)
    ax_v, ax_p, ax_e = axes
    if ol_tr is not None:
        t = ol_tr["t_s"]
        sel = t[:, 0] < t[0, 0] + span_s
        t = t[sel]
        for ax, key, scale, label in ((ax_v, "v", 1.0, "velocity [m/s]"),
                                      (ax_p, "p", 1e-5, "load pressure pΔ [bar]")):
            ax.plot(*_joined(t, scale * ol_tr[f"{key}_log"][sel]), color="0.3", lw=1.2,
                    label="log")
            ax.plot(*_joined(t, scale * ol_tr[f"{key}_twin"][sel]), color="C1", lw=1.0,
                    ls="--", label="twin (replayed command, re-started every window)")
            ax.set_ylabel(label)
            ax.set_xlabel("t [s]")
            ax.grid(alpha=0.3)
            ax.legend(loc="upper right", fontsize=8)
        ax_v.set_title(f"open loop, {ol.get('windows', 0)} windows of "
                       f"{ol.get('window_s', float('nan')):.3g} s: velocity fit "
                       f"{ol.get('velocity_fit_percent', float('nan')):.1f} %")
        ax_p.set_title("open loop: load-pressure fit "
                       f"{ol.get('load_pressure_fit_percent', float('nan')):.1f} %")
    if cl_tr is not None:
        ax_e.plot(cl_tr["t_s"], 1e3 * cl_tr["e_log_m"], color="0.3", lw=0.8,
                  label=f"log: RMS {1e3 * cl.get('tracking_error_rms_log_m', np.nan):.3f} mm")
        ax_e.plot(cl_tr["t_s"], 1e3 * cl_tr["e_twin_m"], color="C1", lw=0.8, alpha=0.85,
                  label=f"twin: RMS {1e3 * cl.get('tracking_error_rms_twin_m', np.nan):.3f} mm")
        ax_e.set_title("closed loop (logged reference, cascade controller): tracking-error fit "
                       f"{cl.get('tracking_error_fit_percent', float('nan')):.1f} %, pΔ "
                       f"{cl.get('load_pressure_fit_percent', float('nan')):.1f} %, uc "
                       f"{cl.get('command_fit_percent', float('nan')):.1f} %")
        ax_e.legend(loc="upper right", fontsize=8)
    else:
        ax_e.set_title("closed loop: " + str(cl.get("skipped") or cl.get("failed")
                                              or "not run"))
    ax_e.set_ylabel("tracking error y − yd [mm]")
    ax_e.set_xlabel("t [s]")
    ax_e.grid(alpha=0.3)
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return path
