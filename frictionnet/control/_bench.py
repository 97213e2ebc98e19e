"""Benchmark of one CCNN control step (``controller_step_us``, SPEC §8)."""

from __future__ import annotations

import math
import time

from .._network_math import network_forward

__all__ = ["bench_controller"]

# Table 1 of the paper (SPEC §6) in the flat layout of `_network_math`; used only when the
# NumPy estimator module is not importable. Scales of the order of the rig's signals.
_TABLE1_FLAT = (
    2.090, 0.6337, 2.326,
    -0.038, 3.712, -0.067,
    -3.085, -0.942, 3.561,
    0.675, 3.048, -0.198,
    1.093, -0.872, -1.812, 1.099, 0.872,
    0.0, 0.0, 7657.6, 0.656,
    0.0, 1000.0,
)


class _FlatNetworkEstimator:
    """Minimal stand-in for `NetworkEstimator`: scalar forward of `_network_math`."""

    kind = "network"

    def __init__(self, flat_weights: tuple[float, ...]) -> None:
        self.flat_weights = tuple(float(v) for v in flat_weights)

    def estimate(self, force_N: float, velocity_m_per_s: float) -> float:
        return network_forward(force_N, velocity_m_per_s, self.flat_weights)

    def estimate_array(self, force_N, velocity_m_per_s):  # pragma: no cover - unused
        raise NotImplementedError


def _network_estimator() -> object:
    """The project's NumPy `NetworkEstimator` with Table 1 weights, or the stand-in."""
    try:
        from ..estimator import NetworkEstimator
    except ImportError:  # estimator stage not installed: same arithmetic, same cost
        return _FlatNetworkEstimator(_TABLE1_FLAT)
    return NetworkEstimator.table1()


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
        ``controller_step_us`` (median µs per step), ``controller_step_p99_us``,
        ``controller_estimator`` (1.0 when the project's NetworkEstimator was used, 0.0 for
        the stand-in).
    """
    from ..trajectory import paper_trajectory
    from ._controller import CascadeController

    traj = paper_trajectory()
    est = _network_estimator()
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
    used_project = 0.0 if isinstance(est, _FlatNetworkEstimator) else 1.0
    return {"controller_step_us": best_med, "controller_step_p99_us": best_p99,
            "controller_estimator": used_project}
