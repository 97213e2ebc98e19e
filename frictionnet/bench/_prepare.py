"""Bench stage ``prepare``: throughput of the ``prepare`` path (log rows → patterns per second)."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

__all__ = ["bench_prepare"]


def _synthetic_log(path: Path, n_rows: int, *, seed: int = 0) -> None:
    """A log with every column of a simulated-rig log (docs/SPEC.md §8), 1 kHz, realistic noise.

    Written like every CSV of the toolkit (pyarrow, shortest round-trip repr of each float;
    this setup is not timed).
    """
    import pandas as pd

    from .._csv import write_csv
    from ..params import CylinderParams

    rng = np.random.default_rng(seed)
    cyl = CylinderParams()
    t = np.arange(n_rows) * 1e-3
    w = 2 * np.pi * 0.5
    y = 0.2 * np.sin(w * t)
    v = 0.2 * w * np.cos(w * t)
    a = -0.2 * w * w * np.sin(w * t)
    fric = 250.0 * np.tanh(v / 1e-3) + 1000.0 * v
    dp = (cyl.mass_kg * a + fric) / cyl.area_m2
    pa = 5e6 + 0.5 * dp
    pb = 5e6 - 0.5 * dp
    cols = {
        "t": t, "y": y + rng.normal(0, 5e-6, n_rows), "pa": pa + rng.normal(0, 2e4, n_rows),
        "pb": pb + rng.normal(0, 2e4, n_rows), "u": rng.normal(0, 1, n_rows),
        "uc": rng.normal(0, 1, n_rows), "yd": y, "fault": np.zeros(n_rows), "true_y": y,
        "true_v": v, "true_a": a, "true_pa": pa, "true_pb": pb, "true_friction": fric,
    }
    write_csv(path, pd.DataFrame(cols))


def bench_prepare(n_rows: int = 1_000_000, *, repeats: int = 3) -> dict[str, float]:
    """Time the project's ``prepare`` path on a synthetic log of ``n_rows`` rows.

    The log (every column of a simulated-rig log, written once, untimed) is parsed,
    validated, filtered, differentiated and written as patterns CSV + JSON, exactly as
    ``frictionnet prepare LOG.csv --out P.csv --no-plot`` does. Best of ``repeats`` runs,
    after a small warm-up (so the numba CSV formatter is compiled).

    Returns
    -------
    dict
        ``prepare_rows_per_s`` (log rows per second) and ``prepare_s`` (seconds for the run).
    """
    from ..data import prepare
    from ..params import CylinderParams

    cyl = CylinderParams()

    with tempfile.TemporaryDirectory(prefix="frictionnet-bench-") as tmp:
        d = Path(tmp)
        _synthetic_log(d / "warm.csv", 2_000)
        prepare(d / "warm.csv", d / "warm_p.csv", mass_kg=cyl.mass_kg, area_m2=cyl.area_m2)
        _synthetic_log(d / "log.csv", n_rows)
        best = float("inf")
        for _ in range(max(1, repeats)):
            t0 = time.perf_counter()
            prepare(d / "log.csv", d / "patterns.csv", mass_kg=cyl.mass_kg,
                    area_m2=cyl.area_m2)
            best = min(best, time.perf_counter() - t0)
    return {"prepare_rows_per_s": n_rows / best, "prepare_s": best}
