"""The fleet report: Markdown (``report.md``) and the figures a maintenance engineer looks at
first — drift flags and failed logs, the CCNN/CC gain per actuator, the fleet's distribution
of every parameter (outliers marked), and each actuator's trends with σ bands.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .._version import __version__

__all__ = ["plot_trend", "plot_distribution", "plot_gain", "report_markdown",
           "write_figures", "figure_jobs", "draw_figure", "MAX_TREND_FIGURES"]

#: Trend figures drawn (drifting actuators first, then those with errors, then the rest).
MAX_TREND_FIGURES = 40
_RED, _BLUE, _GREY = "#c0392b", "#1f77b4", "#7f7f7f"


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _grid(n: int) -> tuple[int, int]:
    cols = min(4, max(1, n))
    return math.ceil(n / cols), cols


def _save(fig: Any, path: Path) -> Path:
    fig.savefig(path, dpi=100)
    _pyplot().close(fig)
    return path


def _g(x: float) -> str:
    if x is None or not isinstance(x, int | float) or not math.isfinite(x):
        return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else "inf"
    return f"{x:.4g}"


def plot_trend(drift: dict[str, Any], actuator: str, path: Path) -> Path:
    """Every parameter of one actuator against date: value, ±1σ and ±2σ bands, flagged
    changes in red (PNG).
    """
    plt = _pyplot()
    entry = drift["actuators"][actuator]
    trends = entry["trends"]
    names = list(trends)
    rows, cols = _grid(max(1, len(names)))
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 2.5 * rows + 0.6),
                             squeeze=False)
    fig.subplots_adjust(left=0.06, right=0.98, bottom=0.08, top=1 - 0.6 / (2.5 * rows + 0.6),
                        wspace=0.35, hspace=0.55)
    dates = entry["dates"]
    t = _days_since(dates)
    for ax, p in zip(axes.ravel(), names, strict=False):
        tr = trends[p]
        x, s = np.array(tr["values"], float), np.array(tr["std"], float)
        s_plot = np.where(np.isfinite(s), s, np.nan)
        ax.fill_between(t, x - 2 * s_plot, x + 2 * s_plot, color=_BLUE, alpha=0.15, lw=0)
        ax.fill_between(t, x - s_plot, x + s_plot, color=_BLUE, alpha=0.3, lw=0)
        ax.plot(t, x, "o-", color=_BLUE, ms=4, lw=1)
        if np.isfinite(x[0]):        # the practical threshold around the first date's value
            thr = drift_threshold(drift, p, float(x[0]))
            for sign in (-1, 1):
                ax.axhline(x[0] + sign * thr, color=_GREY, lw=0.8, ls="--")
        for c in tr["changes"]:
            if c["flagged"]:
                i, j = dates.index(c["from"]), dates.index(c["to"])
                ax.plot([t[i], t[j]], [c["value_from"], c["value_to"]], "-", color=_RED,
                        lw=2.5)
        flagged = any(c["flagged"] for c in tr["changes"])
        ax.set_title(p + ("  DRIFT" if flagged else ""), fontsize=9,
                     color=_RED if flagged else "black")
        step = 1 if len(t) <= 4 else math.ceil(len(t) / 4)
        ax.set_xticks(t[::step])
        ax.set_xticklabels(dates[::step], fontsize=7)
        ax.tick_params(labelsize=7)
    for ax in axes.ravel()[len(names):]:
        ax.axis("off")
    fig.suptitle(f"{actuator}: identified parameters over dates (bands ±1σ, ±2σ; dashed: "
                 "first value ± practical threshold; red: drift flag)", fontsize=10)
    return _save(fig, path)


def _days_since(dates: list[str]) -> np.ndarray:
    t = pd.to_datetime(pd.Series(dates))
    return ((t - t.iloc[0]).dt.total_seconds() / 86400.0).to_numpy()


def drift_threshold(drift: dict[str, Any], name: str, earlier: float) -> float:
    """The practical threshold of ``name`` for a change from ``earlier`` (`drift`'s settings)."""
    t = drift["settings"]["thresholds"].get(name, {"relative": 0.0, "absolute": 0.0})
    return max(t["relative"] * abs(earlier), t["absolute"])


def plot_distribution(drift: dict[str, Any], table: pd.DataFrame, path: Path) -> Path:
    """Each parameter across the fleet (each actuator's latest complete log): the median,
    the outlier fence median ± z·scale, outliers in red and named (PNG).
    """
    plt = _pyplot()
    ok = table[table["status"] == "ok"].sort_values(["actuator", "date"])
    latest = ok.groupby("actuator", sort=True).tail(1)
    names = [p for p in (*drift["parameters"], "ccnn_cc_ratio") if p in latest.columns]
    rows, cols = _grid(max(1, len(names)))
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 2.5 * rows + 0.6),
                             squeeze=False)
    fig.subplots_adjust(left=0.06, right=0.98, bottom=0.03, top=1 - 0.6 / (2.5 * rows + 0.6),
                        wspace=0.35, hspace=0.35)
    z = drift["settings"]["outlier_z"]
    out = {(o["actuator"], o["parameter"]) for o in drift["outliers"]}
    rng = np.random.default_rng(0)
    for ax, p in zip(axes.ravel(), names, strict=False):
        vals = latest[p].to_numpy(float)
        acts = latest["actuator"].tolist()
        jitter = rng.uniform(-0.25, 0.25, len(vals))
        colors = [_RED if (a, p) in out else _BLUE for a in acts]
        ax.scatter(jitter, vals, c=colors, s=18, zorder=3)
        f = drift["fleet"].get(p, {})
        if "median" in f:
            ax.axhline(f["median"], color=_GREY, lw=1)
            if f["robust_scale"] > 0:
                ax.axhspan(f["median"] - z * f["robust_scale"],
                           f["median"] + z * f["robust_scale"], color=_GREY, alpha=0.12)
        label_all = len(vals) <= 12
        for xj, v, a in zip(jitter, vals, acts, strict=True):
            if label_all or (a, p) in out:
                ax.annotate(a, (xj, v), fontsize=6, xytext=(3, 0), textcoords="offset points",
                            color=_RED if (a, p) in out else "black")
        ax.set_xlim(-0.8, 0.8)
        ax.set_xticks([])
        ax.set_title(p, fontsize=9)
        ax.tick_params(labelsize=7)
    for ax in axes.ravel()[len(names):]:
        ax.axis("off")
    fig.suptitle(f"Fleet distribution (latest complete log per actuator); grey band: median "
                 f"± {z:g}·robust scale, red: outlier", fontsize=10)
    return _save(fig, path)


