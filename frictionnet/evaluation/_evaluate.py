"""`evaluate`: the paper's two experiments, figures, report and optional sweep in one call."""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._io import staged_outputs, write_json
from ..errors import ParameterError
from ..rig import RigConfig
from ._experiment import Comparison, ExperimentSettings, run_comparison
from ._mismatch import estimator_rig_mismatch
from ._plots import plot_comparison, plot_lambda_comparison, plot_sweep
from ._report import write_report
from ._sweep import run_sweep

__all__ = ["EvaluationResult", "evaluate", "second_experiment"]

_log = logging.getLogger(__name__)


def second_experiment(rig: RigConfig) -> RigConfig:
    """The paper's other experiment on ``rig``: λ = 30 1/s at ts = 0.5 ms, or back to λ = 25
    at 1 ms when ``rig`` already runs the second one (other gains unchanged).

    Parameters
    ----------
    rig : RigConfig
        The rig of the first experiment.

    Returns
    -------
    RigConfig
        ``rig.with_gains(lambda_per_s=30.0, ts_s=5e-4)`` (or λ = 25, ts = 1 ms).
    """
    g = rig.gains
    if g.lambda_per_s == 25.0 and g.ts_s == 1e-3:
        return rig.with_gains(lambda_per_s=30.0, ts_s=5e-4)
    return rig.with_gains(lambda_per_s=25.0, ts_s=1e-3)


@dataclass(frozen=True)
class EvaluationResult:
    """Everything `evaluate` produced.

    Attributes
    ----------
    primary, second : Comparison
        The requested experiment and the paper's other one (``second`` may be None).
    sweep : list of dict
        Robustness-sweep rows (empty without ``sweep=True``).
    figures : dict
        Figure name → PNG path.
    report_path, json_path : Path or None
    rig_source : str or None
        The rig file the runs' rig came from (None: built in code).
    warnings : tuple of str
        Where the estimator's training data do not match the rig
        (`estimator_rig_mismatch`), also logged.
    """

    primary: Comparison
    second: Comparison | None = None
    sweep: list[dict[str, Any]] = field(default_factory=list)
    figures: dict[str, Path] = field(default_factory=dict)
    report_path: Path | None = None
    json_path: Path | None = None
    rig_source: str | None = None
    warnings: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """The ``evaluate --json`` document."""
        out = self.primary.to_dict()
        out["settings"]["rig_file"] = self.rig_source
        out["warnings"] = list(self.warnings)
        if self.second is not None:
            out["second_experiment"] = self.second.to_dict()
            out["second_experiment"]["settings"]["rig_file"] = self.rig_source
            if "ccnn" in self.second.metrics and "ccnn" in self.primary.metrics:
                out["settings"]["second_over_primary_ccnn_rms"] = (
                    self.second.metrics["ccnn"]["rms_error_m"]
                    / self.primary.metrics["ccnn"]["rms_error_m"])
        if self.sweep:
            out["sweep"] = self.sweep
        return out


def _computed_friction(comparison: Comparison) -> tuple[np.ndarray, np.ndarray] | None:
    """Friction by Eq. 13 (training-pattern formula) from the CCNN run's log, for Fig. 19."""
    if "ccnn" not in comparison.logs:
        return None
    from ..data import LogData, make_patterns

    log = comparison.logs["ccnn"]
    cols = [c for c in ("t", "y", "pa", "pb", "true_friction", "true_v") if c in log.frame]
    data = LogData(path=Path("<ccnn run>"), frame=log.frame[cols].reset_index(drop=True),
                   sample_period_s=comparison.rig.ts_s, metadata=dict(log.metadata))
    patterns = make_patterns(data)
    return patterns.frame["t"].to_numpy(), patterns.frame["friction"].to_numpy()


