"""PNG figures reproducing the paper's Figs. 13–20 from simulated comparisons."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .._io import atomic_path

__all__ = ["plot_comparison", "plot_lambda_comparison", "plot_sweep", "plot_log", "FIGURE_TITLES"]

FIGURE_TITLES = {
    "fig13_desired_position": "Fig. 13 — desired position",
    "fig14_cc_tracking_error": "Fig. 14 — CC tracking error",
    "fig15_cc_control_signal": "Fig. 15 — CC control signal",
    "fig16_ccnn_tracking_error": "Fig. 16 — CCNN tracking error",
    "fig17_ccnn_control_signal": "Fig. 17 — CCNN control signal",
    "fig18_cc_vs_ccnn_tracking_error": "Fig. 18 — CC and CCNN tracking error",
    "fig19_estimated_vs_computed_friction": "Fig. 19 — estimated and computed friction",
    "fig20_lambda_comparison": "Fig. 20 — tracking error with λ = 25 and λ = 30",
    "sweep": "Robustness sweep — RMS tracking error",
}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, out_dir: Path, name: str) -> Path:
    path = out_dir / f"{name}.png"
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight")
    fig.clf()
    return path


def _error_mm(frame) -> tuple[np.ndarray, np.ndarray]:
    y = frame["true_y"] if "true_y" in frame else frame["y"]
    return frame["t"].to_numpy(), 1e3 * (y - frame["yd"]).to_numpy()


def _single(plt, t, series, ylabel: str, title: str):
    fig, ax = plt.subplots(figsize=(7.5, 3.2))
    for label, values, style in series:
        ax.plot(t, values, style, label=label, lw=1.0)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    if len(series) > 1:
        ax.legend(loc="best", fontsize=8)
    return fig


def plot_comparison(comparison: Any, out_dir: str | Path, *,
                    computed_friction: tuple[np.ndarray, np.ndarray] | None = None
                    ) -> dict[str, Path]:
    """Figures 13–19 of one CC / CCNN / oracle comparison.

    Parameters
    ----------
    comparison : Comparison
        From `run_comparison`.
    out_dir : path-like
        Folder for the PNG files (created).
    computed_friction : (t [s], FAc [N]), optional
        The friction computed from the CCNN run's log by Eq. 13 (the training-pattern
        formula); drawn in Fig. 19 beside the network's estimate and the true friction.

    Returns
    -------
    dict
        Figure name → PNG path.
    """
    plt = _pyplot()
    out = Path(out_dir)
    logs = comparison.logs
    paths: dict[str, Path] = {}
    first = next(iter(logs.values())).frame
    t = first["t"].to_numpy()
    fig = _single(plt, t, [("yd", first["yd"].to_numpy(), "k-")], "position [m]",
                  FIGURE_TITLES["fig13_desired_position"])
    paths["fig13_desired_position"] = _save(fig, out, "fig13_desired_position")
    for kind, n_err, n_u in (("cc", 14, 15), ("ccnn", 16, 17)):
        if kind not in logs:
            continue
        frame = logs[kind].frame
        tt, e = _error_mm(frame)
        name = f"fig{n_err}_{kind}_tracking_error"
        paths[name] = _save(_single(plt, tt, [(kind.upper(), e, "b-")], "y − yd [mm]",
                                    FIGURE_TITLES[name]), out, name)
        name = f"fig{n_u}_{kind}_control_signal"
        series = [("u (controller)", frame["u"].to_numpy(), "b-"),
                  ("uc (after dead-zone compensation)", frame["uc"].to_numpy(), "r-")]
        paths[name] = _save(_single(plt, tt, series, "command [V]", FIGURE_TITLES[name]),
                            out, name)
    series = []
    for kind, style in (("cc", "b-"), ("ccnn", "r-"), ("oracle", "g--")):
        if kind in logs:
            tt, e = _error_mm(logs[kind].frame)
            series.append((kind.upper(), e, style))
    name = "fig18_cc_vs_ccnn_tracking_error"
    paths[name] = _save(_single(plt, t, series, "y − yd [mm]", FIGURE_TITLES[name]), out, name)
    if "ccnn" in logs and "friction_estimate" in logs["ccnn"].frame:
        frame = logs["ccnn"].frame
        fig, ax = plt.subplots(figsize=(7.5, 3.2))
        ax.plot(frame["t"], frame["friction_estimate"], "r-", lw=1.0, label="estimated F̂A (NN)")
        if computed_friction is not None:
            ax.plot(computed_friction[0], computed_friction[1], "b-", lw=0.8, alpha=0.7,
                    label="computed FAc (Eq. 13)")
        if "true_friction" in frame:
            ax.plot(frame["t"], frame["true_friction"], "k:", lw=1.0, label="true FA (simulator)")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("friction [N]")
        ax.set_title(FIGURE_TITLES["fig19_estimated_vs_computed_friction"])
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
        name = "fig19_estimated_vs_computed_friction"
        paths[name] = _save(fig, out, name)
    plt.close("all")
    return paths


def plot_lambda_comparison(first: Any, second: Any, out_dir: str | Path,
                           *, kind: str = "ccnn") -> Path:
    """Fig. 20: tracking error of one controller in two experiments (e.g. λ = 25 and 30)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 3.2))
    for comp, style in ((first, "b-"), (second, "r-")):
        g = comp.rig.gains
        tt, e = _error_mm(comp.logs[kind].frame)
        ax.plot(tt, e, style, lw=1.0,
                label=f"{kind.upper()}, λ = {g.lambda_per_s:g} 1/s, ts = {1e3 * g.ts_s:g} ms")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("y − yd [mm]")
    ax.set_title(FIGURE_TITLES["fig20_lambda_comparison"])
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    path = _save(fig, Path(out_dir), "fig20_lambda_comparison")
    plt.close("all")
    return path