def plot_gain(table: pd.DataFrame, path: Path) -> Path:
    """CCNN/CC RMS tracking-error ratio per actuator and date on its twin (PNG; lower is
    better: 0.1 means the compensation removes 90 % of the error).
    """
    plt = _pyplot()
    ok = table[(table["status"] == "ok")].sort_values(["actuator", "date"])
    acts = sorted(set(table["actuator"]))
    dates = sorted(set(ok["date"]))
    fig, ax = plt.subplots(figsize=(max(6.0, 0.55 * len(acts) + 2), 4.0),
                           constrained_layout=True)
    width = 0.8 / max(1, len(dates))
    cmap = plt.get_cmap("viridis")
    for j, d in enumerate(dates):
        sub = ok[ok["date"] == d].set_index("actuator")
        xs = [i + (j - (len(dates) - 1) / 2) * width for i, a in enumerate(acts)
              if a in sub.index]
        ys = [float(sub.loc[a, "ccnn_cc_ratio"]) for a in acts if a in sub.index]
        ax.bar(xs, ys, width=width, color=cmap(j / max(1, len(dates) - 1)), label=d)
    bad = table[table["status"] != "ok"]
    for _, r in bad.iterrows():
        i, j = acts.index(r["actuator"]), dates.index(r["date"]) if r["date"] in dates else 0
        ax.text(i + (j - (len(dates) - 1) / 2) * width, 0.02, "✗", ha="center",
                va="bottom", color=_RED, fontsize=12, transform=ax.get_xaxis_transform())
    ax.set_xticks(range(len(acts)))
    ax.set_xticklabels(acts, rotation=45, ha="right", fontsize=8)
    ax.set_yscale("log")
    ax.set_ylabel("CCNN / CC RMS tracking error (twin)")
    ax.set_title("Compensation gain per actuator (lower is better; ✗: a log failed)")
    if len(dates) <= 12:
        ax.legend(fontsize=7, ncol=min(4, len(dates)))
    ax.grid(axis="y", which="both", alpha=0.3)
    return _save(fig, path)


def _trend_order(drift: dict[str, Any]) -> list[str]:
    acts = drift["actuators"]
    return sorted(acts, key=lambda a: (not acts[a]["flagged"], not acts[a]["errors"], a))


