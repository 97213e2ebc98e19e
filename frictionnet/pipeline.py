"""The whole pipeline in one call (``frictionnet demo``): simulate a training log on the
excitation trajectory → prepare patterns → train the network → export the weights →
evaluate CC vs CCNN vs oracle on the paper trajectory, with a report and figures.
"""

from __future__ import annotations

import logging
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["DemoResult", "run_demo"]


@dataclass(frozen=True)
class DemoResult:
    """Paths and headline numbers of one demo run.

    Attributes
    ----------
    out_dir : Path
        The output folder.
    report_path, metrics_path, weights_path : Path
        The Markdown report, the metrics JSON and the trained weights.
    summary : dict
        Headline figures: RMS tracking errors [m] of CC, CCNN and oracle, their ratios,
        training stop reason and iterations, friction errors of the network and the
        Stribeck baseline against the simulator's true friction on held-out data, and the
        time of every stage [s].
    """

    out_dir: Path
    report_path: Path
    metrics_path: Path
    weights_path: Path
    summary: dict[str, Any] = field(default_factory=dict)


def run_demo(
    out_dir: str | Path = "demo-output",
    *,
    training_duration_s: float = 40.0,
    seed: int = 0,
    decimate: int = 5,
    max_iterations: int = 20000,
    target_error: float = 0.002,
    restarts: int = 4,
    sweep: bool = True,
    overwrite: bool = False,
    progress: bool | None = None,
    echo: Callable[[str], None] | None = None,
    rig: Any = None,
    rig_source: str | None = None,
) -> DemoResult:
    """Run simulate → prepare → train → export → evaluate into a fresh folder.

    Parameters
    ----------
    out_dir : path-like
        Output folder; must be new or empty unless ``overwrite``.
    training_duration_s : float
        Length of the simulated training log on the excitation trajectory [s].
    seed : int
        Seed of the excitation trajectory, sensor noise and network initialisation.
    decimate : int
        Keep one pattern in ``decimate`` (zero-phase FIR decimation after filtering): 40 s at
        1 kHz → about 8000 patterns, the size the paper's full-batch iteration is timed on.
    max_iterations, target_error : int, float
        The paper's stopping rule. The demo tightens the paper's 1 % target to 0.2 % and
        allows 20000 iterations: on this rig's log the network reaches 1 % after a few
        hundred iterations, before it has learnt the stick region (its closed-loop error is
        then about twice the oracle's); 0.3 % is reached after 1000–15000 iterations, still
        1.3 × the oracle; with 20000 iterations it comes within about 5 % of the oracle.
    restarts : int
        Independent trainings (seeds ``seed …``, 4 by default); with more than one, the one
        with the lowest error on the inner validation rows of the training part is kept
        (blocks spread across it, `frictionnet.selection.inner_split`, as ``train`` and
        ``compare`` choose), each trained on the rest. The held-out block it reports takes
        no part in the choice.
    sweep : bool
        Also run the robustness sweep.
    overwrite : bool
        Replace a non-empty ``out_dir``. The run is written in a stage folder beside
        ``out_dir`` and renamed into place at the end (`frictionnet._io.staged_folder`):
        a failed, interrupted or killed run leaves ``out_dir`` as it was, and a second run
        on the same ``out_dir`` is refused.
    progress : bool or None
        Progress bars (training, sweep) on stderr; None (default): only when stderr is a
        terminal.
    echo : callable, optional
        Receives one line per stage (default: logged at INFO level on the ``frictionnet``
        logger, which prints nothing unless logging is configured, as the CLI does).
    rig : RigConfig, optional
        The simulated rig, its sensors and its controller (gains, beliefs, delay) for both
        the training log and the evaluation (default: `frictionnet.rig.paper_rig`, which
        gives exactly the numbers without it).
    rig_source : str, optional
        The rig file's name, for the report.

    Returns
    -------
    DemoResult
    """
    from ._io import staged_folder
    from .errors import ParameterError
    from .rig import RigConfig, paper_rig

    rig = paper_rig() if rig is None else rig
    if not isinstance(rig, RigConfig):
        raise ParameterError("rig", f"expected RigConfig, got {type(rig).__name__}")
    if progress is None:
        progress = sys.stderr.isatty()
    with staged_folder(out_dir, overwrite=overwrite) as staged:
        res = _run_stages(staged.stage, training_duration_s=training_duration_s, seed=seed,
                          decimate=decimate, max_iterations=max_iterations,
                          target_error=target_error, restarts=restarts, sweep=sweep,
                          progress=progress, say=echo or _log.info, shown=staged.shown,
                          rig=rig, rig_source=rig_source)
    return DemoResult(out_dir=staged.final, report_path=staged.shown(res.report_path),
                      metrics_path=staged.shown(res.metrics_path),
                      weights_path=staged.shown(res.weights_path), summary=res.summary)


