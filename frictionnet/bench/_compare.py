"""Bench stage ``compare``: `compare_models` with the default models on 25 k patterns, one core.

The patterns are a 25 s excitation log of the default simulated rig (seed 0) through
`frictionnet.data.prepare`, cut to exactly 25 000 rows; the simulation and the preparation
are not timed, only `compare_models` (every default model: fits, restarts, scores).
"""

from __future__ import annotations

import time

__all__ = ["bench_compare"]

N_PATTERNS = 25_000


def _patterns(n_rows: int) -> object:
    from ..data import Patterns, prepare
    from ..rig import paper_rig, simulate
    from ..trajectory import excitation_trajectory

    duration = n_rows / 1000.0 + 1.0          # 1 kHz; the filter drops edge samples
    traj = excitation_trajectory(duration_s=duration)
    patterns = prepare(simulate(paper_rig(), traj, seed=0))
    frame = patterns.frame.iloc[:n_rows].reset_index(drop=True)
    if len(frame) < n_rows:  # pragma: no cover - the log is long enough by construction
        raise RuntimeError(f"bench compare: only {len(frame)} patterns")
    return Patterns(frame=frame, metadata=dict(patterns.metadata))


def bench_compare(n_patterns: int = N_PATTERNS) -> dict[str, float]:
    """Time `compare_models` with the default models on ``n_patterns`` patterns, one torch
    thread.

    Returns
    -------
    dict
        ``compare_s`` (wall time [s]) and ``compare_patterns`` (rows compared).
    """
    import torch

    from ..selection import compare_models

    patterns = _patterns(n_patterns)
    old = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        t0 = time.perf_counter()
        compare_models(patterns)
        dt = time.perf_counter() - t0
    finally:
        torch.set_num_threads(old)
    return {"compare_s": dt, "compare_patterns": float(n_patterns)}
