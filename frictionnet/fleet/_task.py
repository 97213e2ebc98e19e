"""One log through the chain a user would run by hand, as one Dask task (`run_log`):

identify the twin (``identify LOG --rig START --out twin.toml --json identify.json``) →
patterns with the twin's mass and area (``prepare LOG --rig twin.toml``) → compare and select
(``compare patterns.csv --json --plot --report --save-selected model``) → CC vs CCNN on the
twin (``evaluate --weights model/… --rig twin.toml --json --report``) → the selected
estimator exported (``export --format npz`` and ``--format c``, or a parametric model's C
header). The same library functions the commands call, into the log's own folder::

    ACTUATOR/DATE/  result.json  twin.toml  identify.json  identify.png
                    patterns.csv  patterns.json  patterns.png
                    compare.json  compare.png  compare.md  model/weights.npz|estimator.json
                    evaluation/metrics.json  evaluation/report.md  evaluation/fig*.png
                    export/weights.npz|estimator.json  export/friction.h

The folder is written beside its place and renamed in when complete (`staged_folder`), so a
killed worker leaves the previous folder or nothing. A log that fails gets a folder holding
only ``result.json`` with its status (``error``: bad input, the one-line message; ``failed``:
an internal error) and the stage. The task returns the table row (a small dict); messages,
warnings and printed output of the library are kept in ``result.json``, not printed.
"""

from __future__ import annotations

import contextlib
import io
import json
import logging
import math
import os
import resource
import socket
import time
import traceback
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from .._io import json_default, json_finite, staged_folder
from .._version import __version__
from ..errors import InputError

__all__ = ["run_log", "RESULT_FILE", "RESULT_FORMAT", "TIMING_COLUMNS", "read_result",
           "error_result", "one_line"]

#: The per-log record (row, key, warnings, stage times) in each log's folder.
RESULT_FILE = "result.json"
RESULT_FORMAT = "frictionnet-fleet-log"
#: Row columns that depend on where and when a task ran (not on its inputs).
TIMING_COLUMNS = ("wall_s", "cpu_s", "worker", "worker_peak_rss_MiB", "finished_at")
_MAX_OUTPUT_CHARS = 4000
#: The stages of the chain, in order (a failure names the one it happened in).
STAGES = ("read", "identify", "prepare", "compare", "evaluate", "export")


def one_line(text: Any) -> str:
    """``text`` on one line (whitespace runs collapsed), at most 500 characters."""
    s = " ".join(str(text).split())
    return s if len(s) <= 500 else s[:497] + "..."


