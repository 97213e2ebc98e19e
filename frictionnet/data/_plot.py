"""Private: the patterns figure (the paper's Figs. 5–7: force, velocity, friction vs time)."""

from __future__ import annotations

import os

import numpy as np

__all__ = ["plot_patterns"]

#: Bins per plotted line: each keeps its minimum and maximum sample, in time order, so the
#: line covers what every sample would in each pixel column of the PNG (880 px wide, the
#: axes narrower): the figure shows the same, drawn from ≤ 2 × 1200 points.
_BINS = 1200


def _envelope(y: np.ndarray, bins: int = _BINS) -> np.ndarray:
    """Indices of the samples to plot: the first and last, and the minimum and maximum of
    each of ``bins`` runs of consecutive samples (all of them for a short series).
    """
    n = y.size
    if n <= 2 * bins:
        return np.arange(n)
    k = -(-n // bins)                       # samples per run (the last run may be shorter)
    m = n // k
    runs = y[:m * k].reshape(m, k)
    starts = np.arange(m) * k
    parts = [starts + np.argmin(runs, axis=1), starts + np.argmax(runs, axis=1), [0, n - 1]]
    if m * k < n:
        tail = y[m * k:]
        parts.append([m * k + int(np.argmin(tail)), m * k + int(np.argmax(tail))])
    return np.unique(np.concatenate(parts))


def plot_patterns(patterns, path: str | os.PathLike[str]) -> None:
    """Three stacked panels — hydraulic force [N], velocity [m/s], friction [N] against time
    [s] — with the simulator's truth overlaid when the patterns have it; PNG via Agg.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    f = patterns.frame
    t = f["t"].to_numpy()

    def line(ax, column: str, **style) -> None:
        y = f[column].to_numpy()
        i = _envelope(y)
        ax.plot(t[i], y[i], **style)

    fig = Figure(figsize=(8.0, 8.0), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    line(axes[0], "force", lw=0.8, label="e1 = A·(pa − pb)")
    axes[0].set_ylabel("hydraulic force [N]")
    if "true_v" in f:
        line(axes[1], "true_v", lw=0.6, color="0.6", label="true ẏ")
    line(axes[1], "velocity", lw=0.8, color="C0", label="e2 = ẏ")
    axes[1].set_ylabel("velocity [m/s]")
    if "true_friction" in f:
        line(axes[2], "true_friction", lw=0.6, color="0.6", label="true friction")
    line(axes[2], "friction", lw=0.8, color="C3", label="FAc = e1 − M·ÿ")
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
