"""Private benchmark of the NumPy estimator's scalar path (called by ``frictionnet bench``)."""

from __future__ import annotations

import statistics
import time

__all__ = ["bench_estimator"]


def bench_estimator(*, repeats: int = 21, calls_per_repeat: int = 20000) -> dict[str, float]:
    """Median wall time of one scalar `NetworkEstimator.estimate` call.

    Parameters
    ----------
    repeats : int
        Number of timed batches; the median batch is reported.
    calls_per_repeat : int
        Calls per batch (inputs vary so nothing is cached).

    Returns
    -------
    dict
        ``{"estimator_eval_us": median µs per call}`` with the Table 1 weights.
    """
    from .estimators import TABLE1

    est = TABLE1.estimate
    forces = [(-3000.0 + 6000.0 * i / calls_per_repeat) for i in range(calls_per_repeat)]
    vels = [(-0.5 + 1.0 * ((7 * i) % calls_per_repeat) / calls_per_repeat)
            for i in range(calls_per_repeat)]
    pairs = list(zip(forces, vels, strict=True))
    per_call = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for f, v in pairs:
            est(f, v)
        per_call.append((time.perf_counter() - t0) / calls_per_repeat * 1e6)
    return {"estimator_eval_us": statistics.median(per_call)}