def evaluate(
    rig: RigConfig,
    estimator: Any,
    settings: ExperimentSettings | None = None,
    *,
    second: bool = True,
    plots_dir: str | Path | None = None,
    report_path: str | Path | None = None,
    json_path: str | Path | None = None,
    sweep: bool = False,
    progress: bool = False,
    notes: tuple[str, ...] = (),
    stability: dict[str, Any] | None = None,
    rig_source: str | None = None,
) -> EvaluationResult:
    """CC vs CCNN vs oracle on ``rig``, with figures and a Markdown report.

    Parameters
    ----------
    rig : RigConfig
        The rig and its controller (`frictionnet.rig.paper_rig`: the paper's first
        experiment, λ = 25 1/s, ts = 1 ms; a twin from `frictionnet.identification`).
    estimator : FrictionEstimator or None
        The CCNN friction estimate (usually a `NetworkEstimator` loaded from weights.npz).
    settings : ExperimentSettings, optional
        Trajectory and seed (default: the paper trajectory, Y = 0.3 m, seed 0).
    second : bool
        Also run the paper's other experiment (`second_experiment`) for Fig. 20.
    plots_dir : path-like, optional
        Where to write the PNG figures (Figs. 13–20, sweep).
    report_path : path-like, optional
        Markdown report (needs ``plots_dir``; defaults it to the report's folder).
    json_path : path-like, optional
        Metrics JSON (docs/SPEC.md §8 layout). The figures, the report and the JSON are
        renamed into place together at the end (`frictionnet._io.staged_outputs`): on a
        failure none of them replaces a previous one.
    sweep : bool
        Run the robustness sweep too.
    progress : bool
        Progress bar for the sweep.
    notes : tuple of str
        Extra Markdown lines for the report.
    stability : dict, optional
        A stability report to include.
    rig_source : str, optional
        The rig file ``rig`` was read from, for the report and the JSON.

    Returns
    -------
    EvaluationResult
    """
    if not isinstance(rig, RigConfig):
        raise ParameterError("rig", f"expected RigConfig, got {type(rig).__name__}")
    settings = settings or ExperimentSettings()
    primary = run_comparison(rig, estimator, settings)
    warnings = tuple(estimator_rig_mismatch(estimator, rig, run=primary.logs.get("ccnn"))
                     if estimator is not None else ())
    for w in warnings:
        _log.warning("evaluate: %s", w)
    other = run_comparison(second_experiment(rig), estimator, settings) if second else None
    rows = run_sweep(rig, estimator, settings, progress=progress) if sweep and estimator else []
    if report_path is not None and plots_dir is None:
        plots_dir = Path(report_path).parent
    with staged_outputs():      # the figures, the report and the JSON: all of them or none
        return _write_outputs(rig, primary, other, rows, plots_dir, report_path, json_path,
                              stability=stability, notes=notes, rig_source=rig_source,
                              warnings=warnings)


def _write_outputs(rig: RigConfig, primary: Comparison, other: Comparison | None,
                   rows: list[dict[str, Any]], plots_dir: str | Path | None,
                   report_path: str | Path | None, json_path: str | Path | None, *,
                   stability: dict[str, Any] | None, notes: tuple[str, ...],
                   rig_source: str | None, warnings: tuple[str, ...]) -> EvaluationResult:
    figures: dict[str, Path] = {}
    if plots_dir is not None:
        figures.update(plot_comparison(primary, plots_dir,
                                       computed_friction=_computed_friction(primary)))
        if other is not None and "ccnn" in primary.logs:
            pair = (primary, other) if rig.gains.lambda_per_s <= other.rig.gains.lambda_per_s \
                else (other, primary)
            figures["fig20_lambda_comparison"] = plot_lambda_comparison(*pair, plots_dir)
        if rows:
            figures["sweep"] = plot_sweep(rows, plots_dir)
    result = EvaluationResult(primary=primary, second=other, sweep=rows, figures=figures,
                              rig_source=rig_source, warnings=warnings)
    if report_path is not None:
        write_report(report_path, title="frictionnet evaluation — CC vs CCNN vs oracle",
                     primary=primary, second=other, sweep_rows=rows, figures=figures,
                     stability=stability, rig_source=rig_source,
                     notes=(*notes, *(f"**Warning**: {w}." for w in warnings)))
    if json_path is not None:
        write_json(json_path, result.to_dict())
    return dataclasses.replace(result, report_path=Path(report_path) if report_path else None,
                               json_path=Path(json_path) if json_path else None)