def plot_sweep(rows: list[dict[str, Any]], out_dir: str | Path) -> Path:
    """Grouped bars of CC / CCNN / oracle RMS tracking error for each sweep case."""
    plt = _pyplot()
    labels = [r["case"] for r in rows]
    x = np.arange(len(rows))
    fig, ax = plt.subplots(figsize=(max(7.5, 0.55 * len(rows)), 3.8))
    for i, (kind, color) in enumerate((("cc", "tab:blue"), ("ccnn", "tab:red"),
                                       ("oracle", "tab:green"))):
        vals = [1e3 * r.get(f"{kind}_rms_error_m", np.nan) for r in rows]
        ax.bar(x + (i - 1) * 0.27, vals, width=0.27, color=color, label=kind.upper())
    ax.set_xticks(x)
    ax.set_xticklabels(labels, rotation=60, ha="right", fontsize=8)
    ax.set_ylabel("RMS tracking error [mm]")
    ax.set_title(FIGURE_TITLES["sweep"])
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=8)
    path = _save(fig, Path(out_dir), "sweep")
    plt.close("all")
    return path


def plot_log(log: Any, path: str | Path) -> Path:
    """One closed-loop log on four panels: position, tracking error, command, friction.

    Parameters
    ----------
    log : SimulationLog or DataFrame
        Columns ``t`` [s], ``yd``, ``y`` (and ``true_y``) [m], ``u``, ``uc`` [V], and where
        present ``true_friction`` and ``friction_estimate`` [N].
    path : path-like
        The PNG file (written atomically).
    """
    plt = _pyplot()
    frame = getattr(log, "frame", log)
    t = frame["t"].to_numpy()
    fig, axes = plt.subplots(4, 1, figsize=(8.0, 9.0), sharex=True)
    axes[0].plot(t, frame["yd"], "k--", lw=1.0, label="yd")
    axes[0].plot(t, frame["true_y"] if "true_y" in frame else frame["y"], "b-", lw=0.8,
                 label="y")
    axes[0].set_ylabel("position [m]")
    _, e = _error_mm(frame)
    axes[1].plot(t, e, "b-", lw=0.8)
    axes[1].set_ylabel("y − yd [mm]")
    axes[2].plot(t, frame["u"], "b-", lw=0.6, label="u")
    axes[2].plot(t, frame["uc"], "r-", lw=0.6, alpha=0.7, label="uc")
    axes[2].set_ylabel("command [V]")
    if "true_friction" in frame:
        axes[3].plot(t, frame["true_friction"], "k-", lw=0.6, label="true FA")
    if "friction_estimate" in frame and np.any(frame["friction_estimate"].to_numpy() != 0):
        axes[3].plot(t, frame["friction_estimate"], "r-", lw=0.8, label="estimate F̂A")
    axes[3].set_ylabel("friction [N]")
    axes[3].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="upper right", fontsize=8)
    out = Path(path)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, dpi=100, bbox_inches="tight")
    plt.close(fig)
    return out
