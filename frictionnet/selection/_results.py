"""The results of a comparison: `ModelResult` per model, `ComparisonResult` for the whole
run (JSON contract, leaderboard, report, figure, the selected model's file).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from .._io import atomic_path, json_finite, write_json
from .._version import __version__
from ._report import report_markdown, table

__all__ = ["ModelResult", "ComparisonResult"]


@dataclass(frozen=True)
class ModelResult:
    """One model's fit and scores in a comparison.

    Attributes
    ----------
    name, kind, inputs, description
        From its `ModelFamily` (``kind`` is the JSON ``family``: baseline or network).
    selection_rms_N : float
        RMS friction error [N] on the inner validation block (mean over folds), the
        selection score.
    holdout : dict
        Scores on the held-out block (`score_prediction`).
    validation : dict or None
        The same on the ``validate`` patterns.
    estimator : object
        The final fitted model (a `NetworkEstimator` or a parametric baseline).
    n_fit_rows : int
        Rows the final model was fitted on.
    fit_seconds : float
        Wall time of all its fits (restarts, folds and final) [s].
    details : dict
        Parameters (baselines) or spec, optimizer and chosen seed (networks).
    warnings : tuple of str
        This model's warnings (extrapolation, unidentifiable parameters).
    fit_range : dict
        Input name -> (min, max) over the rows the final model was fitted on.
    extrapolation : dict
        Block (``training``, ``inner``, ``held-out``, ``validation``) -> its extrapolation
        report: ``fraction``, ``error_share``, ``max_distance`` (training-range widths),
        ``inputs`` (per input), ``shared_fraction`` (samples every model extrapolates on),
        ``beyond_shared`` (the same figures without those) and ``flagged``.
    selection_flags : tuple of str
        Why the choice treats it as flagged (extrapolation, non-physical fit); empty if not.
    selection_margin : float
        The factor by which it must beat an unflagged model to be chosen (1 if unflagged).
    selection_effective_N : float
        The score the choice ranks by [N]: inner RMS (on the inner rows it covers, if it
        extrapolates there) times ``selection_margin``.
    """

    name: str
    kind: str
    inputs: tuple[str, ...]
    description: str
    selection_rms_N: float
    holdout: dict[str, float]
    validation: dict[str, float] | None
    estimator: Any
    n_fit_rows: int
    fit_seconds: float
    details: dict[str, Any] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    fit_range: dict[str, tuple[float, float]] = field(default_factory=dict)
    extrapolation: dict[str, dict[str, Any]] = field(default_factory=dict)
    selection_flags: tuple[str, ...] = ()
    selection_margin: float = 1.0
    selection_effective_N: float = math.nan

    def to_dict(self) -> dict[str, Any]:
        """The model's entry of the JSON contract (plus a few descriptive keys)."""
        d: dict[str, Any] = {
            "name": self.name, "family": self.kind, "inputs": list(self.inputs),
            "description": self.description,
            "represents_stick": "force" in self.inputs,
            "selection": {"rms_friction_N": json_finite(self.selection_rms_N),
                          "flags": list(self.selection_flags),
                          "margin": json_finite(self.selection_margin),
                          "effective_rms_friction_N": json_finite(self.selection_effective_N)},
            "holdout": {k: json_finite(v) for k, v in self.holdout.items()},
        }
        if self.extrapolation:
            d["extrapolation"] = json_finite(self.extrapolation)
        if self.validation is not None:
            d["validation"] = {k: json_finite(v) for k, v in self.validation.items()}
        d.update({"n_fit_rows": self.n_fit_rows, "fit_seconds": round(self.fit_seconds, 3),
                  "details": json_finite(self.details), "warnings": list(self.warnings)})
        return d