def figure_jobs(drift: dict[str, Any], table: pd.DataFrame, folder: Path, *,
                link: str = "figures") -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The report's figures as independent jobs for `draw_figure`, and their links.

    Each job carries only what its figure shows (one actuator's trends for a trend figure),
    so that a cluster's workers can draw them side by side.

    Returns
    -------
    jobs : list of dict
        One per figure (the fleet-wide ones first, then the trends in `MAX_TREND_FIGURES`
        order); ``job["path"]`` is the PNG to write into ``folder``.
    links : dict
        ``{"gain", "distribution", "trends": {actuator: link}}``, the paths as the report
        links them (``link/NAME.png``).
    """
    jobs: list[dict[str, Any]] = [
        {"figure": "distribution", "drift": drift, "table": table,
         "path": str(folder / "distribution.png")},
        {"figure": "gain", "table": table, "path": str(folder / "gain.png")}]
    links: dict[str, Any] = {"gain": f"{link}/gain.png",
                             "distribution": f"{link}/distribution.png", "trends": {}}
    for a in _trend_order(drift)[:MAX_TREND_FIGURES]:
        if drift["actuators"][a]["trends"]:
            jobs.append({"figure": "trend", "actuator": a,
                         "drift": {"actuators": {a: drift["actuators"][a]},
                                   "settings": drift["settings"]},
                         "path": str(folder / f"trend_{a}.png")})
            links["trends"][a] = f"{link}/trend_{a}.png"
    return jobs, links


def draw_figure(job: dict[str, Any]) -> str:
    """Draw one job of `figure_jobs` (a task a Dask worker can run); returns its path."""
    path = Path(job["path"])
    if job["figure"] == "trend":
        plot_trend(job["drift"], job["actuator"], path)
    elif job["figure"] == "distribution":
        plot_distribution(job["drift"], job["table"], path)
    elif job["figure"] == "gain":
        plot_gain(job["table"], path)
    else:
        raise ValueError(f"unknown fleet figure {job['figure']!r}")
    return str(path)


def write_figures(drift: dict[str, Any], table: pd.DataFrame, folder: Path, *,
                  link: str = "figures") -> dict[str, Any]:
    """Every figure into ``folder``, one after another in this process; returns the links
    of `figure_jobs`.
    """
    jobs, links = figure_jobs(drift, table, folder, link=link)
    for job in jobs:
        draw_figure(job)
    return links


def _pct(x: float) -> str:
    return f"{100 * x:+.1f} %" if math.isfinite(x) else "—"


def report_markdown(table: pd.DataFrame, drift: dict[str, Any], figures: dict[str, Any], *,
                    run: dict[str, Any]) -> str:
    """The fleet report.

    Parameters
    ----------
    table : DataFrame
        The fleet table.
    drift : dict
        `analyse_drift`'s document.
    figures : dict
        `write_figures`' result.
    run : dict
        This run's figures: ``engine``, ``computed``, ``reused``, ``wall_s``, ``source``.
    """
    ok = table[table["status"] == "ok"]
    bad = table[table["status"] != "ok"]
    acts = sorted(set(table["actuator"]))
    lines = [
        "# Fleet report",
        "",
        f"{len(acts)} actuators, {len(table)} logs ({len(ok)} complete, {len(bad)} failed); "
        f"generated by frictionnet {__version__} on "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} from `{run.get('source')}`.",
        f"This run: {run.get('computed', 0)} logs computed, {run.get('reused', 0)} reused "
        f"(unchanged), {run.get('engine', '')}, {run.get('wall_s', 0.0):.1f} s.",
        "",
        "## Attention first",
        "",
    ]
    flags = drift["flags"]
    if flags:
        lines += [f"**Drift** on {len(drift['drifting_actuators'])} actuator(s): "
                  f"{', '.join(drift['drifting_actuators'])}.", "",
                  "| actuator | parameter | from | to | value from → to | change | z (Δ/σ) | "
                  "threshold |", "|---|---|---|---|---|---:|---:|---:|"]
        for f in flags:
            lines.append(f"| {f['actuator']} | {f['parameter']} | {f['from']} | {f['to']} | "
                         f"{_g(f['value_from'])} → {_g(f['value_to'])} | "
                         f"{_pct(f['relative_change'])} | {f['z']:.1f} | {_g(f['threshold'])} |")
    else:
        lines.append("No drift: no parameter changed by more than both "
                     f"{drift['settings']['k_sigma']:g}σ and its practical threshold.")
    lines.append("")
    if len(bad):
        lines += [f"**{len(bad)} log(s) did not complete** (their rows in `fleet.parquet` "
                  "have the status and the one-line error):", "",
                  "| actuator | date | status | stage | error |", "|---|---|---|---|---|"]
        for _, r in bad.iterrows():
            err = str(r["error"]).replace("|", "\\|")
            lines.append(f"| {r['actuator']} | {r['date']} | {r['status']} | {r['stage']} | "
                         f"{err} |")
        lines.append("")
    if drift["outliers"]:
        lines += ["**Fleet outliers** (latest complete log, |robust z| > "
                  f"{drift['settings']['outlier_z']:g}):", "",
                  "| actuator | date | parameter | value | fleet median | robust z |",
                  "|---|---|---|---:|---:|---:|"]
        for o in drift["outliers"]:
            lines.append(f"| {o['actuator']} | {o['date']} | {o['parameter']} | "
                         f"{_g(o['value'])} | {_g(o['median'])} | {o['robust_z']:+.1f} |")
        lines.append("")
    elif any("skipped" in f for f in drift["fleet"].values()):
        lines += [f"Fleet outliers: not scored (fewer than {drift['settings']['min_fleet']} "
                  "actuators with a complete log).", ""]
    else:
        lines += ["No fleet outlier.", ""]
    for a, why in drift["not_analysed"].items():
        lines.append(f"- {a}: no trend ({why}).")
    lines += ["", "## Compensation gain per actuator", "",
              f"![gain]({figures['gain']})", "",
              "RMS tracking error on each log's twin, paper trajectory (or the given "
              "reference), CC without and CCNN with the selected friction model:", "",
              "| actuator | date | selected model | CC [mm] | CCNN [mm] | CCNN/CC | "
              "held-out RMS [N] (best baseline) |", "|---|---|---|---:|---:|---:|---|"]
    for _, r in ok.iterrows():
        lines.append(
            f"| {r['actuator']} | {r['date']} | {r['selected_model']} | "
            f"{1e3 * r['cc_rms_error_m']:.3f} | {1e3 * r['ccnn_rms_error_m']:.4f} | "
            f"{r['ccnn_cc_ratio']:.3f} | {_g(r['selected_holdout_rms_N'])} "
            f"({r['best_baseline']} {_g(r['best_baseline_holdout_rms_N'])}) |")
    lines += ["", "## Fleet distribution per parameter", "",
              f"![distribution]({figures['distribution']})", "",
              "## Trends per actuator", ""]
    for a, fig in figures["trends"].items():
        mark = " — **drift: " + ", ".join(drift["actuators"][a]["flagged"]) + "**" \
            if drift["actuators"][a]["flagged"] else ""
        lines += [f"### {a}{mark}", "", f"![{a}]({fig})", ""]
    left = len(drift["actuators"]) - len(figures["trends"])
    if left > 0:
        lines += [f"({left} more actuators without a figure: the first {MAX_TREND_FIGURES} "
                  "are drawn, drifting ones and those with errors first; every trend is in "
                  "`drift.json`.)", ""]
    lines += ["## How drift is decided", "",
              f"A change between two dates is flagged when it exceeds both "
              f"{drift['settings']['k_sigma']:g}·√(σ₁² + σ₂²) (the σ `identify` reports) and "
              "the practical threshold below, max(relative·|earlier value|, absolute); "
              "consecutive dates are compared, and the first with the last when there are "
              "three or more. A parameter with an infinite σ (not determined by the log) is "
              "never flagged. Fleet outliers: robust z = (value − median)/(1.4826·MAD).", "",
              "| parameter | threshold | why |", "|---|---|---|"]
    for p, t in drift["settings"]["thresholds"].items():
        rel = f"{100 * t['relative']:g} %" if t["relative"] else ""
        ab = f"{t['absolute']:g}" if t["absolute"] else ""
        txt = rel + (f" (at least {ab})" if rel and ab else ab)
        lines.append(f"| {p} | {txt} | {t['why']} |")
    lines += ["", "Each log's folder (`logs/ACTUATOR/DATE/`) holds what the single commands "
              "write: `twin.toml` and `identify.json` (identify), `patterns.csv` (prepare), "
              "`compare.json`/`compare.md` (compare), `evaluation/report.md` (evaluate) and "
              "`export/` (the selected estimator as npz or JSON and a C header).", ""]
    return "\n".join(lines)
