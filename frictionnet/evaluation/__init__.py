"""Closed-loop evaluation on the simulated rig: the paper's experiments (Figs. 13–20), metrics,
robustness sweep, a Monte Carlo over rigs drawn around a centre rig (on the Dask engine) and
a Markdown report.
"""

from ._evaluate import EvaluationResult, evaluate, second_experiment
from ._experiment import CONTROLLERS, Comparison, ExperimentSettings, run_comparison, run_one
from ._metrics import tracking_metrics
from ._mismatch import estimator_rig_mismatch
from ._montecarlo import (
    MonteCarloResult,
    MonteCarloSpreads,
    draw_rigs,
    plot_monte_carlo,
    read_spreads,
    run_monte_carlo,
)
from ._plots import plot_log
from ._report import metrics_table, sweep_table, write_report
from ._sweep import run_sweep, sweep_cases

__all__ = [
    "CONTROLLERS",
    "Comparison",
    "EvaluationResult",
    "ExperimentSettings",
    "estimator_rig_mismatch",
    "MonteCarloResult",
    "MonteCarloSpreads",
    "draw_rigs",
    "evaluate",
    "metrics_table",
    "plot_log",
    "plot_monte_carlo",
    "read_spreads",
    "run_comparison",
    "run_monte_carlo",
    "run_one",
    "run_sweep",
    "second_experiment",
    "sweep_cases",
    "sweep_table",
    "tracking_metrics",
    "write_report",
]
