"""`frictionnet bench`: what a user waits for, the warm library figures, the host's calibration
and the targets (docs/SPEC.md §8.7).

One private module per stage measures it through the public API of the package it times: a
module ``frictionnet/bench/_NAME.py`` defining ``bench_NAME() -> dict[str, float]`` (flat
figure names): the host's calibration, each command in a fresh process (cold), then the warm
library figures. The stages in `_STAGES` run in that order (a listed module that is not
installed is skipped), then any other such module found in this package.

Every target (`TARGETS`) is stated twice: in the figure's unit on the reference host
(`REFERENCE_HOST`, whose calibration figures are recorded), and as a ratio to one calibration
figure of the host (`Target.calibration`), which is what ``--check`` compares when the
calibration ran (otherwise the figure itself).

`synthetic_patterns` is the training stage's workload (smooth friction-like patterns), public
so that the tests train on the same data.
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import pkgutil
import platform
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from .._lazy import lazy_exports as _lazy_exports
from ..errors import InputError
from ._cold import COLD_COMMANDS, ColdTime, time_cold

__all__ = ["COLD_COMMANDS", "REFERENCE_HOST", "TARGETS", "ColdTime", "Target",
           "available_stages", "check_targets", "figure_names", "format_table",
           "run_benchmarks", "synthetic_patterns", "time_cold", "unmet_targets"]

# the training stage's workload, also the tests' training patterns (loads NumPy and pandas)
__getattr__, __dir__ = _lazy_exports(__name__, {"synthetic_patterns": "._training"},
                                     eager=tuple(__all__))


@dataclass(frozen=True)
class Target:
    """A target of one figure.

    Parameters
    ----------
    comparison : {"le", "ge"}
        The figure must be ≤ (``"le"``, times) or ≥ (``"ge"``, rates) the target.
    value : float
        The target in the figure's own unit, on the reference host (`REFERENCE_HOST`).
    calibration : str or None
        The host calibration figure the target scales with (``calib_python_s``,
        ``calib_numpy_s`` or ``calib_torch_s``); None for a figure that is already a ratio
        measured on the host (``train_ratio``, ``prepare_work_to_read_ratio``, the fleet's
        speed-up and rerun fraction).
    """

    comparison: str
    value: float
    calibration: str | None = None

    def ratio_target(self) -> float | None:
        """The target as a ratio to the calibration: value / calibration for a time,
        value × calibration for a rate (None without a calibration).
        """
        if self.calibration is None:
            return None
        ref = REFERENCE_HOST[self.calibration]
        return self.value / ref if self.comparison == "le" else self.value * ref

    def on_host(self, calibration_s: float | None) -> float:
        """The target on a host whose calibration figure is ``calibration_s`` [s] (the
        reference value when it is None or the target has no calibration).
        """
        r = self.ratio_target()
        if r is None or calibration_s is None:
            return self.value
        return r * calibration_s if self.comparison == "le" else r / calibration_s


#: Calibration figures of the reference host the targets were set on: the project's 2-core
#: test VM (AMD EPYC, Python 3.12, torch 2.13 CPU), quiet (1-minute load ≤ 1).
REFERENCE_HOST: dict[str, float] = {
    "calib_python_s": 0.080,
    "calib_numpy_s": 0.160,
    "calib_torch_s": 1.00,
}

_PY, _NP, _TORCH = "calib_python_s", "calib_numpy_s", "calib_torch_s"

#: figure -> target. Cold figures are fresh ``python -m frictionnet`` processes (`COLD_COMMANDS`)
#: and scale with the pure-Python calibration (start-up is imports and Python code), except
#: ``identify`` (compiled kernels: NumPy) and ``compare`` (training: torch). A figure whose
#: stage is absent from a run (not installed, or left out with ``only``) is not checked.
TARGETS: dict[str, Target] = {
    "cold_version_s": Target("le", 1.0, _PY),
    "cold_help_s": Target("le", 1.0, _PY),
    "cold_datasets_s": Target("le", 1.0, _PY),
    "cold_rig_show_s": Target("le", 1.0, _PY),
    "cold_export_s": Target("le", 1.0, _PY),
    "cold_stability_s": Target("le", 1.0, _PY),
    "cold_prepare_s": Target("le", 2.0, _PY),
    "cold_simulate_s": Target("le", 3.0, _PY),
    "cold_simulate_first_s": Target("le", 30.0, _PY),
    "cold_identify_s": Target("le", 15.0, _NP),
    "cold_compare_s": Target("le", 30.0, _TORCH),
    "sim_realtime_factor": Target("ge", 800.0, _NP),
    "controller_step_us": Target("le", 2.0, _PY),
    "train_paper_rule_s": Target("le", 2.0, _TORCH),
    "train_ratio": Target("le", 0.4),
    "prepare_work_to_read_ratio": Target("le", 1.0),
    "prepare_parquet_rows_per_s": Target("ge", 3_000_000.0, _NP),
    "train_lm_s": Target("le", 1.0, _TORCH),
    "compare_s": Target("le", 60.0, _TORCH),
    "identify_s": Target("le", 60.0, _NP),
    "fleet_speedup_2w": Target("ge", 1.7),
    "fleet_rerun_fraction": Target("le", 0.1),
}

#: The known stages in run order: label -> (module in this package, function).
_STAGES: tuple[tuple[str, str, str], ...] = (
    ("calibration", "_calibration", "bench_calibration"),
    ("cold", "_cold", "bench_cold"),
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
_NOT_FIGURES = ("targets", "seconds", "machine", "cold_runs", "cold_failures")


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


def _load(module: str, func: str) -> Callable[[], Mapping[str, Any]]:
    mod = importlib.import_module(f".{module}", __name__)
    try:
        return getattr(mod, func)
    except AttributeError:
        raise InputError(f"{mod.__file__}: a bench stage module must define {func}()") from None


def _load_average() -> list[float] | None:
    return [round(x, 2) for x in os.getloadavg()] if hasattr(os, "getloadavg") else None


def _processor() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _is_met(value: float, comparison: str, target: float) -> bool:
    return bool(value >= target if comparison == "ge" else value <= target)


def check_targets(figures: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """Compare the figures of a run with `TARGETS`.

    A target with a calibration is checked as a ratio when the run has that calibration
    figure (the figure against ``target_on_host``), otherwise on the figure itself; a
    targeted cold command that failed is not met.

    Returns
    -------
    dict
        figure -> ``value``, ``target`` (reference host), ``comparison``, ``calibration``,
        ``ratio`` and ``ratio_target`` (None without a calibration), ``target_on_host``,
        ``checked`` (``"ratio"`` or ``"value"``), ``met`` (as checked) and ``met_value``
        (the figure against the reference-host target).
    """
    failed = figures.get("cold_failures") or {}
    out: dict[str, dict[str, Any]] = {}
    for name, t in TARGETS.items():
        cold = name[len("cold_"):-len("_s")] if name.startswith("cold_") else None
        if cold is not None and cold in failed:
            out[name] = {"value": None, "target": t.value, "comparison": t.comparison,
                         "calibration": t.calibration, "ratio": None,
                         "ratio_target": t.ratio_target(), "target_on_host": None,
                         "checked": "value", "met": False, "met_value": False,
                         "failure": failed[cold]}
            continue
        if name not in figures:
            continue
        value = float(figures[name])
        cal = figures.get(t.calibration) if t.calibration else None
        ratio = None
        if cal:
            ratio = value / cal if t.comparison == "le" else value * cal
        on_host = t.on_host(cal)
        out[name] = {"value": value, "target": t.value, "comparison": t.comparison,
                     "calibration": t.calibration, "ratio": ratio,
                     "ratio_target": t.ratio_target(), "target_on_host": on_host,
                     "checked": "ratio" if ratio is not None else "value",
                     "met": _is_met(value, t.comparison, on_host),
                     "met_value": _is_met(value, t.comparison, t.value)}
    return out


def _cold_parts(only: tuple[str, ...]) -> tuple[str, ...]:
    """The cold commands named as ``cold:NAME[,NAME…]`` in ``only`` (none: every command);
    `InputError` for a part of another stage or an unknown command.
    """
    parts: list[str] = []
    for item in only:
        label, sep, names = item.partition(":")
        if not sep:
            continue
        if label != "cold":
            raise InputError(f"--only {item}: only the cold stage has parts (cold:NAME, "
                             f"NAME one of {', '.join(COLD_COMMANDS)})")
        for name in names.split(","):
            if name not in COLD_COMMANDS:
                raise InputError(f"--only {item}: no cold command {name!r} (known: "
                                 f"{', '.join(COLD_COMMANDS)})")
            parts.append(name)
    if parts and "cold" in only:
        raise InputError("--only: give cold (every command) or cold:NAME, not both")
    return tuple(dict.fromkeys(parts))


def run_benchmarks(*, only: tuple[str, ...] = (), calibrate: bool = True,
                   progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run every installed stage's benchmark and compare the figures with `TARGETS`.

    Parameters
    ----------
    only : tuple of str
        Stage labels to run (see `available_stages`: ``calibration``, ``cold``,
        ``simulation``, ``controller``, ``estimator``, ``training``, ``prepare``, …); all
        installed stages when empty. ``cold:NAME[,NAME…]`` runs only those commands of the
        cold stage (`COLD_COMMANDS`, e.g. ``cold:prepare``). The calibration runs too unless
        ``calibrate`` is False.
    calibrate : bool
        Run the ``calibration`` stage (first), so that targets are checked as ratios to
        this host.
    progress : callable, optional
        Called with a line of text before each stage.

    Returns
    -------
    dict
        The figures (flat, docs/SPEC.md §8.7 names), ``targets`` (`check_targets`),
        ``seconds`` per stage, ``machine`` (Python, CPUs, processor, the load averages
        before and after the run), and for the cold stage ``cold_runs`` and
        ``cold_failures``.

    Raises
    ------
    InputError
        A label in ``only`` that is not an installed stage.
    """
    table = _stage_table()
    parts = _cold_parts(only)
    only = tuple(s.partition(":")[0] for s in only)
    unknown = [s for s in only if s not in table]
    if unknown:
        raise InputError(f"--only {unknown[0]}: no such benchmark stage in this installation "
                         f"(available: {', '.join(table)})")
    selected = [label for label in table
                if (not only or label in only or (calibrate and label == "calibration"))
                and (calibrate or label != "calibration")]
    load_before = _load_average()
    out: dict[str, Any] = {}
    seconds: dict[str, float] = {}
    for label in selected:
        module, func = table[label]
        if progress:
            progress(f"bench: {label} ...")
        t0 = time.perf_counter()
        stage = _load(module, func)
        out.update(stage(commands=parts) if label == "cold" and parts else stage())
        seconds[label] = round(time.perf_counter() - t0, 2)
    if "train_paper_rule_s" in out and "train_plain_torch_s" in out:
        out["train_ratio"] = out["train_paper_rule_s"] / out["train_plain_torch_s"]
    out["targets"] = check_targets(out)
    out["seconds"] = seconds
    out["machine"] = {"python": platform.python_version(), "cpus": os.cpu_count(),
                      "processor": _processor(), "platform": platform.platform(),
                      "load_average_before": load_before,
                      "load_average_after": _load_average()}
    return out


