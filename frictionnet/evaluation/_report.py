"""Markdown report of an evaluation: settings, metrics tables, figures, sweep."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .._io import atomic_path
from ._plots import FIGURE_TITLES

__all__ = ["metrics_table", "sweep_table", "write_report"]

_ROWS = (
    ("RMS tracking error [mm]", "rms_error_m", 1e3),
    ("max tracking error [mm]", "max_error_m", 1e3),
    ("max error during motion [mm]", "max_error_motion_m", 1e3),
    ("max steady-state error on a plateau [mm]", "max_steady_state_error_m", 1e3),
    ("RMS command u [V]", "rms_command_v", 1.0),
    ("control effort ∫u² dt [V²·s]", "control_effort_v2s", 1.0),
    ("mean abs(du/dt) [V/s]", "mean_abs_command_rate_v_per_s", 1.0),
    ("fault samples", "fault_samples", 1.0),
)


def metrics_table(metrics: Mapping[str, Mapping[str, Any]]) -> str:
    """A Markdown table: one column per run (cc, ccnn, oracle), one row per metric."""
    kinds = list(metrics)
    lines = ["| metric | " + " | ".join(k.upper() for k in kinds) + " |",
             "|---|" + "---:|" * len(kinds)]
    for label, key, scale in _ROWS:
        cells = []
        for k in kinds:
            v = metrics[k].get(key)
            cells.append("–" if v is None else (f"{v * scale:.4g}" if key != "fault_samples"
                                                  else f"{int(v)}"))
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    if "cc" in metrics:
        ratios = []
        for k in kinds:
            ratios.append(f"{metrics[k]['rms_error_m'] / metrics['cc']['rms_error_m']:.3f}")
        lines.append("| RMS error / CC RMS error | " + " | ".join(ratios) + " |")
    return "\n".join(lines)


def sweep_table(rows: Sequence[Mapping[str, Any]]) -> str:
    """A Markdown table of the robustness sweep (RMS errors in mm and ratios)."""
    lines = ["| group | case | CC [mm] | CCNN [mm] | oracle [mm] | CCNN/CC | CCNN/oracle |",
             "|---|---|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(
            f"| {r['group']} | {r['case']} | {1e3 * r['cc_rms_error_m']:.3f} | "
            f"{1e3 * r.get('ccnn_rms_error_m', float('nan')):.3f} | "
            f"{1e3 * r['oracle_rms_error_m']:.3f} | {r.get('ccnn_over_cc', float('nan')):.3f} | "
            f"{r.get('ccnn_over_oracle', float('nan')):.3f} |")
    return "\n".join(lines)


def _settings_table(settings: Mapping[str, Any]) -> str:
    keys = ("lambda_per_s", "ts_s", "kp_per_s", "kd_N_s_per_m", "amplitude_m", "seed",
            "trajectory")
    lines = ["| setting | value |", "|---|---|"]
    lines += [f"| {k} | {settings[k]} |" for k in keys if k in settings]
    fr = settings.get("friction", {})
    lines.append(f"| rig friction | {fr.get('model', '?')} |")
    if "delay_samples" in settings:
        lines.append(f"| computation delay [samples] | {settings['delay_samples']} |")
    return "\n".join(lines)


def _rig_section(settings: Mapping[str, Any], source: str | None) -> list[str]:
    """Which rig the runs used (file, key parameters) and which values were identified."""
    rig = settings.get("rig_config")
    if not rig:
        return []
    out = ["## Rig", "",
           f"Rig file: `{source}`." if source else
           "Rig: the paper's test bench (built-in defaults, `frictionnet rig init`).", ""]
    c, v, fr = rig["cylinder"], rig["valve"], rig["friction"]
    rows = [("mass M [kg]", c["mass_kg"]), ("area A [m²]", c["area_m2"]),
            ("bulk modulus β [Pa]", c["bulk_modulus_Pa"]), ("valve gain Ks", c["valve_gain"]),
            ("leakage Cl [m³/(s·Pa)]", c["leakage_m3_per_s_Pa"]),
            ("dead zone ce, cd [V]", f"{v['ce_V']:g}, {v['cd_V']:g}"),
            ("spool dynamics", "ideal" if not v.get("spool_order") else
             f"order {v['spool_order']}, ωv = {v['spool_bandwidth_rad_per_s']:g} rad/s"),
            ("friction", f"{fr['model']}: Fc = {fr['coulomb_N']:g} N, Fs = {fr['static_N']:g} N"),
            ("computation delay [samples]", rig["controller"]["delay_samples"])]
    believed = {k: rig["controller"][k] for k in ("cylinder", "valve") if k in rig["controller"]}
    rows.append(("controller believes", "; ".join(
        f"{t}: " + ", ".join(f"{k} = {val:g}" for k, val in d.items())
        for t, d in believed.items()) or "the rig's values"))
    out += ["| parameter | value |", "|---|---|"]
    out += [f"| {k} | {val:.6g} |" if isinstance(val, float) else f"| {k} | {val} |"
            for k, val in rows]
    ident = rig.get("identification")
    out.append("")
    if ident:
        src = f" from `{ident['source']}`" if ident.get("source") else ""
        std = ident.get("std", {})
        names = [f"{n} (σ {std[n]:.3g})" if n in std else n for n in ident["identified"]]
        out += [f"Identified{src}: " + (", ".join(f"`{n}`" for n in names) or "none") + ".",
                "", "Assumed (not identified): "
                + (", ".join(f"`{n}`" for n in ident["assumed"]) or "none") + ".", ""]
    elif source:
        out += ["Provenance: not recorded (the rig file has no `[identification]` table): "
                "every value is as written in the file, none marked identified.", ""]
    else:
        out += ["Provenance: the paper's published values, none identified.", ""]
    return out


def write_report(
    path: str | Path,
    *,
    title: str,
    primary: Any,
    figures: Mapping[str, Path],
    second: Any = None,
    sweep_rows: Sequence[Mapping[str, Any]] | None = None,
    stability: Mapping[str, Any] | None = None,
    notes: Sequence[str] = (),
    rig_source: str | None = None,
) -> Path:
    """Write the evaluation report as Markdown with the figures embedded (relative links).

    Parameters
    ----------
    path : path-like
        The ``.md`` file.
    title : str
        Heading.
    primary : Comparison
        The main comparison (λ and ts as evaluated).
    figures : mapping
        Figure name → PNG path (from the plot functions).
    second : Comparison, optional
        The other experiment (λ = 30, ts = 0.5 ms, or λ = 25 when that was the primary).
    sweep_rows : list of dict, optional
        From `run_sweep`.
    stability : mapping, optional
        A stability report's ``to_dict()``.
    notes : sequence of str
        Extra lines (training summary, weights file, ...).
    rig_source : str, optional
        The rig file the runs' rig came from (None: built in code).
    """
    path = Path(path)
    rel = lambda p: os.path.relpath(Path(p), path.parent)  # noqa: E731
    out = [f"# {title}", ""]
    out += list(notes) + ([""] if notes else [])
    settings = primary.to_dict()["settings"]
    out += ["## Settings", "", _settings_table(settings), ""]
    out += _rig_section(settings, rig_source)
    trajectory = str(settings.get("trajectory", "paper"))
    where = "the paper trajectory" if trajectory.startswith("paper") else f"`{trajectory}`"
    out += [f"## Tracking on {where}", "", metrics_table(primary.metrics), ""]
    if second is not None:
        g = second.rig.gains
        out += [f"### Second experiment: λ = {g.lambda_per_s:g} 1/s, ts = {1e3 * g.ts_s:g} ms",
                "", metrics_table(second.metrics), ""]
    if stability:
        out += ["## Stability (Eq. 14–22)", "", "| quantity | value |", "|---|---|"]
        labels = (("condition", "condition"), ("condition_holds", "condition holds"),
                  ("condition_lhs", "KD·KP"), ("condition_rhs", "0.5·A²"),
                  ("lambda_min", "λmin(N2)"), ("friction_error_bound_N",
                                               "friction-estimate error bound max abs(F̃A) [N]"),
                  ("disturbance_bound", "F̄ = √(1+λ²)·max abs(F̃A)"),
                  ("residual_radius", "residual-set radius F̄/λmin"))
        out += [f"| {label} | {stability[key]:.4g} |" if isinstance(stability[key], float)
                else f"| {label} | {stability[key]} |" for key, label in labels
                if key in stability]
        out.append("")
    out += ["## Figures", ""]
    for name, p in figures.items():
        out += [f"### {FIGURE_TITLES.get(name, name)}", "", f"![{name}]({rel(p)})", ""]
    if sweep_rows:
        out += ["## Robustness sweep", "", sweep_table(sweep_rows), ""]
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(out) + "\n")
    return path
