"""The figure of a model comparison: friction vs velocity, and held-out error over time."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .._io import atomic_path

__all__ = ["plot_comparison_models"]

_MAX_POINTS = 4000


def _subsample(n: int, k: int = _MAX_POINTS) -> np.ndarray:
    return np.arange(n) if n <= k else np.linspace(0, n - 1, k).astype(int)


def plot_comparison_models(result: Any, path: Path) -> Path:
    """Two panels (PNG at ``path``, written atomically).

    Top: the friction target FAc [N] of all patterns (training part and held-out block)
    against velocity [m/s], and every model's estimate on the same samples — a line for a
    velocity-only model (its curve F̂(ẏ)), dots for a model with other inputs. Bottom: the
    friction error F − F̂ [N] of every model over time on the held-out block.
    """
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    import pandas as pd

    data = pd.concat([result.train_frame, result.holdout_frame], ignore_index=True)
    held = result.holdout_frame
    idx = _subsample(len(data))
    sub = data.iloc[idx]
    v = sub["velocity"].to_numpy(float)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(10, 9), constrained_layout=True)
    ax1.scatter(v, sub["friction"].to_numpy(float), s=2, color="0.75",
                label="friction target FAc (data)", rasterized=True)
    if "true_friction" in sub.columns:
        ax1.scatter(v, sub["true_friction"].to_numpy(float), s=1, color="0.45",
                    label="true friction (simulator)", rasterized=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    t = held["t"].to_numpy(float) if "t" in held.columns else np.arange(len(held), dtype=float)
    hidx = _subsample(len(held), 8000)
    for i, m in enumerate(result.models):
        c = colors[i % len(colors)]
        label = m.name + (" (selected)" if m.name == result.selected else "")
        if tuple(m.inputs) == ("velocity",):
            vg = np.linspace(float(data["velocity"].min()), float(data["velocity"].max()), 801)
            ax1.plot(vg, m.estimator.estimate_array(velocity=vg), color=c, lw=1.4, label=label)
        else:
            ax1.scatter(v, m.estimator.estimate_array(sub), s=2, color=c, label=label,
                        rasterized=True)
        err = held["friction"].to_numpy(float) - m.estimator.estimate_array(held)
        ax2.plot(t[hidx], err[hidx], color=c, lw=0.7,
                 label=f"{label}: RMS {m.holdout['rms_friction_N']:.3g} N")
    ax1.set_xlabel("velocity ẏ [m/s]")
    ax1.set_ylabel("friction [N]")
    ax1.set_title("friction vs velocity over the data (target and every model's estimate)")
    ax1.legend(fontsize=7, markerscale=4, ncol=2)
    ax1.grid(alpha=0.3)
    ax2.set_xlabel("t [s]" if "t" in held.columns else "held-out sample")
    ax2.set_ylabel("friction error F − F̂ [N]")
    ax2.set_title("error on the held-out block (last part of the patterns, never fitted)")
    ax2.legend(fontsize=7, ncol=2)
    ax2.grid(alpha=0.3)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return path
