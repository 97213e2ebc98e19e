"""`frictionnet bench`: the performance figures of SPEC §8, measured side by side in one process.

Each stage provides its own private measurement function; this module runs them, compares
them with the targets of the issues and writes one JSON document.
"""

from __future__ import annotations

import importlib
import os
import platform
import time
from collections.abc import Callable
from typing import Any

__all__ = ["TARGETS", "run_benchmarks"]

#: metric -> (comparison, target). "ge": the figure must be ≥ target; "le": ≤ target.
TARGETS: dict[str, tuple[str, float]] = {
    "sim_realtime_factor": ("ge", 100.0),
    "controller_step_us": ("le", 20.0),
    "train_paper_rule_s": ("le", 5.0),
    "train_ratio": ("le", 1.5),
    "prepare_rows_per_s": ("ge", 1_000_000.0),
}

# (label, module, function) — imported lazily so one missing stage does not stop the others
_STAGES = (
    ("simulation", "frictionnet.rig._bench", "bench_simulation"),
    ("controller", "frictionnet.control._bench", "bench_controller"),
    ("estimator", "frictionnet._bench_estimator", "bench_estimator"),
    ("training", "frictionnet.network._bench", "bench_training"),
    ("prepare", "frictionnet.data._bench", "bench_prepare"),
)


def _load(module: str, func: str) -> Callable[[], dict[str, float]]:
    return getattr(importlib.import_module(module), func)


def run_benchmarks(*, only: tuple[str, ...] = (),
                   progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run every stage's benchmark and check the targets.

    Parameters
    ----------
    only : tuple of str
        Stage labels to run (``simulation``, ``controller``, ``estimator``, ``training``,
        ``prepare``); all when empty.
    progress : callable, optional
        Called with a line of text before each stage.

    Returns
    -------
    dict
        The figures (flat, SPEC §8 names), ``targets`` (each with value, target and whether
        it is met), ``seconds`` per stage and ``machine``.
    """
    out: dict[str, Any] = {}
    seconds: dict[str, float] = {}
    for label, module, func in _STAGES:
        if only and label not in only:
            continue
        if progress:
            progress(f"bench: {label} ...")
        t0 = time.perf_counter()
        out.update(_load(module, func)())
        seconds[label] = round(time.perf_counter() - t0, 2)
    if "train_paper_rule_s" in out and "train_plain_torch_s" in out:
        out["train_ratio"] = out["train_paper_rule_s"] / out["train_plain_torch_s"]
    out["targets"] = {
        name: {"value": out[name], "target": target, "comparison": op,
               "met": bool(out[name] >= target if op == "ge" else out[name] <= target)}
        for name, (op, target) in TARGETS.items() if name in out
    }
    out["seconds"] = seconds
    out["machine"] = {"python": platform.python_version(), "cpus": os.cpu_count(),
                      "processor": platform.processor() or platform.machine()}
    return out
