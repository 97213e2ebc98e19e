"""The report of a comparison: the leaderboard (plain text or Markdown) and the Markdown
report (data, protocol, leaderboard, selection, warnings, models, figure).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

__all__ = ["table", "report_markdown"]


def _fmt(v: Any, scale: float = 1.0, digits: int = 4) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    return f"{v * scale:.{digits}g}"


def _flags(m: Any) -> str:
    """Short tags of a model's selection flags: the blocks it extrapolates on (share beyond
    what every model shares) and a non-physical fit.
    """
    tags = []
    for block in ("inner", "held-out", "validation"):
        rep = (getattr(m, "extrapolation", None) or {}).get(block)
        if rep and rep.get("flagged"):
            tags.append(f"extrap. {block} {100 * rep['beyond_shared']['fraction']:.3g} %")
    if any(f.startswith("non-physical") for f in getattr(m, "selection_flags", ())):
        tags.append("non-physical")
    return ", ".join(tags)


def table(res: Any, *, markdown: bool) -> str:
    """The leaderboard of a `ComparisonResult`: best held-out RMS friction error first, the
    selected model marked (``*`` in plain text, bold in Markdown).
    """
    has_true = any("rms_true_friction_N" in m.holdout for m in res.models)
    has_val = any(m.validation is not None for m in res.models)
    head = ["model", "family", "inputs", "inner RMS [N]", "held-out RMS [N]", "rel. err [%]",
            "extrap. [%]", "flags"]
    if has_true:
        head.append("vs true RMS [N]")
    if has_val:
        head += ["validate RMS [N]", "validate rel. [%]", "validate extrap. [%]"]
    rows = []
    order = sorted(res.models, key=lambda m: (not math.isfinite(m.holdout["rms_friction_N"]),
                                              m.holdout["rms_friction_N"]))
    for m in order:
        h = m.holdout
        row = [("* " if m.name == res.selected else "  ") + m.name if not markdown else
               (f"**{m.name}** (selected)" if m.name == res.selected else m.name),
               m.kind, ",".join(m.inputs), _fmt(m.selection_rms_N),
               _fmt(h["rms_friction_N"]), _fmt(h["relative_error"], 100),
               _fmt(h["extrapolation_fraction"], 100, 3), _flags(m) or "–"]
        if has_true:
            row.append(_fmt(h.get("rms_true_friction_N")))
        if has_val:
            v = m.validation or {}
            row += [_fmt(v.get("rms_friction_N")), _fmt(v.get("relative_error"), 100),
                    _fmt(v.get("extrapolation_fraction"), 100, 3)]
        rows.append(row)
    if markdown:
        lines = ["| " + " | ".join(head) + " |",
                 "|" + "|".join(["---"] * 3 + ["---:"] * 4 + ["---"]
                                + ["---:"] * (len(head) - 8)) + "|"]
        lines += ["| " + " | ".join(r) + " |" for r in rows]
        return "\n".join(lines)
    widths = [max(len(head[i]), *(len(r[i]) for r in rows)) for i in range(len(head))]

    def line(cells: list[str]) -> str:
        return "  ".join(c.ljust(w) if i < 3 or i == 7 else c.rjust(w)
                         for i, (c, w) in enumerate(zip(cells, widths, strict=True)))

    lines = [line(head), "  ".join("-" * w for w in widths)] + [line(r) for r in rows]
    return "\n".join(lines)


def report_markdown(res: Any, *, plot: Path | None, report: Path) -> str:
    """The Markdown report of a `ComparisonResult` (data, protocol, leaderboard, selection,
    warnings, models, figure); ``report`` is where it goes (for the figure's relative link).
    """
    s = res.settings
    sel = res.selected_model
    inner = (f"blocked {s['folds']}-fold over the training part, each fold validating on "
             "blocks spread across it" if s.get("folds") else
             f"{s['inner_fraction']:.0%} of the training part in blocks spread across it")
    lines = [
        "# Friction model comparison", "",
        f"Patterns: `{s.get('patterns', '<memory>')}` — {s['n_rows']} rows; training part "
        f"{s['n_train']} rows, held-out block {s['n_holdout']} rows (the last "
        f"{s['holdout_fraction']:.0%} in time)"
        + (f"; validation patterns `{s['validate']}` ({s['n_validate']} rows)."
           if s.get("validate") else "."), "",
        "## Protocol", "",
        f"Restarts (seeds) and the choice of model use an inner validation block: {inner}. "
        "The held-out block"
        + ("'s and the validation patterns' friction targets take" if s.get("validate")
           else "'s friction target takes")
        + " no part in any choice, so the scores there are unbiased (their inputs' range "
          "does: a model extrapolating there is flagged). Baselines are refitted "
          "on the whole training part; a network keeps the restart chosen on the inner "
          "block. `relative_error` is ‖F − F̂‖/‖F‖ on the friction target F = e1 − M·ÿ; "
          "`extrap.` is the share of held-out samples with an input outside the range the "
          "model was fitted on; `flags` name the blocks where a model extrapolates beyond "
          "what every model shares (share of samples, distance, share of the error) and "
          "non-physical fits.", "",
        "## Leaderboard", "",
        res.markdown_table(), "",
        f"Selected: **{sel.name}**, held-out RMS {_fmt(sel.holdout['rms_friction_N'])} N. "
        f"Why: {res.reason}.", "",
        f"Rule: {s.get('selection', '')}.", "",
    ]
    tau = [m for m in res.models if "force_relative_error" in m.holdout]
    if tau:
        lines += ["Models that do not read the force τ, as an inverse model "
                  "τ̂ = M·ÿ + F̂ on the held-out block (‖τ − τ̂‖/‖τ‖): "
                  + ", ".join(f"{m.name} {100 * m.holdout['force_relative_error']:.3f} %"
                              for m in tau) + ".", ""]
    lines += ["## Warnings", ""]
    lines += [f"- {w}" for w in res.warnings] or ["- none"]
    lines += ["", "## Models", ""]
    for m in res.models:
        lines.append(f"- **{m.name}** ({m.kind}; inputs {', '.join(m.inputs)}; fitted on "
                     f"{m.n_fit_rows} rows in {m.fit_seconds:.2f} s): {m.description}")
    if plot is not None:
        try:
            rel = os.path.relpath(plot, report.parent)
        except ValueError:
            rel = str(plot)
        lines += ["", "## Figure", "", f"![friction vs velocity and held-out error]({rel})"]
    return "\n".join(lines) + "\n"
