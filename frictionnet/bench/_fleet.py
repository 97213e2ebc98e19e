"""Performance figures of ``frictionnet fleet`` for ``frictionnet bench`` (not a timed test).

A small simulated fleet runs through `frictionnet.fleet.run_fleet` on an embedded
LocalCluster with one worker and with two, alternated (1, 2, 1, 2, … into fresh output
folders: cluster start, worker imports and every log's chain included — what a user waits
for), then once more with nothing changed.
"""

from __future__ import annotations

import os
import statistics
import tempfile
import time
from pathlib import Path

__all__ = ["bench_fleet"]


def _make_fleet(root: Path, actuators: int, duration_s: float) -> Path:
    import dataclasses

    from frictionnet.rig import LuGreFriction, RigConfig, paper_rig, save_rig, simulate
    from frictionnet.trajectory import excitation_trajectory

    base = paper_rig()
    for k in range(actuators):
        folder = root / f"b{k + 1:02d}"
        folder.mkdir(parents=True)
        save_rig(RigConfig(friction=LuGreFriction()), folder / "rig.toml")
        f = base.friction
        rig = base.replace(friction=dataclasses.replace(
            f, coulomb_N=f.coulomb_N * (0.9 + 0.05 * k), static_N=f.static_N * (0.9 + 0.05 * k)))
        for j, date in enumerate(("2026-01-15", "2026-04-15")):
            seed = 100 + 10 * k + j
            simulate(rig, excitation_trajectory(duration_s, seed=seed), seed=seed).write(
                folder / f"{date}.csv")
    return root


def bench_fleet(*, actuators: int = 6, duration_s: float = 12.0, pairs: int = 2
                ) -> dict[str, float]:
    """Wall time of a fleet of ``actuators`` × 2 logs on 1 and on 2 workers, alternated.

    Per log: identify (with its validation), prepare, compare (Stribeck and the paper's
    network by Levenberg–Marquardt), evaluate on the twin (paper trajectory, first
    experiment), export.

    Returns
    -------
    dict
        ``fleet_1w_s``, ``fleet_2w_s`` (the fastest of ``pairs`` runs each [s]),
        ``fleet_speedup_2w`` (their ratio; target ≥ 1.7 on 2 free cores),
        ``fleet_speedup_2w_median`` (ratio of the medians), ``fleet_rerun_s`` (a rerun with
        nothing changed [s]), ``fleet_rerun_fraction`` (rerun / 1-worker run; target ≤ 0.1),
        ``fleet_logs``, ``fleet_load_1min`` (load average at the end).
    """
    from frictionnet.fleet import FleetSettings, run_fleet

    settings = FleetSettings(models=("stribeck", "paper-net-lm"), second=False)
    times: dict[int, list[float]] = {1: [], 2: []}
    with tempfile.TemporaryDirectory(prefix="frictionnet-bench-fleet-") as tmp:
        src = _make_fleet(Path(tmp) / "fleet", actuators, duration_s)
        run = 0
        last_one = None
        for _ in range(pairs):
            for workers in (1, 2):
                out = Path(tmp) / f"out-{run}"
                run += 1
                t0 = time.perf_counter()
                res = run_fleet(src, out, settings=settings, workers=workers)
                times[workers].append(time.perf_counter() - t0)
                if (res.table["status"] != "ok").any():
                    bad = res.table[res.table["status"] != "ok"].iloc[0]
                    raise RuntimeError(f"bench fleet: {bad['actuator']} {bad['date']}: "
                                       f"{bad['error']}")
                if workers == 1:
                    last_one = out
        t0 = time.perf_counter()
        again = run_fleet(src, last_one, settings=settings, workers=1)
        rerun = time.perf_counter() - t0
        assert again.computed == 0
    t1, t2 = min(times[1]), min(times[2])
    return {"fleet_1w_s": t1, "fleet_2w_s": t2, "fleet_speedup_2w": t1 / t2,
            "fleet_speedup_2w_median": statistics.median(times[1])
            / statistics.median(times[2]),
            "fleet_rerun_s": rerun, "fleet_rerun_fraction": rerun / t1,
            "fleet_logs": float(2 * actuators),
            "fleet_load_1min": os.getloadavg()[0] if hasattr(os, "getloadavg") else -1.0}