class _Records(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.lines: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.lines.append(f"{record.levelname.lower()}: {one_line(record.getMessage())}")


class _Capture:
    """What a task's library code said: log warnings, Python warnings, printed text."""

    def __init__(self) -> None:
        self.handler = _Records()
        self.caught: list[warnings.WarningMessage] = []
        self.buf = io.StringIO()

    def warnings(self) -> list[str]:
        return self.handler.lines + [f"{w.category.__name__}: {one_line(w.message)}"
                                     for w in self.caught]

    def output(self) -> str:
        return self.buf.getvalue()[-_MAX_OUTPUT_CHARS:]


@contextlib.contextmanager
def _captured() -> Iterator[_Capture]:
    """The library's log warnings, Python warnings and printed output during a task, kept
    instead of shown (a worker's stderr would interleave them with every other log's).
    """
    cap = _Capture()
    ours = logging.getLogger("frictionnet")
    saved = (list(ours.handlers), ours.propagate, ours.level)
    quiet = [logging.getLogger(n) for n in ("lightning.pytorch", "lightning.fabric",
                                            "lightning")]
    saved_quiet = [lg.level for lg in quiet]
    ours.handlers = [cap.handler]
    ours.propagate = False
    ours.setLevel(logging.WARNING)
    for lg in quiet:
        lg.setLevel(logging.ERROR)
    try:
        with warnings.catch_warnings(record=True) as caught, \
                contextlib.redirect_stdout(cap.buf), contextlib.redirect_stderr(cap.buf):
            warnings.simplefilter("default")
            cap.caught = caught
            yield cap
    finally:
        ours.handlers, ours.propagate = saved[0], saved[1]
        ours.setLevel(saved[2])
        for lg, lv in zip(quiet, saved_quiet, strict=True):
            lg.setLevel(lv)


def _write_result(folder: Path, doc: dict[str, Any]) -> None:
    text = json.dumps(json_finite(doc), indent=2, default=json_default, allow_nan=False) + "\n"
    (folder / RESULT_FILE).write_text(text, encoding="utf-8")


def read_result(folder: str | os.PathLike[str]) -> dict[str, Any] | None:
    """A log folder's ``result.json`` (None when absent or unreadable). σ recorded as null
    (undetermined) come back as inf.
    """
    p = Path(folder) / RESULT_FILE
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(doc, dict) or doc.get("format") != RESULT_FORMAT \
            or not isinstance(doc.get("row"), dict):
        return None
    row = doc["row"]
    for k, v in row.items():
        if v is None and k.endswith("_std"):
            row[k] = math.inf
        elif v is None and k not in ("error", "stage", "selected_model", "selected_kind",
                                     "best_baseline", "friction_model", "identify_warning"):
            row[k] = math.nan
    return doc


def _base_row(job: dict[str, Any]) -> dict[str, Any]:
    return {"actuator": job["actuator"], "date": job["date"], "log": job["log"],
            "status": "ok", "stage": "", "error": "", "key": job["key"],
            "seed": job["seed"], "software_version": __version__}


def _timing(row: dict[str, Any], wall0: float, cpu0: float) -> None:
    row["wall_s"] = time.perf_counter() - wall0
    row["cpu_s"] = time.process_time() - cpu0
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    row["worker_peak_rss_MiB"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    row["finished_at"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


def error_result(job: dict[str, Any], status: str, stage: str, message: str
                 ) -> dict[str, Any]:
    """The row of a log that did not complete (``status`` error or failed)."""
    row = _base_row(job)
    row.update(status=status, stage=stage, error=one_line(message))
    return row


def run_log(job: dict[str, Any]) -> dict[str, Any]:
    """Run one log's chain; write its folder; return its table row.

    Parameters
    ----------
    job : dict
        ``actuator``, ``date``, ``log``, ``rig`` (or None), ``columns``, ``units``,
        ``out`` (the log's folder, absolute), ``key`` (`cache_key`), ``seed``
        (`content_seed`) and ``settings`` (`FleetSettings.task_dict`).

    Returns
    -------
    dict
        The row: identification estimates and σ (``NAME``, ``NAME_std``), validation fits,
        the selected model and its scores, CC/CCNN/oracle RMS and the CCNN/CC ratio, wall
        and CPU seconds; ``status`` ``ok``, ``error`` (bad input: ``error`` is the one-line
        message, ``stage`` where) or ``failed`` (an internal error).
    """
    wall0, cpu0 = time.perf_counter(), time.process_time()
    out = Path(job["out"])
    row = _base_row(job)
    state = {"stage": STAGES[0], "seconds": {}}
    doc: dict[str, Any] = {"format": RESULT_FORMAT, "format_version": 1, "key": job["key"],
                           "settings": job["settings"], "job": {k: job[k] for k in (
                               "actuator", "date", "log", "rig", "columns", "units")}}
    with _captured() as captured:
        try:
            with staged_folder(out, overwrite=True, option="fleet log folder") as st:
                files = _chain(job, Path(st.stage), out, state, row)
                _timing(row, wall0, cpu0)
                row["n_warnings"] = len(captured.warnings())
                doc.update(row=row, warnings=captured.warnings(), outputs=files,
                           stage_seconds=state["seconds"], output=captured.output())
                _write_result(Path(st.stage), doc)
            return row
        except InputError as exc:
            row = error_result(job, "error", state["stage"], str(exc))
        except MemoryError:
            row = error_result(job, "error", state["stage"], "out of memory")
        except Exception as exc:       # an internal failure: keep its type and traceback
            row = error_result(job, "failed", state["stage"], f"{type(exc).__name__}: {exc}")
            doc["traceback"] = traceback.format_exc()[-_MAX_OUTPUT_CHARS:]
    _timing(row, wall0, cpu0)
    row["n_warnings"] = len(captured.warnings())
    doc.update(row=row, warnings=captured.warnings(), outputs=[RESULT_FILE],
               stage_seconds=state["seconds"], output=captured.output())
    with staged_folder(out, overwrite=True, option="fleet log folder") as st:
        _write_result(Path(st.stage), doc)
    return row


@contextlib.contextmanager
def _stage(state: dict[str, Any], name: str) -> Iterator[None]:
    state["stage"] = name
    t0 = time.perf_counter()
    yield
    state["seconds"][name] = round(time.perf_counter() - t0, 3)


def _chain(job: dict[str, Any], stage: Path, final: Path, state: dict[str, Any],
           row: dict[str, Any]) -> list[str]:
    from ..data import EXTRA_COLUMNS, prepare, read_log
    from ..estimators import baseline_c_header, export_weights, load_estimator
    from ..evaluation import ExperimentSettings, evaluate
    from ..identification import IdentifySettings, identify
    from ..rig import load_rig, paper_rig
    from ..selection import compare_models
    from ._settings import FleetSettings

    s = FleetSettings.from_dict(job["settings"])
    seed = int(job["seed"])
    log = Path(job["log"])
    with _stage(state, "read"):
        data = read_log(log, columns=job["columns"], units=job["units"], extra=EXTRA_COLUMNS)
        start = load_rig(job["rig"]) if job["rig"] else paper_rig()
    with _stage(state, "identify"):
        res = identify(data, start=start, free=s.free, validate=s.validate, seed=seed,
                       delay_samples=start.delay_samples if job["rig"] else None,
                       settings=IdentifySettings(window_s=s.window_s, refine=s.refine))
        res.write(stage / "twin.toml", json_path=stage / "identify.json",
                  plot_path=stage / "identify.png" if s.validate else None, log=log,
                  start_rig=job["rig"])
        twin = res.to_rig()
    with _stage(state, "prepare"):
        patterns = prepare(data, stage / "patterns.csv", rig=twin,
                           rig_source=final / "twin.toml", plot_path=stage / "patterns.png")
    with _stage(state, "compare"):
        comp = compare_models(patterns, models=s.models, holdout_fraction=s.holdout_fraction,
                              inner_fraction=s.inner_fraction, seed=seed, restarts=s.restarts)
        wrote = comp.write(stage / "compare.json", plot=stage / "compare.png",
                           report=stage / "compare.md", selected=stage / "model")
    model_file = wrote["selected"]
    with _stage(state, "evaluate"):
        estimator = load_estimator(model_file)
        reference = None
        if s.trajectory != "paper":
            from ..trajectory import read_reference_csv

            reference = read_reference_csv(s.trajectory)
            reference.check_within(twin.cylinder, twin.valve)
        ev = evaluate(twin, estimator, ExperimentSettings(amplitude_m=s.amplitude_m, seed=seed,
                                                          reference=reference),
                      second=s.second, plots_dir=stage / "evaluation",
                      report_path=stage / "evaluation" / "report.md",
                      json_path=stage / "evaluation" / "metrics.json",
                      notes=(f"Weights: `{final / model_file.relative_to(stage)}` (selected "
                             f"by compare), twin `{final / 'twin.toml'}`",),
                      rig_source=str(final / "twin.toml"))
    with _stage(state, "export"):
        (stage / "export").mkdir()
        if model_file.suffix == ".npz":
            export_weights(estimator, "npz", stage / "export" / "weights.npz")
            export_weights(estimator, "c", stage / "export" / "friction.h")
        else:
            estimator.save(stage / "export" / "estimator.json")
            (stage / "export" / "friction.h").write_text(baseline_c_header(estimator),
                                                         encoding="utf-8")
    row.update(_identification_row(res, twin))
    row.update(_comparison_row(comp))
    row.update(_evaluation_row(ev))
    row["n_log_samples"] = int(len(data.frame))
    row["log_duration_s"] = float(data.frame["t"].iloc[-1] - data.frame["t"].iloc[0])
    row["n_patterns"] = int(patterns.metadata.get("n_patterns", len(patterns.frame)))
    return sorted([RESULT_FILE] + [str(p.relative_to(stage)) for p in stage.rglob("*")
                                   if p.is_file()])


def _identification_row(res: Any, twin: Any) -> dict[str, Any]:
    row: dict[str, Any] = {"friction_model": twin.friction.name}
    for name, e in res.estimates.items():
        row[name] = float(e["value"])
        row[f"{name}_std"] = float(e["std"])
    ol, cl = res.validation.get("open_loop", {}), res.validation.get("closed_loop", {})
    row["ol_velocity_fit_percent"] = float(ol.get("velocity_fit_percent", math.nan))
    row["ol_load_pressure_fit_percent"] = float(ol.get("load_pressure_fit_percent", math.nan))
    row["cl_tracking_error_fit_percent"] = float(cl.get("tracking_error_fit_percent",
                                                        math.nan))
    row["identify_warning"] = res.validation.get("warning", "") or ""
    return row


def _comparison_row(comp: Any) -> dict[str, Any]:
    sel = comp.selected_model
    row: dict[str, Any] = {
        "selected_model": sel.name, "selected_kind": sel.kind,
        "selected_inner_rms_N": float(sel.selection_rms_N),
        "selected_holdout_rms_N": float(sel.holdout.get("rms_friction_N", math.nan)),
        "selected_holdout_relative_error": float(sel.holdout.get("relative_error", math.nan)),
        "selected_holdout_r2": float(sel.holdout.get("r2", math.nan)),
        "selected_extrapolation_fraction": float(sel.holdout.get("extrapolation_fraction",
                                                                 math.nan)),
        "n_models": len(comp.models)}
    baselines = [m for m in comp.models if m.kind == "baseline"]
    if baselines:
        best = min(baselines, key=lambda m: m.holdout.get("rms_friction_N", math.inf))
        row["best_baseline"] = best.name
        row["best_baseline_holdout_rms_N"] = float(best.holdout.get("rms_friction_N",
                                                                    math.nan))
    else:
        row["best_baseline"], row["best_baseline_holdout_rms_N"] = "", math.nan
    return row


def _evaluation_row(ev: Any) -> dict[str, Any]:
    m = ev.primary.metrics
    row: dict[str, Any] = {}
    for kind in ("cc", "ccnn", "oracle"):
        row[f"{kind}_rms_error_m"] = float(m[kind]["rms_error_m"]) if kind in m else math.nan
        row[f"{kind}_max_error_m"] = float(m[kind]["max_error_m"]) if kind in m else math.nan
    row["ccnn_cc_ratio"] = row["ccnn_rms_error_m"] / row["cc_rms_error_m"]
    if ev.second is not None and {"cc", "ccnn"} <= set(ev.second.metrics):
        s = ev.second.metrics
        row["second_ccnn_cc_ratio"] = float(s["ccnn"]["rms_error_m"] / s["cc"]["rms_error_m"])
    else:
        row["second_ccnn_cc_ratio"] = math.nan
    return row
