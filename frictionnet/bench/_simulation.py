"""Bench stage ``simulation``: real-time factor of the simulated rig (not a timed test)."""

from __future__ import annotations

import statistics
import time

__all__ = ["bench_simulation"]


def bench_simulation(*, repeats: int = 5) -> dict[str, float]:
    """Simulated seconds per wall-clock second of the 8 s paper run with the cascade controller.

    ts = 1 ms, 10 RK4 sub-steps of 0.1 ms, LuGre friction, default sensors, one thread.
    Each figure is the median of ``repeats`` runs after a warm-up run (compile / cache load
    excluded; that first call is reported separately).

    Returns
    -------
    dict
        ``sim_realtime_factor`` (compiled closed-loop kernel), ``sim_generic_realtime_factor``
        (Python loop calling `CascadeController.step`, compiled plant), ``sim_run_s`` (one
        compiled 8 s run [s]), ``sim_first_call_s`` (first compiled run in this process,
        the kernel's disk-cache load — or its compilation when the installation's cache is
        empty — included [s]) and ``sim_compiled_kernels`` (how many functions numba
        compiled for that first run; 0 once cached).
    """
    from numba.core import event

    from ..rig import paper_rig, simulate
    from ..trajectory import paper_trajectory

    traj = paper_trajectory()
    rig = paper_rig()
    controller = rig.controller(traj)

    def timed(fast: bool) -> float:
        t0 = time.perf_counter()
        simulate(rig, traj, controller=controller, fast=fast, seed=0)
        return time.perf_counter() - t0

    with event.install_recorder("numba:compile") as rec:
        first = timed(True)
    compiled = {id(e.data["dispatcher"]) for _, e in rec.buffer if e.is_start}
    fast = statistics.median(timed(True) for _ in range(repeats))
    timed(False)
    generic = statistics.median(timed(False) for _ in range(max(1, repeats // 2)))
    duration = traj.duration_s
    return {
        "sim_realtime_factor": duration / fast,
        "sim_generic_realtime_factor": duration / generic,
        "sim_run_s": fast,
        "sim_first_call_s": first,
        "sim_compiled_kernels": float(len(compiled)),
    }
