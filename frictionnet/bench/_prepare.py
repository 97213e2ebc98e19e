"""Bench stage ``prepare``: ``prepare``'s own work against pandas reading the same CSV, and the
Parquet fast path (log rows → patterns per second).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any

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


def _best(fn: Any, repeats: int, outputs: tuple[Path, ...] = ()) -> tuple[float, Any]:
    """The shortest wall time of ``repeats`` calls [s] and the last result; ``outputs`` are
    removed before each call (untimed), so every call writes new files as a first run does.
    """
    best, out = float("inf"), None
    for _ in range(max(1, repeats)):
        for f in outputs:
            f.unlink(missing_ok=True)
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def bench_prepare(n_rows: int = 1_000_000, *, repeats: int = 3) -> dict[str, float]:
    """Time the ``prepare`` path on a synthetic log of ``n_rows`` rows (every column of a
    simulated-rig log, written once, untimed), each part best of ``repeats`` after a warm-up.

    * ``prepare_pandas_read_s``: ``pandas.read_csv(LOG.csv)`` alone, the yardstick;
    * ``prepare_read_s``: `frictionnet.data.read_log` on it (parse + validation);
    * ``prepare_work_s``: `make_patterns` on the log read — prepare's own work (filtering,
      differentiation, patterns), neither reading nor writing;
    * ``prepare_write_s``: writing the patterns CSV + JSON (lossless, pyarrow);
    * ``prepare_s`` / ``prepare_rows_per_s``: the whole ``prepare LOG.csv --out P.csv``;
    * ``prepare_parquet_s`` / ``prepare_parquet_rows_per_s``: the whole
      ``prepare LOG.parquet --out P.parquet``, the fast path for big records (the log
      written by ``pandas.DataFrame.to_parquet``, as a user would).

    Every write goes to new files (the previous ones removed, untimed).

    Returns
    -------
    dict
        The figures above and ``prepare_work_to_read_ratio`` = work / pandas' read.
    """
    import pandas as pd

    from ..data import make_patterns, prepare, read_log
    from ..params import CylinderParams

    cyl = CylinderParams()
    opts = {"mass_kg": cyl.mass_kg, "area_m2": cyl.area_m2}
    with tempfile.TemporaryDirectory(prefix="frictionnet-bench-") as tmp:
        d = Path(tmp)
        _synthetic_log(d / "warm.csv", 2_000)
        prepare(d / "warm.csv", d / "warm_p.csv", **opts)
        prepare(d / "warm.csv", d / "warm_p.parquet", **opts)
        log_csv, log_pq = d / "log.csv", d / "log.parquet"
        _synthetic_log(log_csv, n_rows)
        pd.read_csv(log_csv).to_parquet(log_pq, index=False)  # as a user would write it
        pandas_read, _ = _best(lambda: pd.read_csv(log_csv), repeats)
        read, log = _best(lambda: read_log(log_csv), repeats)
        work, patterns = _best(lambda: make_patterns(log, **opts), repeats)
        csv_out, pq_out = d / "patterns.csv", d / "patterns.parquet"
        outs = (csv_out, csv_out.with_suffix(".json"))
        write, _ = _best(lambda: patterns.write(csv_out), repeats, outs)
        whole, _ = _best(lambda: prepare(log_csv, csv_out, **opts), repeats, outs)
        whole_pq, _ = _best(lambda: prepare(log_pq, pq_out, **opts), repeats,
                            (pq_out, pq_out.with_suffix(".json")))
    return {"prepare_pandas_read_s": pandas_read, "prepare_read_s": read,
            "prepare_work_s": work, "prepare_write_s": write,
            "prepare_work_to_read_ratio": work / pandas_read,
            "prepare_s": whole, "prepare_rows_per_s": n_rows / whole,
            "prepare_parquet_s": whole_pq, "prepare_parquet_rows_per_s": n_rows / whole_pq}
