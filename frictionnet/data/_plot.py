"""Private: the patterns figure (the paper's Figs. 5–7: force, velocity, friction vs time)."""

from __future__ import annotations

import os

import numpy as np

__all__ = ["plot_patterns"]

_MAX_POINTS = 20_000


def plot_patterns(patterns, path: str | os.PathLike[str]) -> None:
    """Three stacked panels — hydraulic force [N], velocity [m/s], friction [N] against time
    [s] — with the simulator's truth overlaid when the patterns have it; PNG via Agg.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    f = patterns.frame
    step = max(1, len(f) // _MAX_POINTS)
    t = f["t"].to_numpy()[::step]
    fig = Figure(figsize=(8.0, 8.0), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    axes[0].plot(t, f["force"].to_numpy()[::step], lw=0.8, label="e1 = A·(pa − pb)")
    axes[0].set_ylabel("hydraulic force [N]")
    if "true_v" in f:
        axes[1].plot(t, f["true_v"].to_numpy()[::step], lw=0.6, color="0.6", label="true ẏ")
    axes[1].plot(t, f["velocity"].to_numpy()[::step], lw=0.8, color="C0", label="e2 = ẏ")
    axes[1].set_ylabel("velocity [m/s]")
    if "true_friction" in f:
        axes[2].plot(t, f["true_friction"].to_numpy()[::step], lw=0.6, color="0.6",
                     label="true friction")
    axes[2].plot(t, f["friction"].to_numpy()[::step], lw=0.8, color="C3",
                 label="FAc = e1 − M·ÿ")
    axes[2].set_ylabel("friction [N]")
    axes[2].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize="small")
    src = patterns.metadata.get("source_log", "")
    fig.suptitle(f"Training patterns from {os.path.basename(str(src))} "
                 f"(M = {patterns.metadata.get('mass_kg', np.nan):.4g} kg, "
                 f"{patterns.metadata.get('method', '')})", fontsize="medium")
    fig.savefig(path, format="png", dpi=110)