_log = logging.getLogger(__name__)


def _run_stages(out: Path, *, training_duration_s: float, seed: int, decimate: int,
                max_iterations: int, target_error: float, restarts: int, sweep: bool,
                progress: bool, say: Callable[[str], None], shown: Callable[[Path], Path | None],
                rig: Any, rig_source: str | None) -> DemoResult:
    """The five stages of `run_demo` inside its (stage) output folder.

    Data flows in memory from stage to stage (log → patterns → estimator); each stage's
    files are outputs for the user, never read back.
    """
    from . import data
    from .control import stability_report
    from .estimators import StribeckBaseline, export_weights
    from .evaluation import ExperimentSettings, evaluate
    from .network import (
        FrictionDataModule,
        LoggingConfig,
        StoppingConfig,
        TrainConfig,
        ValidationConfig,
        train_network,
    )
    from .rig import simulate
    from .trajectory import excitation_trajectory

    times: dict[str, float] = {}

    def stage(n: int, name: str) -> float:
        say(f"[{n}/5] {name} ...")
        return time.perf_counter()

    t0 = stage(1, f"simulate a {training_duration_s:g} s training log (excitation, CC)")
    # the paper's excitation, kept inside a smaller rig's stroke
    reach = min(0.32, 0.6 * rig.cylinder.singular_position_m)
    traj = excitation_trajectory(training_duration_s, seed=seed, max_position_m=reach)
    log = simulate(rig, traj, seed=seed)
    log_path = log.write(out / "training_log.csv")
    times["simulate_s"] = time.perf_counter() - t0
    _log.debug("training log: %d samples at ts = %g s, rms tracking error %.4g mm, %d fault "
               "samples, %.2f s", len(log.frame), rig.ts_s, 1e3 * log.tracking_error_rms_m(),
               int((log.frame["fault"] != 0).sum()) if "fault" in log.frame else 0,
               times["simulate_s"])

    t0 = stage(2, "prepare training patterns (Eq. 13)")
    patterns = data.prepare(log, out / "patterns.csv", plot_path=out / "patterns.png",
                            decimate=decimate)
    times["prepare_s"] = time.perf_counter() - t0
    pm = patterns.metadata
    _log.debug("patterns: %d rows, differentiation %s %s, mass %s kg, %.2f s", len(patterns),
               pm.get("method"), pm.get("params"), pm.get("mass_kg"), times["prepare_s"])

    t0 = stage(3, "train the 2-4-1 network (Lightning, paper stopping rule)")
    config = TrainConfig(seed=seed,
                         stopping=StoppingConfig(max_iterations=max_iterations,
                                                 target_error=target_error),
                         validation=ValidationConfig(restarts=restarts),
                         logging=LoggingConfig(progress_bar=progress))
    result = train_network(patterns.frame, config, out_dir=out / "run",
                           patterns_metadata=patterns.metadata)
    times["train_s"] = time.perf_counter() - t0
    estimator = result.estimator
    network_rms_true = result.holdout.get("rms_true_friction_N")
    _log.debug("network: %s after %d iterations, total output error train %.4g, held-out "
               "%.4g; held-out RMS friction error %.4g N; %.2f s", result.stop_reason,
               result.iterations, result.final_train_error, result.final_validation_error,
               result.holdout["rms_friction_N"], times["train_s"])

    # the Stribeck baseline on the network's training block, scored on its held-out block
    split = FrictionDataModule(patterns.frame)
    baseline = StribeckBaseline().fit(split.train_frame, split.train_frame["friction"])
    held = split.val_frame
    baseline_rms_true = None
    if "true_friction" in held:
        err = baseline.predict(held) - held["true_friction"].to_numpy()
        baseline_rms_true = float(np.sqrt(np.mean(err**2)))
    _log.debug("Stribeck baseline on the same split: %s; held-out RMS error vs the true "
               "friction %s N (network %s N)",
               ", ".join(f"{k} {v:.4g}" for k, v in baseline.params_.items()),
               "n/a" if baseline_rms_true is None else f"{baseline_rms_true:.4g}",
               "n/a" if network_rms_true is None else f"{network_rms_true:.4g}")

    t0 = stage(4, "export the weights (npz, json, C header, Table 1 layout)")
    export_dir = out / "export"
    for fmt, name in (("npz", "weights.npz"), ("json", "weights.json"),
                      ("c", "frictionnet_weights.h"), ("table", "table1.txt")):
        export_weights(estimator, fmt, export_dir / name)
    times["export_s"] = time.perf_counter() - t0

    t0 = stage(5, "evaluate CC vs CCNN vs oracle on the paper trajectory"
                  + (" + robustness sweep" if sweep else ""))
    stab = stability_report(rig.gains, rig.cylinder, friction_error_bound_N=1000.0).to_dict()
    notes = (
        f"Training log: `{log_path.name}` ({training_duration_s:g} s excitation, CC, seed {seed}); "
        f"{len(patterns)} patterns.",
        (f"Network: seed {seed}" if restarts == 1 else
         f"Network: seed {result.estimator.metadata.get('seed', seed)}, the best of "
         f"{restarts} restarts on the inner validation rows of the training part (blocks "
         "spread across it; the held-out block took no part)")
        + f", stopped by `{result.stop_reason}` after "
        f"{result.iterations} iterations (target {target_error:g}); "
        f"held-out error vs true friction {network_rms_true:.1f} N RMS "
        f"(Stribeck baseline: {baseline_rms_true:.1f} N RMS)."
        if network_rms_true is not None and baseline_rms_true is not None else "",
    )
    ev = evaluate(rig, estimator, ExperimentSettings(seed=seed), plots_dir=out / "figures",
                  report_path=out / "report.md", json_path=out / "metrics.json", sweep=sweep,
                  progress=progress, notes=tuple(n for n in notes if n), stability=stab,
                  rig_source=rig_source)
    times["evaluate_s"] = time.perf_counter() - t0
    m = ev.primary.metrics
    _log.debug("evaluation: RMS tracking error %s; %d figures; %.2f s",
               ", ".join(f"{k.upper()} {1e3 * v['rms_error_m']:.4g} mm" for k, v in m.items()),
               len(ev.figures), times["evaluate_s"])
    summary = {
        "cc_rms_error_m": m["cc"]["rms_error_m"],
        "ccnn_rms_error_m": m["ccnn"]["rms_error_m"],
        "oracle_rms_error_m": m["oracle"]["rms_error_m"],
        "ccnn_over_cc": ev.primary.ratio("ccnn", "cc"),
        "ccnn_over_oracle": ev.primary.ratio("ccnn", "oracle"),
        "stop_reason": result.stop_reason,
        "iterations": result.iterations,
        "network_heldout_rms_true_N": network_rms_true,
        "baseline_heldout_rms_true_N": baseline_rms_true,
        "n_patterns": len(patterns),
        **{k: round(v, 2) for k, v in times.items()},
    }
    if ev.second is not None:
        summary["ccnn_lambda30_rms_error_m"] = ev.second.metrics["ccnn"]["rms_error_m"]
    say(f"done in {sum(times.values()):.0f} s: report {shown(out / 'report.md')}")
    return DemoResult(out_dir=out, report_path=out / "report.md",
                      metrics_path=out / "metrics.json", weights_path=result.weights_path,
                      summary=summary)
