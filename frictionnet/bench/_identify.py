"""Performance figure of the identification for ``frictionnet bench`` (not a timed test)."""

from __future__ import annotations

import time

__all__ = ["bench_identify"]


def bench_identify(*, duration_s: float = 40.0, seed: int = 1) -> dict[str, float]:
    """Wall and CPU time of `frictionnet.identification.identify` on a 40 s excitation log.

    The log is a closed-loop cascade-controller run on the paper's rig along
    `excitation_trajectory` (sensor noise on); the identification estimates every group
    (mass, friction, bulk modulus, valve gain, leakage, dead zone) without the validation
    replays. The compiled parts (numba) are warmed up on a short log first.

    Returns
    -------
    dict
        ``identify_s`` (wall-clock [s]; target ≤ 60 s on one core), ``identify_cpu_s``
        (process CPU time [s], all threads) and ``identify_samples`` (log rows).
    """
    from frictionnet.identification import identify
    from frictionnet.rig import paper_rig, simulate
    from frictionnet.trajectory import excitation_trajectory

    def log_of(length_s: float):
        traj = excitation_trajectory(length_s, seed=seed)
        return simulate(paper_rig(), traj, seed=seed)

    identify(log_of(12.0), validate=False)  # warm-up: numba compile / cache load
    log = log_of(duration_s)
    wall, cpu = time.perf_counter(), time.process_time()
    identify(log, validate=False)
    return {"identify_s": time.perf_counter() - wall,
            "identify_cpu_s": time.process_time() - cpu,
            "identify_samples": float(len(log.frame))}
