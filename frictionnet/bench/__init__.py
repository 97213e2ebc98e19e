"""`frictionnet bench`: the performance figures (docs/SPEC.md §8), measured side by side in one
process, and their targets.

One private module per stage measures that stage through the public API of the package it
times: ``_simulation.py`` (``bench_simulation``), ``_controller.py``, ``_estimator.py``,
``_training.py``, ``_prepare.py``, ``_identify.py``, ``_compare.py``, ``_fleet.py``.
A stage is a module ``frictionnet/bench/_NAME.py`` defining ``bench_NAME() -> dict[str, float]``
(flat figure names). The stages in `_STAGES` run in that order; a listed module that is not
installed is skipped, and any other ``_NAME.py`` dropped into this package with a
``bench_NAME`` function is discovered and run after them. The package ships in the wheel, so
``frictionnet bench`` works from an installed copy.
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import pkgutil
import platform
import time
from collections.abc import Callable, Mapping
from typing import Any

from ..errors import InputError

__all__ = ["TARGETS", "available_stages", "run_benchmarks", "unmet_targets"]

#: figure -> (comparison, target). "ge": the figure must be ≥ target; "le": ≤ target.
#: A figure whose stage is absent from a run (not installed, or left out with ``only``) is
#: not checked.
TARGETS: dict[str, tuple[str, float]] = {
    "sim_realtime_factor": ("ge", 500.0),
    "controller_step_us": ("le", 3.5),
    "train_paper_rule_s": ("le", 2.0),
    "train_ratio": ("le", 0.6),
    "prepare_rows_per_s": ("ge", 2_000_000.0),
    "train_lm_s": ("le", 1.0),
    "compare_s": ("le", 60.0),
    "identify_s": ("le", 60.0),
    "fleet_speedup_2w": ("ge", 1.7),
    "fleet_rerun_fraction": ("le", 0.1),
}

#: The known stages in run order: label -> (module in this package, function).
_STAGES: tuple[tuple[str, str, str], ...] = (
    ("simulation", "_simulation", "bench_simulation"),
    ("controller", "_controller", "bench_controller"),
    ("estimator", "_estimator", "bench_estimator"),
    ("training", "_training", "bench_training"),
    ("prepare", "_prepare", "bench_prepare"),
    ("identify", "_identify", "bench_identify"),
    ("compare", "_compare", "bench_compare"),
    ("fleet", "_fleet", "bench_fleet"),
)

#: keys of a result that are not figures
_NOT_FIGURES = ("targets", "seconds", "machine")


def _stage_table() -> dict[str, tuple[str, str]]:
    """Installed stages, label -> (module, function): `_STAGES` first, then discovered ones."""
    table: dict[str, tuple[str, str]] = {}
    for label, module, func in _STAGES:
        if importlib.util.find_spec(f"{__name__}.{module}") is not None:
            table[label] = (module, func)
    listed = {module for _, module, _ in _STAGES}
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        name = info.name
        if name in listed or not name.startswith("_") or name.startswith("__"):
            continue
        table.setdefault(name[1:], (name, f"bench{name}"))
    return table


def available_stages() -> tuple[str, ...]:
    """Labels of the benchmark stages installed in this copy, in run order."""
    return tuple(_stage_table())


def _load(module: str, func: str) -> Callable[[], Mapping[str, float]]:
    mod = importlib.import_module(f".{module}", __name__)
    try:
        return getattr(mod, func)
    except AttributeError:
        raise InputError(f"{mod.__file__}: a bench stage module must define {func}()") from None


def _is_met(value: float, comparison: str, target: float) -> bool:
    return bool(value >= target if comparison == "ge" else value <= target)


def run_benchmarks(*, only: tuple[str, ...] = (),
                   progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run every installed stage's benchmark and compare the figures with `TARGETS`.

    Parameters
    ----------
    only : tuple of str
        Stage labels to run (see `available_stages`: ``simulation``, ``controller``,
        ``estimator``, ``training``, ``prepare``, …); all installed stages when empty.
    progress : callable, optional
        Called with a line of text before each stage.

    Returns
    -------
    dict
        The figures (flat, docs/SPEC.md §8 names), ``targets`` (for each listed figure the run
        produced: value, target, comparison and whether it is met), ``seconds`` per stage and
        ``machine``.

    Raises
    ------
    InputError
        A label in ``only`` that is not an installed stage.
    """
    table = _stage_table()
    unknown = [s for s in only if s not in table]
    if unknown:
        raise InputError(f"--only {unknown[0]}: no such benchmark stage in this installation "
                         f"(available: {', '.join(table)})")
    out: dict[str, Any] = {}
    seconds: dict[str, float] = {}
    for label, (module, func) in table.items():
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
               "met": _is_met(out[name], op, target)}
        for name, (op, target) in TARGETS.items() if name in out
    }
    out["seconds"] = seconds
    out["machine"] = {"python": platform.python_version(), "cpus": os.cpu_count(),
                      "processor": platform.processor() or platform.machine(),
                      "load_average_1min": os.getloadavg()[0] if hasattr(os, "getloadavg")
                      else None}
    return out


def unmet_targets(result: Mapping[str, Any]) -> list[str]:
    """Names of the figures of a `run_benchmarks` result that miss their target."""
    return [name for name, t in result.get("targets", {}).items() if not t["met"]]
