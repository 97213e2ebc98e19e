"""Benchmark of one CCNN control step (``controller_step_us``, SPEC §8)."""

from __future__ import annotations

import math
import time

__all__ = ["bench_controller"]


def bench_controller(n_steps: int = 40_000, repeats: int = 3) -> dict[str, float]:
    """Median wall time of one CCNN control step on the paper trajectory.

    Each step is timed on its own with `time.perf_counter_ns` (the timer's own overhead,
    measured on an empty interval, is subtracted) over ``n_steps`` steps of an open-loop
    replay of the paper trajectory with small offsets, ``repeats`` times; the best median is
    reported.

    Parameters
    ----------
    n_steps : int
        Steps per repeat (the trajectory is 8 s at 1 ms, so it wraps around).
    repeats : int
        Independent repeats.

    Returns
    -------
    dict
        ``controller_step_us`` (median µs per step) and ``controller_step_p99_us``, with the
        NumPy `NetworkEstimator` holding the paper's Table 1 weights.
    """
    from ..estimators import NetworkEstimator
    from ..trajectory import paper_trajectory
    from ._controller import CascadeController

    traj = paper_trajectory()
    est = NetworkEstimator.table1()
    ctl = CascadeController(traj, estimator=est)
    ts = ctl.gains.ts_s
    n_traj = int(round(traj.duration_s / ts))
    inputs = []
    for k in range(n_traj):
        t = k * ts
        yd, vd, ad = traj(t)
        inputs.append((t, yd + 1e-3 * math.sin(7.0 * t), vd + 0.01 * math.cos(5.0 * t),
                       20.66 * ad / 7.6576e-4 + 2e5 * math.sin(3.0 * t)))
    clock = time.perf_counter_ns
    overhead = sorted(-clock() + clock() for _ in range(2000))[1000]
    best_med, best_p99 = math.inf, math.inf
    for _ in range(repeats):
        ctl.reset()
        samples = []
        step = ctl.step
        for i in range(n_steps):
            t, y, v, p = inputs[i % n_traj]
            t0 = clock()
            step(t, y, v, p)
            samples.append(clock() - t0)
        samples.sort()
        med = (samples[n_steps // 2] - overhead) / 1000.0
        p99 = (samples[int(0.99 * n_steps)] - overhead) / 1000.0
        if med < best_med:
            best_med, best_p99 = med, p99
    return {"controller_step_us": best_med, "controller_step_p99_us": best_p99}
