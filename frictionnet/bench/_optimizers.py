"""Bench stage ``optimizers``: ``train_lm_s`` (docs/SPEC.md §8.7), the paper network trained by
Levenberg–Marquardt (and L-BFGS) on the demo's training data — the default 40 s excitation log
of the simulated rig, patterns decimated by 5 as `frictionnet.pipeline.run_demo` does — to the
held-out error of the demo's SGD settings (17.7 N RMS against the true friction, README).
"""

from __future__ import annotations

import tempfile
import time

__all__ = ["bench_optimizers"]


def _demo_patterns(seed: int = 0, duration_s: float = 40.0, decimate: int = 5):  # noqa: ANN202
    from ..data import make_patterns, read_log
    from ..rig import paper_rig, simulate
    from ..trajectory import excitation_trajectory

    traj = excitation_trajectory(duration_s, seed=seed)
    log = simulate(paper_rig(), traj, seed=seed)
    with tempfile.TemporaryDirectory(prefix="frictionnet-bench-") as tmp:
        path = log.write(f"{tmp}/log.csv")
        return make_patterns(read_log(path), decimate=decimate).frame


def bench_optimizers(*, seed: int = 0, reference: bool = False) -> dict[str, float]:
    """Train the paper network with LM (and L-BFGS) on the demo's patterns; time and score.

    Parameters
    ----------
    seed : int
        Seed of the simulated log and of the weight initialisation.
    reference : bool
        Also train with the demo's SGD settings (target 0.002, 20000 iterations; tens of
        seconds) and report its held-out error and time.

    Returns
    -------
    dict
        ``train_lm_s`` (wall time of the LM fit [s]), ``train_lm_total_s`` (the whole
        `NetworkRegressor.fit` call, in memory), ``lm_holdout_rms_true_N`` (held-out RMS error
        against the true friction [N]), ``lm_iterations``; the same for L-BFGS
        (``train_lbfgs_s``, ``lbfgs_holdout_rms_true_N``); with ``reference`` also
        ``sgd_demo_s`` and ``sgd_demo_holdout_rms_true_N``.
    """
    from ..network import (
        LoggingConfig,
        NetworkRegressor,
        OptimizerConfig,
        StoppingConfig,
        TrainConfig,
    )
    from ..selection import holdout_split, score_prediction

    patterns = _demo_patterns(seed)
    train, held = holdout_split(patterns)
    inputs = ["force", "velocity"]
    out: dict[str, float] = {}
    quiet = LoggingConfig(log_figures=False, progress_bar=False)
    runs = [("lm", TrainConfig(optimizer=OptimizerConfig(name="lm"), seed=seed, logging=quiet)),
            ("lbfgs", TrainConfig(optimizer=OptimizerConfig(name="lbfgs"), seed=seed,
                                  logging=quiet))]
    if reference:
        runs.append(("sgd_demo", TrainConfig(
            stopping=StoppingConfig(max_iterations=20000, target_error=0.002), seed=seed,
            logging=quiet)))
    for name, cfg in runs:
        t0 = time.perf_counter()
        reg = NetworkRegressor(config=cfg).fit(train[inputs], train["friction"])
        total = time.perf_counter() - t0
        key = f"train_{name}_s" if name != "sgd_demo" else "sgd_demo_s"
        out[key] = reg.fit_time_s_
        if name == "lm":
            out["train_lm_total_s"] = total
        h = score_prediction(held["friction"], reg.predict(held), train_inputs=train[inputs],
                             test_inputs=held[inputs], true_friction_N=held["true_friction"])
        out[f"{name}_holdout_rms_true_N"] = float(h["rms_true_friction_N"])
        out[f"{name}_iterations"] = float(reg.n_iter_)
    return out