@dataclass(frozen=True)
class ComparisonResult:
    """What `compare_models` found.

    Attributes
    ----------
    selected : str
        Name of the chosen model (lowest inner-validation RMS friction error, flagged models
        only by a clear margin; ``reason`` says why).
    models : tuple of ModelResult
        Every fitted model, in registry order.
    warnings : tuple of str
        Data, extrapolation and identifiability warnings.
    settings : dict
        Split sizes and options.
    holdout_frame : DataFrame
        The held-out block (for the plot).
    train_frame : DataFrame
        The training part (for the plot).
    reason : str
        One sentence: why ``selected`` was chosen.
    """

    selected: str
    models: tuple[ModelResult, ...]
    warnings: tuple[str, ...]
    settings: dict[str, Any]
    holdout_frame: pd.DataFrame
    train_frame: pd.DataFrame
    reason: str = ""

    def model(self, name: str) -> ModelResult:
        """The result of the model called ``name``."""
        for m in self.models:
            if m.name == name:
                return m
        raise KeyError(name)

    @property
    def selected_model(self) -> ModelResult:
        """The selected model's result."""
        return self.model(self.selected)

    def to_dict(self) -> dict[str, Any]:
        """The JSON contract: ``{"selected", "selection_reason", "warnings", "models": [...],
        "settings"}``.
        """
        return {"selected": self.selected, "selection_reason": self.reason,
                "warnings": list(self.warnings),
                "models": [m.to_dict() for m in self.models],
                "settings": json_finite(self.settings), "software_version": __version__}

    def write_json(self, path: str | os.PathLike[str]) -> Path:
        """Write `to_dict` as JSON, atomically."""
        write_json(path, self.to_dict())
        return Path(path)

    def write(self, json_path: str | os.PathLike[str], *,
              plot: str | os.PathLike[str] | None = None,
              report: str | os.PathLike[str] | None = None,
              selected: str | os.PathLike[str] | None = None) -> dict[str, Path]:
        """Write the results, figure, report and selected model, all or none (what
        ``frictionnet compare --json --plot --report --save-selected`` writes).

        Parameters
        ----------
        json_path : path-like
            `to_dict` as JSON.
        plot, report : path-like, optional
            The figure (`plot`) and the Markdown report (`write_report`, showing the figure).
        selected : path-like, optional
            The folder for the selected model (`save_selected`).

        Returns
        -------
        dict
            ``"json"``, ``"plot"``, ``"report"``, ``"selected"`` -> the path written (the
            model file for ``"selected"``), for those given.
        """
        import contextlib

        wrote: dict[str, Path] = {}
        # every file goes to a temporary name first, moved into place only when all of them
        # (and the selected model) have been written
        with contextlib.ExitStack() as stack:
            self.write_json(stack.enter_context(atomic_path(json_path)))
            wrote["json"] = Path(json_path)
            if plot is not None:
                self.plot(stack.enter_context(atomic_path(plot)))
                wrote["plot"] = Path(plot)
            if report is not None:
                self.write_report(stack.enter_context(atomic_path(report)), plot=plot)
                wrote["report"] = Path(report)
            if selected is not None:
                wrote["selected"] = self.save_selected(selected)
        return wrote

    def leaderboard(self) -> str:
        """A plain-text table, best held-out RMS friction error first; ``*`` = selected."""
        return table(self, markdown=False)

    def markdown_table(self) -> str:
        """The leaderboard as a Markdown table."""
        return table(self, markdown=True)

    def save_selected(self, folder: str | os.PathLike[str]) -> Path:
        """Write the selected model where ``evaluate --weights`` and ``simulate --weights``
        read it: ``FOLDER/weights.npz`` for a network, ``FOLDER/estimator.json`` (a
        parametric estimator file, with its ``family``) for a baseline.

        Returns
        -------
        Path
            The written file.
        """
        return _save_model(self.selected_model, Path(folder),
                           {**self.settings, "selection_reason": self.reason})

    def plot(self, path: str | os.PathLike[str]) -> Path:
        """Figure: every model's friction vs velocity over the data (top) and its error over
        time on the held-out block (bottom); PNG, written atomically.
        """
        from ._figure import plot_comparison_models

        return plot_comparison_models(self, Path(path))

    def write_report(self, path: str | os.PathLike[str], *, plot: str | os.PathLike[str] |
                     None = None) -> Path:
        """A Markdown report: data and protocol, leaderboard, selection, warnings, models."""
        text = report_markdown(self, plot=Path(plot) if plot else None, report=Path(path))
        with atomic_path(path) as tmp:
            tmp.write_text(text)
        return Path(path)


def _save_model(m: ModelResult, folder: Path, settings: Mapping[str, Any]) -> Path:
    from .._io import check_output_dir

    check_output_dir(folder, option="--save-selected")
    note = {"selected_by": "frictionnet compare: " + str(settings.get("selection", "")),
            "selection_reason": settings.get("selection_reason"), "compare_name": m.name,
            "training_data": settings.get("patterns"), "warnings": list(m.warnings),
            "compare_holdout": {k: json_finite(v) for k, v in m.holdout.items()},
            "compare_settings": dict(settings)}
    if m.kind == "network":
        from ..estimators import NetworkEstimator

        est = m.estimator
        meta = {**est.metadata, **note,
                "validation": "inner validation rows of compare ("
                              + str((settings.get("inner") or {}).get("scheme", "")) + ")"}
        meta["holdout"] = note["compare_holdout"]
        if m.details.get("training_domain") is not None:
            meta["training_domain"] = m.details["training_domain"]
        out = NetworkEstimator.from_flat(est.spec, est.flat_weights, metadata=meta)
        return out.save(folder / "weights.npz")
    return m.estimator.save(folder / "estimator.json")
