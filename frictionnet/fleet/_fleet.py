"""`run_fleet`: every log of every actuator through the per-log chain on Dask, then the table,
the drift analysis and the report.

Output folder::

    OUT/fleet.parquet    one row per log (`frictionnet.fleet._table`)
    OUT/drift.json       trends, drift flags, fleet outliers (`analyse_drift`)
    OUT/report.md        the report, with OUT/figures/*.png
    OUT/logs/ACTUATOR/DATE/   what the single commands write, and result.json

Logs whose key (`cache_key`: inputs, settings, software version) equals their folder's are
not recomputed (``force`` recomputes them); a log that fails is an error row and the others
complete; an interruption keeps every finished log (the table, drift and report are written
with them) and the next run picks up the rest.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from .._io import (
    FolderLock,
    atomic_paths,
    check_output_dir,
    clean_stale,
    json_default,
    json_finite,
    staged_folder,
)
from .._version import __version__
from ..errors import InputError
from ._cache import cache_key, content_seed
from ._drift import DriftSettings, analyse_drift
from ._manifest import LogEntry, read_fleet_source
from ._report import draw_figure, figure_jobs, report_markdown, write_figures
from ._settings import FleetSettings
from ._table import TABLE_FILE, merge_rows, read_table, write_table
from ._task import TIMING_COLUMNS, error_result, read_result, run_log

__all__ = ["run_fleet", "FleetResult", "DRIFT_FILE", "REPORT_FILE", "LOGS_FOLDER",
           "FIGURES_FOLDER", "compare_rows"]

DRIFT_FILE = "drift.json"
REPORT_FILE = "report.md"
LOGS_FOLDER = "logs"
FIGURES_FOLDER = "figures"
_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class FleetResult:
    """What `run_fleet` did.

    Attributes
    ----------
    out : Path
        The output folder.
    table : DataFrame
        ``fleet.parquet`` as written (every row, earlier runs' included).
    drift : dict
        ``drift.json`` (`analyse_drift`).
    rows : list of dict
        This run's rows (computed and reused), in manifest order.
    computed, reused : int
        Logs computed in this run, and unchanged ones taken from their folders.
    interrupted : bool
        The run was interrupted (Ctrl-C): ``rows`` holds the logs that finished.
    wall_s : float
        Wall time of the run [s].
    engine : str
        What ran the tasks.
    """

    out: Path
    table: pd.DataFrame
    drift: dict[str, Any]
    rows: list[dict[str, Any]] = field(default_factory=list)
    computed: int = 0
    reused: int = 0
    interrupted: bool = False
    wall_s: float = 0.0
    engine: str = ""

    @property
    def failed(self) -> list[dict[str, Any]]:
        """The rows of this run whose status is not ``ok``."""
        return [r for r in self.rows if r["status"] != "ok"]


def _check_out(out: Path, source: Path) -> None:
    if out.is_dir() and any(out.iterdir()) and not (out / TABLE_FILE).exists() \
            and not (out / LOGS_FOLDER).is_dir():
        raise InputError(f"{out}: --out: folder exists, is not empty and holds no "
                         f"{TABLE_FILE} (not a fleet output folder); choose another")
    if source.is_dir():
        src, dst = source.resolve(), out.resolve()
        if src == dst:
            raise InputError(f"{out}: --out: is the fleet folder itself; choose another")
        if dst.is_relative_to(src) and dst.parent != src:
            raise InputError(f"{out}: --out: inside an actuator folder of {source}; "
                             "choose another")


def _table_key(table: pd.DataFrame, drift: DriftSettings) -> str:
    h = hashlib.sha256()
    h.update(json.dumps([__version__, list(map(str, table.columns)),
                         drift.to_dict(sorted(drift.thresholds))],
                        sort_keys=True, default=str).encode())
    if len(table):
        h.update(pd.util.hash_pandas_object(table, index=False).to_numpy().tobytes())
    return h.hexdigest()


def _reuse(folder: Path, key: str, entry: LogEntry) -> dict[str, Any] | None:
    doc = read_result(folder)
    if doc is None or doc.get("key") != key:
        return None
    row = doc["row"]
    if row.get("status") not in ("ok", "error"):
        return None           # an internal failure is tried again
    row["log"] = str(entry.log)
    return row


def _outcome_row(job: dict[str, Any], error: BaseException) -> dict[str, Any]:
    name = type(error).__name__
    if name == "KilledWorker":
        msg = ("the worker running this log died twice (killed, or out of memory: see the "
               "workers' memory limit); not retried again")
    elif name == "CancelledError":
        msg = "cancelled (the cluster shut down or lost this task)"
    else:
        msg = f"{name}: {error}"
    return error_result(job, "failed", "", msg)


def run_fleet(source: str | os.PathLike[str], out: str | os.PathLike[str], *,
              settings: FleetSettings | None = None, drift: DriftSettings | None = None,
              rig: str | os.PathLike[str] | None = None,
              columns: Mapping[str, str] | None = None, units: Mapping[str, str] | None = None,
              scheduler: str | None = None, workers: int | None = None, force: bool = False,
              on_result: Callable[[dict[str, Any], int, int], None] | None = None,
              engine: Any = None) -> FleetResult:
    """Every log of a fleet to a twin, a compensator and a trend.

    Parameters
    ----------
    source : path-like
        A manifest CSV or a fleet folder ``ACTUATOR/DATE.csv`` (`frictionnet.fleet` docs).
    out : path-like
        The output folder (new, empty, or an earlier run's: rows are added or replaced).
    settings : FleetSettings, optional
        The per-log chain's options.
    drift : DriftSettings, optional
        Drift and outlier rules.
    rig : path-like, optional
        Starting rig file for logs without their own (default: the paper's rig).
    columns, units : mapping, optional
        Column/unit mapping for every log (a manifest row's own entries override it).
    scheduler : str, optional
        None (an embedded LocalCluster), ``"synchronous"`` or a scheduler address
        (`frictionnet._dask.Engine`).
    workers : int, optional
        Worker processes of the embedded cluster (default: the cores).
    force : bool
        Recompute every log, changed or not.
    on_result : callable, optional
        Called with (row, logs finished, logs to compute) as each log finishes.
    engine : Engine, optional
        An open engine to use instead of starting one (``scheduler``, ``workers`` unused).

    Returns
    -------
    FleetResult
        With ``interrupted`` set if a `KeyboardInterrupt` stopped the run (the finished
        logs are kept and written).

    Raises
    ------
    InputError
        A bad manifest row (naming its line), an output folder that cannot be used, a
        scheduler that cannot be reached — before any log is processed.
    """
    from .._dask import Engine

    t0 = time.perf_counter()
    settings = settings or FleetSettings()
    drift = drift or DriftSettings()
    src = Path(source)
    if not src.exists():
        raise InputError(f"{src}: not found (expected a manifest .csv or a fleet folder)")
    out_dir = check_output_dir(out, option="--out", inputs=(src,))
    _check_out(out_dir, src)
    own = engine is None
    eng = Engine(scheduler, workers) if own else engine    # options checked, nothing started
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    lock = FolderLock(out_dir, "--out")
    try:
        entries = read_fleet_source(src, rig=rig, columns=columns, units=units,
                                    exclude=out_dir)
        if settings.trajectory != "paper" and not Path(settings.trajectory).is_file():
            raise InputError(f"{settings.trajectory}: --trajectory: file not found")
        old = read_table(out_dir / TABLE_FILE)
        task = settings.task_dict()
        rows: list[dict[str, Any] | None] = [None] * len(entries)
        todo: list[tuple[int, dict[str, Any]]] = []
        for i, e in enumerate(entries):
            job = e.to_job()
            key, digest = cache_key(job, task)
            folder = out_dir / LOGS_FOLDER / e.folder
            job.update(out=str(folder.absolute()), key=key, seed=content_seed(digest),
                       settings=task)
            reused = None if force else _reuse(folder, key, e)
            if reused is not None:
                rows[i] = reused
            else:
                todo.append((i, job))
        n_reused = len(entries) - len(todo)
        _log.info("fleet: %d logs of %d actuators; %d to compute, %d unchanged", len(entries),
                  len({e.actuator for e in entries}), len(todo), n_reused)
        interrupted = False
        described = "nothing to compute"
        done = 0
        opened = False       # this call started the engine and has not closed it yet
        try:
            if todo:
                try:
                    if own:
                        eng.__enter__()
                        opened = True
                    eng.check_visible(out_dir.parent, option="--out")
                    described = eng.describe()
                    _log.info("fleet: running on %s", described)
                    jobs = [j for _, j in todo]
                    keys = [f"fleet-{j['actuator']}-{j['date']}-{j['key'][:8]}" for j in jobs]
                    for outcome in eng.run(run_log, jobs, keys=keys):
                        i, job = todo[outcome.index]
                        row = outcome.value if outcome.error is None \
                            else _outcome_row(job, outcome.error)
                        rows[i] = row
                        done += 1
                        if on_result is not None:
                            on_result(row, done, len(todo))
                except KeyboardInterrupt:
                    interrupted = True
                finally:
                    if interrupted or any(r is None or r["status"] == "failed"
                                          for r in (rows[i] for i, _ in todo)):
                        # stop every worker before cleaning the folders of their tasks
                        interrupted = _close(eng, own and opened) or interrupted
                        opened = False
                        for i, job in todo:
                            if rows[i] is None or rows[i]["status"] == "failed":
                                clean_stale(Path(job["out"]))
            finished = [r for r in rows if r is not None]
            table = merge_rows(old, finished)
            doc = analyse_drift(table, drift) if len(table) else {}
            key = _table_key(table, drift)
            if len(table):
                doc["table_key"] = key
            if len(table) and (key != _previous_key(out_dir)
                               or not (out_dir / REPORT_FILE).exists()):
                # the figures on the engine's workers while it is up, else in this process
                draw = eng if (opened or not own) and not interrupted else None
                _write_outputs(out_dir, table, doc, run={
                    "engine": described, "computed": done, "reused": n_reused,
                    "wall_s": time.perf_counter() - t0, "source": str(src)}, engine=draw)
        finally:
            interrupted = _close(eng, own and opened) or interrupted
        return FleetResult(out=out_dir, table=table, drift=doc, rows=finished,
                           computed=done, reused=n_reused, interrupted=interrupted,
                           wall_s=time.perf_counter() - t0, engine=described)
    finally:
        lock.release()


def _close(engine: Any, close: bool) -> bool:
    """Close ``engine`` if ``close``; True if a Ctrl-C arrived meanwhile."""
    if not close:
        return False
    try:
        engine.close()
    except KeyboardInterrupt:
        return True
    return False


def _previous_key(out: Path) -> str | None:
    try:
        with open(out / DRIFT_FILE, encoding="utf-8") as fh:
            return json.load(fh).get("table_key")
    except (OSError, ValueError, AttributeError):
        return None


def _write_outputs(out: Path, table: pd.DataFrame, drift: dict[str, Any],
                   run: dict[str, Any], engine: Any = None) -> None:
    """The figures (a staged folder; drawn by ``engine``'s workers if given), then table,
    drift and report together (all or none).
    """
    with staged_folder(out / FIGURES_FOLDER, overwrite=True, option="--out") as st:
        if engine is None:
            figs = write_figures(drift, table, Path(st.stage), link=FIGURES_FOLDER)
        else:
            jobs, figs = figure_jobs(drift, table, Path(st.stage), link=FIGURES_FOLDER)
            for outcome in engine.run(draw_figure, jobs,
                                      keys=[f"fleet-figure-{Path(j['path']).stem}-"
                                            f"{drift['table_key'][:8]}" for j in jobs]):
                if outcome.error is not None:
                    raise outcome.error
    text = report_markdown(table, drift, figs, run=run)
    with atomic_paths(out / TABLE_FILE, out / DRIFT_FILE, out / REPORT_FILE) as (t, d, r):
        write_table(table, t)
        d.write_text(json.dumps(json_finite(drift), indent=2, default=json_default,
                                allow_nan=False) + "\n", encoding="utf-8")
        r.write_text(text, encoding="utf-8")


def compare_rows(a: pd.DataFrame, b: pd.DataFrame) -> list[str]:
    """Differences between two fleet tables, leaving out where/when a task ran
    (`TIMING_COLUMNS`): one line per difference, empty when the rows are the same.
    """
    cols = [c for c in a.columns if c not in TIMING_COLUMNS]
    diffs = []
    if sorted(cols) != sorted(c for c in b.columns if c not in TIMING_COLUMNS):
        return ["the tables have different columns"]
    if len(a) != len(b):
        return [f"{len(a)} rows against {len(b)}"]
    a = a.sort_values(["actuator", "date"]).reset_index(drop=True)
    b = b.sort_values(["actuator", "date"]).reset_index(drop=True)
    for c in cols:
        x, y = a[c], b[c]
        same = (x == y) | (x.isna() & y.isna())
        for i in (~same).to_numpy().nonzero()[0]:
            diffs.append(f"{a.loc[i, 'actuator']} {a.loc[i, 'date']} {c}: {x[i]!r} != "
                         f"{y[i]!r}")
    return diffs
