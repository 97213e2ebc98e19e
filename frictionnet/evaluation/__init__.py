"""Closed-loop evaluation on the simulated rig: the paper's experiments (Figs. 13–20), metrics,
robustness sweep and a Markdown report.
"""

from ._evaluate import EvaluationResult, evaluate, second_experiment
from ._experiment import CONTROLLERS, Comparison, ExperimentSettings, run_comparison, run_one
from ._metrics import tracking_metrics
from ._mismatch import estimator_rig_mismatch
from ._plots import plot_log
from ._report import metrics_table, sweep_table, write_report
from ._sweep import run_sweep, sweep_cases

__all__ = [
    "CONTROLLERS",
    "Comparison",
    "EvaluationResult",
    "ExperimentSettings",
    "estimator_rig_mismatch",
    "evaluate",
    "metrics_table",
    "plot_log",
    "run_comparison",
    "run_one",
    "run_sweep",
    "second_experiment",
    "sweep_cases",
    "sweep_table",
    "tracking_metrics",
    "write_report",
]
