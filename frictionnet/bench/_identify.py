"""Performance figures of the identification for ``frictionnet bench`` (not a timed test)."""

from __future__ import annotations

import time

__all__ = ["bench_identify"]


def bench_identify(*, duration_s: float = 40.0, seed: int = 1) -> dict[str, float]:
    """Wall and CPU time of `frictionnet.identification.identify` on a 40 s excitation log.

    The log is a closed-loop cascade-controller run on the paper's rig along
    `excitation_trajectory` (sensor noise on); the identification estimates every group
    (the delay searched, mass, friction, bulk modulus, valve gain, leakage, dead zone, sensor
    noise) and validates the twin (open-loop replay, closed-loop replay). Before it, the
    open-loop replay (numba) is called once on tiny inputs — what a fresh process pays for
    it — and the run is warmed up on a short log.

    Returns
    -------
    dict
        ``identify_first_call_s`` (the open-loop replay's first call in this process: a
        disk-cache load, or its compilation when the installation's cache is empty [s]),
        ``identify_compiled_kernels`` (how many functions numba compiled for that call and
        the warm-up; 0 once cached), ``identify_s`` (wall-clock of the call, validation
        included [s]; target ≤ 60 s on one core), ``identify_validate_s`` (the
        validation's part of it [s]),
        ``identify_cpu_s`` (process CPU time of the call [s], all threads) and
        ``identify_samples`` (log rows).
    """
    import numpy as np
    from numba.core import event

    from frictionnet.identification import identify
    from frictionnet.rig import paper_rig, replay_open_loop, simulate
    from frictionnet.trajectory import excitation_trajectory

    rig = paper_rig()

    def log_of(length_s: float):
        traj = excitation_trajectory(length_s, seed=seed)
        return simulate(rig, traj, seed=seed)

    warm = log_of(12.0)
    with event.install_recorder("numba:compile") as rec:
        t0 = time.perf_counter()
        replay_open_loop(cylinder=rig.cylinder, friction=rig.friction, x0=np.zeros((1, 5)),
                         starts=np.array([0]), ue_V=np.zeros(20), n_steps=10, ts_s=rig.ts_s)
        first = time.perf_counter() - t0
        identify(warm)  # warm-up: the LuGre state, the filters' designs, scipy's first calls
    compiled = {id(e.data["dispatcher"]) for _, e in rec.buffer if e.is_start}

    log = log_of(duration_s)
    wall, cpu = time.perf_counter(), time.process_time()
    res = identify(log)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    return {"identify_first_call_s": first,
            "identify_compiled_kernels": float(len(compiled)),
            "identify_s": wall,
            "identify_validate_s": float(res.details["validate_s"]),
            "identify_cpu_s": cpu,
            "identify_samples": float(len(log.frame))}
