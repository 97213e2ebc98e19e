"""Bench stage ``calibration``: how fast this host is, so that targets can be ratios.

Three fixed kernels, each the best of a few runs: a pure-Python loop (what start-up, argument
parsing and the Python controller cost), a NumPy kernel (what compiled array code costs) and
the plain-PyTorch training loop of the ``training`` stage (what torch costs); plus the start-up
of a bare interpreter, the floor of every cold figure.
"""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Callable

__all__ = ["bench_calibration", "numpy_kernel", "python_kernel"]


def python_kernel(n: int = 300_000) -> int:
    """A fixed pure-Python workload: integer arithmetic, calls, dict and string operations."""
    table: dict[int, int] = {}
    acc = 0
    for i in range(n):
        acc = (acc * 31 + i) % 1_000_003
        table[acc & 1023] = table.get(acc & 1023, 0) + 1
        if not i % 97:
            acc += len(str(acc))
    return acc + sum(table.values())


def numpy_kernel(n: int = 1_000_000, rounds: int = 4) -> float:
    """A fixed single-threaded NumPy workload: ufuncs, a sort and a cumulative sum on ``n``
    float64 values (no BLAS, so the thread count of the host does not change it).
    """
    import numpy as np

    x = np.random.default_rng(0).standard_normal(n)
    acc = 0.0
    for _ in range(rounds):
        y = np.tanh(x) * np.exp(-0.5 * x * x)
        acc += float(np.sort(y)[n // 2]) + float(np.cumsum(y)[-1])
    return acc


def _best(fn: Callable[[], object], repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _interpreter_start(repeats: int) -> float:
    cmd = [sys.executable, "-I", "-c", "pass"]
    return _best(lambda: subprocess.run(cmd, check=True), repeats)


def bench_calibration(*, repeats: int = 5, torch_iterations: int = 2000) -> dict[str, float]:
    """Time the host's calibration kernels (best of ``repeats`` runs each).

    Returns
    -------
    dict
        ``calib_python_s`` (`python_kernel`), ``calib_numpy_s`` (`numpy_kernel`),
        ``calib_torch_s`` (``torch_iterations`` iterations of the ``training`` stage's plain
        PyTorch loop on 8000 patterns, one thread, float32; best of 2) and
        ``calib_interpreter_s`` (a fresh ``python -I -c pass``) [s].
    """
    from ._training import plain_torch_seconds

    python_kernel(10_000)
    numpy_kernel(10_000, 1)
    out = {"calib_python_s": _best(python_kernel, repeats),
           "calib_numpy_s": _best(numpy_kernel, repeats)}
    plain_torch_seconds(iterations=50)                      # import and warm up torch
    out["calib_torch_s"] = min(plain_torch_seconds(iterations=torch_iterations)
                               for _ in range(2))
    out["calib_interpreter_s"] = _interpreter_start(repeats)
    return out
