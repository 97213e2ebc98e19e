"""Private matplotlib figures of training (Agg backend; written through atomic_path)."""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from .._io import atomic_path

__all__: list[str] = []


_SUPERSCRIPT = str.maketrans("0123456789-", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻")
_MATH_POWER = re.compile(r"\$\\mathdefault\{(?:(.*?)\\times)?(\d+)\^\{(-?\d+)\}\}\$")


def _plain_log_labels(axis) -> None:  # noqa: ANN001
    """Label a log axis as matplotlib does (10⁻², 2×10⁻³ on the same ticks) in plain text
    with Unicode superscripts instead of mathtext, whose parser costs ~0.1 s to set up.
    """
    from matplotlib.ticker import LogFormatterSciNotation

    class _Plain(LogFormatterSciNotation):
        def __call__(self, x: float, pos: int | None = None) -> str:
            label = super().__call__(x, pos)
            m = _MATH_POWER.fullmatch(label)
            if m is None:
                return label
            coefficient, base, exponent = m.groups()
            return (f"{coefficient}×" if coefficient else "") + base + \
                exponent.translate(_SUPERSCRIPT)

    axis.set_major_formatter(_Plain())
    axis.set_minor_formatter(_Plain(labelOnlyBase=False))


def _figure(**kwargs):  # noqa: ANN202
    from matplotlib.figure import Figure

    return Figure(**kwargs)


def friction_figure(frame: pd.DataFrame, estimate_N: np.ndarray):  # noqa: ANN201
    """Estimated vs computed friction over the held-out block (time series and scatter)."""
    # fixed margins and legend places: constrained layout and loc="best" over thousands of
    # points cost ~0.3 s per figure, a sixth of a whole 10000-iteration training
    fig = _figure(figsize=(10, 4))
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.13, top=0.92, wspace=0.25)
    ax1, ax2 = fig.subplots(1, 2, width_ratios=(2, 1))
    t = frame["t"].to_numpy(float) if "t" in frame.columns else np.arange(len(frame))
    target = frame["friction"].to_numpy(float)
    ax1.plot(t, target, lw=0.6, color="0.6", label="computed FAc (target)")
    if "true_friction" in frame.columns:
        ax1.plot(t, frame["true_friction"].to_numpy(float), lw=0.8, color="k",
                 label="true friction")
    ax1.plot(t, estimate_N, lw=1.0, color="C3", label="network F̂A")
    ax1.set_xlabel("t [s]" if "t" in frame.columns else "sample")
    ax1.set_ylabel("friction [N]")
    ax1.set_title("held-out block")
    ax1.legend(loc="upper right", fontsize=8)
    v = frame["velocity"].to_numpy(float)
    ax2.plot(v, target, ".", ms=1, color="0.6", label="computed FAc")
    ax2.plot(v, estimate_N, ".", ms=1, color="C3", label="network F̂A")
    ax2.set_xlabel("velocity [m/s]")
    ax2.set_ylabel("friction [N]")
    ax2.legend(loc="upper left", fontsize=8, markerscale=8)
    return fig


def curve_figure(history: Sequence[float], val_history: Sequence[tuple[int, float]],
                 target_error: float):  # noqa: ANN201
    """Total output error per iteration (log scale), held-out error and the target."""
    fig = _figure(figsize=(7, 4))
    fig.subplots_adjust(left=0.13, right=0.97, bottom=0.13, top=0.95)
    ax = fig.subplots()
    it = np.arange(1, len(history) + 1)
    ax.semilogy(it, np.maximum(np.asarray(history, float), 1e-12), lw=1, label="training")
    if val_history:
        vi, ve = zip(*val_history, strict=True)
        ax.semilogy(vi, ve, "o-", ms=3, label="held-out block")
    if target_error > 0:
        ax.axhline(target_error, ls="--", color="k", lw=0.8, label="target")
    ax.set_xlabel("iteration (pass over all patterns)")
    ax.set_ylabel("total output error Σ|err|/N (normalised)")
    ax.legend(loc="upper right")
    _plain_log_labels(ax.yaxis)                 # after every semilogy: each resets the labels
    return fig


def save_figure(fig, path: Path) -> Path:  # noqa: ANN001
    """Write a figure as PNG atomically."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    return path


def save_image(rgba: np.ndarray, path: Path) -> Path:
    """Write an already rendered RGBA image (H×W×4 uint8) as PNG atomically."""
    from matplotlib.image import imsave

    with atomic_path(path) as tmp:
        imsave(tmp, rgba, format="png")
    return path