def unmet_targets(result: Mapping[str, Any]) -> list[str]:
    """Names of the figures of a `run_benchmarks` result that miss their target."""
    return [name for name, t in result.get("targets", {}).items() if not t["met"]]


def figure_names(result: Mapping[str, Any]) -> list[str]:
    """The figure keys of a `run_benchmarks` result, in run order."""
    return [k for k in result if k not in _NOT_FIGURES]


def _unit(name: str) -> str:
    for suffix, unit in (("_per_s", "/s"), ("_us", " µs"), ("_s", " s"), ("_N", " N")):
        if name.endswith(suffix):
            return unit
    return ""


def _num(x: float) -> str:
    return f"{x:.4g}" if abs(x) < 1e5 else f"{x:.3g}"


def format_table(result: Mapping[str, Any]) -> str:
    """The figures of a `run_benchmarks` result as text: one line per figure, with its target
    on the reference host, as a ratio to the calibration, on this host, and whether it is met.
    """
    targets = result.get("targets", {})
    names = figure_names(result)
    names += [n for n in targets if n not in names]           # failed cold commands
    width = max((len(k) for k in names), default=0)
    lines = []
    for key in names:
        t = targets.get(key)
        value = result.get(key)
        shown = "failed" if value is None else _num(float(value)) + _unit(key)
        line = f"{key:<{width}}  {shown:>14}"
        if t is not None:
            op = "≥" if t["comparison"] == "ge" else "≤"
            line += f"   target {op} {_num(t['target'])}{_unit(key)}"
            if t["ratio_target"] is not None:
                what = "×" if t["comparison"] == "ge" else "/"
                line += f" ({what} {t['calibration']} {op} {_num(t['ratio_target'])}"
                if t["ratio"] is not None:
                    line += f", here {_num(t['ratio'])}: {op} {_num(t['target_on_host'])}" \
                            f"{_unit(key)}"
                line += ")"
            line += f": {'met' if t['met'] else 'NOT MET'}"
            if t.get("failure"):
                line += f" ({t['failure']})"
        lines.append(line)
    m = result.get("machine", {})
    if m:
        lines.append(f"machine: {m.get('processor')}, {m.get('cpus')} CPUs, Python "
                     f"{m.get('python')}; load average before {m.get('load_average_before')}, "
                     f"after {m.get('load_average_after')}")
    return "\n".join(lines)
