"""The fleet's input: a manifest CSV or an ``ACTUATOR/DATE.csv`` folder → validated entries.

Manifest (CSV, header row, one log per row)::

    actuator,date,log,rig,column,unit
    press-01,2026-01-15,logs/p01-jan.csv,rigs/p01.toml,t=time;y=pos,t=ms;y=mm
    press-01,2026-03-15,logs/p01-mar.csv,rigs/p01.toml,,

``actuator``, ``date`` and ``log`` are required; ``rig`` (the starting rig file of
`frictionnet.identification.identify`), ``column`` and ``unit`` (``NAME=VALUE`` pairs
separated by ``;`` or spaces, as ``--column`` / ``--unit``) are optional columns and may be
empty in a row. Relative paths are relative to the manifest's folder.

Folder: ``FOLDER/ACTUATOR/DATE.csv`` (or ``.parquet``; a ``DATE.json`` sidecar beside it is
the log's metadata) and optionally ``FOLDER/ACTUATOR/rig.toml``, the starting rig of that
actuator.

Every row is checked before any log is processed — actuator name, date, log file readable,
rig file valid, mapping names and units, no actuator/date twice — and the first bad one is
refused (`InputError`) naming the manifest's line (or the file). The logs' contents are
checked by the per-log chain (a bad log is an error row, not a refusal).
"""

from __future__ import annotations

import csv
import datetime as dt
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .._io import check_input_file
from ..errors import InputError

__all__ = ["LogEntry", "read_manifest", "read_folder", "read_fleet_source", "parse_date",
           "date_folder", "MANIFEST_COLUMNS", "LOG_SUFFIXES"]

#: Manifest columns: required, then optional.
MANIFEST_COLUMNS = ("actuator", "date", "log", "rig", "column", "unit")
_REQUIRED = ("actuator", "date", "log")
#: Log file suffixes a fleet folder's ``ACTUATOR/DATE.<suffix>`` may have.
LOG_SUFFIXES = (".csv", ".parquet")
#: The starting rig file of an actuator in a fleet folder.
RIG_FILE = "rig.toml"
#: Actuator names: folder-safe, 1-64 characters.
_ACTUATOR = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")
_DATE = re.compile(r"(\d{4}-\d{2}-\d{2})(?:[T ](\d{2})[:-](\d{2})(?:[:-](\d{2}))?)?")
#: Largest manifest [bytes] (10 000 actuators × dozens of dates is a few MB).
MAX_MANIFEST_BYTES = 256 * 2**20


@dataclass(frozen=True)
class LogEntry:
    """One log of one actuator, checked.

    Attributes
    ----------
    actuator : str
        Actuator name (folder-safe).
    date : str
        ISO date ``YYYY-MM-DD`` or date-time ``YYYY-MM-DDTHH:MM:SS`` of the run.
    log : Path
        The log file (absolute).
    rig : Path or None
        The starting rig file (absolute), None for the paper's rig.
    columns, units : dict
        ``--column`` / ``--unit`` mapping for this log.
    where : str
        Where the entry came from (``manifest.csv: line 4``, or the log file).
    """

    actuator: str
    date: str
    log: Path
    rig: Path | None = None
    columns: Mapping[str, str] = field(default_factory=dict)
    units: Mapping[str, str] = field(default_factory=dict)
    where: str = ""

    @property
    def folder(self) -> Path:
        """Relative output folder of this log: ``ACTUATOR/DATE``."""
        return Path(self.actuator) / date_folder(self.date)

    def to_job(self) -> dict[str, Any]:
        """The picklable form a task receives."""
        return {"actuator": self.actuator, "date": self.date, "log": str(self.log),
                "rig": None if self.rig is None else str(self.rig),
                "columns": dict(self.columns), "units": dict(self.units)}


def parse_date(text: str) -> str:
    """``text`` as a normalised ISO date (``YYYY-MM-DD``) or date-time
    (``YYYY-MM-DDTHH:MM:SS``); ``-`` is accepted for ``:`` in the time (file names).

    Raises
    ------
    ValueError
        Not such a date, or not a real day/time.
    """
    m = _DATE.fullmatch(text.strip())
    if m is None:
        raise ValueError(f"expected a date YYYY-MM-DD (or YYYY-MM-DDTHH:MM[:SS]), got {text!r}")
    day = dt.date.fromisoformat(m[1])
    if m[2] is None:
        return day.isoformat()
    t = dt.time(int(m[2]), int(m[3]), int(m[4] or 0))
    return dt.datetime.combine(day, t).isoformat()


def date_folder(date: str) -> str:
    """Folder name of a normalised date: ``2026-01-15`` or ``2026-01-15T08-30-00``."""
    return date.replace(":", "-")


def _mapping(text: str, what: str) -> dict[str, str]:
    from ..data import CANONICAL_COLUMNS, unit_factor

    out: dict[str, str] = {}
    for item in re.split(r"[;\s]+", text.strip()):
        if not item:
            continue
        name, sep, value = item.partition("=")
        name, value = name.strip(), value.strip()
        if not sep or not name or not value:
            raise ValueError(f"{what} {item!r}: expected NAME=VALUE")
        if name not in CANONICAL_COLUMNS:
            raise ValueError(f"{what} {item!r}: unknown column name {name!r} (known: "
                             f"{', '.join(CANONICAL_COLUMNS)})")
        if what == "unit":
            try:
                unit_factor(name, value)
            except InputError as exc:
                raise ValueError(f"unit {item!r}: {exc}") from None
        out[name] = value
    return out


def _check_rig(path: Path) -> None:
    from ..rig import load_rig

    check_input_file(path)
    load_rig(path)           # InputError naming table.key and its line


def _default_rig(rig: str | os.PathLike[str] | None) -> tuple[Path | None, set[Path]]:
    """The ``--rig`` default of every log (checked: an error names ``--rig``) and the set of
    rig files checked so far.
    """
    default_rig = None if rig is None else Path(rig)
    rigs_checked: set[Path] = set()
    if default_rig is not None:
        try:
            _check_rig(default_rig)
        except InputError as exc:
            raise InputError(f"--rig {exc}") from None
        rigs_checked.add(default_rig)
    return default_rig, rigs_checked


def _entry(actuator: str, date: str, log: Path, rig: Path | None, columns: dict[str, str],
           units: dict[str, str], where: str, rigs_checked: set[Path]) -> LogEntry:
    if not _ACTUATOR.fullmatch(actuator):
        raise InputError(f"{where}: actuator {actuator!r}: expected 1-64 letters, digits, "
                         "'.', '_' or '-' (it names a folder), starting with a letter or digit")
    try:
        date = parse_date(date)
    except ValueError as exc:
        raise InputError(f"{where}: date: {exc}") from None
    try:
        check_input_file(log)
    except InputError as exc:
        raise InputError(f"{where}: log {exc}") from None
    if log.suffix.lower() not in LOG_SUFFIXES:
        raise InputError(f"{where}: log {log}: expected a .csv or .parquet log")
    if rig is not None and rig not in rigs_checked:
        try:
            _check_rig(rig)
        except InputError as exc:
            raise InputError(f"{where}: rig {exc}") from None
        rigs_checked.add(rig)
    return LogEntry(actuator=actuator, date=date, log=log.absolute(),
                    rig=None if rig is None else rig.absolute(), columns=columns, units=units,
                    where=where)


def _no_duplicates(entries: list[LogEntry]) -> None:
    seen: dict[tuple[str, str], str] = {}
    for e in entries:
        k = (e.actuator, e.date)
        if k in seen:
            raise InputError(f"{e.where}: actuator {e.actuator} date {e.date}: already given "
                             f"({seen[k]}); one log per actuator and date")
        seen[k] = e.where


def _resolve(base: Path, text: str) -> Path:
    p = Path(os.path.expanduser(text.strip()))
    return p if p.is_absolute() else base / p


def read_manifest(path: str | os.PathLike[str], *, rig: str | os.PathLike[str] | None = None,
                  columns: Mapping[str, str] | None = None,
                  units: Mapping[str, str] | None = None) -> list[LogEntry]:
    """Read and check a manifest CSV.

    Parameters
    ----------
    path : path-like
        The manifest (columns `MANIFEST_COLUMNS`; ``actuator``, ``date``, ``log`` required).
    rig : path-like, optional
        Starting rig file for rows without one (default: the paper's rig).
    columns, units : mapping, optional
        Mapping for every row; a row's own ``column`` / ``unit`` entries override it name
        by name.

    Returns
    -------
    list of LogEntry
        In file order.

    Raises
    ------
    InputError
        The first bad row, naming the manifest's line; a manifest without rows.
    """
    p = check_input_file(path)
    if p.stat().st_size > MAX_MANIFEST_BYTES:
        raise InputError(f"{p}: manifest larger than {MAX_MANIFEST_BYTES // 2**20} MiB")
    base = p.parent
    default_rig, rigs_checked = _default_rig(rig)
    entries: list[LogEntry] = []
    try:
        with open(p, newline="", encoding="utf-8-sig") as fh:
            reader = csv.reader(fh, skipinitialspace=True)
            try:
                header = [h.strip() for h in next(reader)]
            except StopIteration:
                raise InputError(f"{p}: empty manifest (expected a header row: "
                                 f"{','.join(MANIFEST_COLUMNS)})") from None
            unknown = [h for h in header if h not in MANIFEST_COLUMNS]
            if unknown:
                raise InputError(f"{p}: line 1: unknown column {unknown[0]!r} (known: "
                                 f"{', '.join(MANIFEST_COLUMNS)})")
            missing = [h for h in _REQUIRED if h not in header]
            if missing:
                raise InputError(f"{p}: line 1: missing column {missing[0]!r} (required: "
                                 f"{', '.join(_REQUIRED)})")
            if len(set(header)) != len(header):
                raise InputError(f"{p}: line 1: a column name appears twice")
            for row in reader:
                line = reader.line_num
                if not any(c.strip() for c in row):
                    continue
                where = f"{p}: line {line}"
                if len(row) != len(header):
                    raise InputError(f"{where}: {len(row)} fields, the header has "
                                     f"{len(header)}")
                rec = {h: v.strip() for h, v in zip(header, row, strict=True)}
                for h in _REQUIRED:
                    if not rec[h]:
                        raise InputError(f"{where}: empty {h}")
                try:
                    cols = {**dict(columns or {}), **_mapping(rec.get("column", ""), "column")}
                    unts = {**dict(units or {}), **_mapping(rec.get("unit", ""), "unit")}
                except ValueError as exc:
                    raise InputError(f"{where}: {exc}") from None
                row_rig = _resolve(base, rec["rig"]) if rec.get("rig") else default_rig
                entries.append(_entry(rec["actuator"], rec["date"], _resolve(base, rec["log"]),
                                      row_rig, cols, unts, where, rigs_checked))
    except UnicodeDecodeError:
        raise InputError(f"{p}: not a UTF-8 text file (expected a CSV manifest)") from None
    except csv.Error as exc:
        raise InputError(f"{p}: not a valid CSV manifest ({exc})") from None
    if not entries:
        raise InputError(f"{p}: no rows (expected one row per log: "
                         f"{','.join(MANIFEST_COLUMNS)})")
    _no_duplicates(entries)
    return entries


def read_folder(path: str | os.PathLike[str], *, rig: str | os.PathLike[str] | None = None,
                columns: Mapping[str, str] | None = None,
                units: Mapping[str, str] | None = None,
                exclude: str | os.PathLike[str] | None = None) -> list[LogEntry]:
    """Read and check a fleet folder ``FOLDER/ACTUATOR/DATE.csv`` (+ ``ACTUATOR/rig.toml``).

    Parameters
    ----------
    path : path-like
        The folder.
    rig : path-like, optional
        Starting rig for actuators without a ``rig.toml`` (default: the paper's rig).
    columns, units : mapping, optional
        Mapping for every log.
    exclude : path-like, optional
        A folder inside ``path`` to skip (the fleet's own output).

    Returns
    -------
    list of LogEntry
        Sorted by actuator and date.
    """
    root = Path(path)
    if not root.is_dir():
        raise InputError(f"{root}: not a folder (expected a manifest .csv or a folder of "
                         "ACTUATOR/DATE.csv logs)")
    skip = Path(exclude).resolve() if exclude is not None else None
    default_rig, rigs_checked = _default_rig(rig)
    cols, unts = dict(columns or {}), dict(units or {})
    entries: list[LogEntry] = []
    for sub in sorted(root.iterdir()):
        if not sub.is_dir() or sub.name.startswith(".") or (skip and sub.resolve() == skip):
            continue
        own_rig = sub / RIG_FILE
        actuator_rig = own_rig if own_rig.exists() else default_rig
        for f in sorted(sub.iterdir()):
            if f.name.startswith(".") or f.name == RIG_FILE or f.is_dir():
                continue
            if f.suffix.lower() not in LOG_SUFFIXES:
                continue     # a LOG.json sidecar, notes
            try:
                parse_date(f.stem)
            except ValueError as exc:
                raise InputError(f"{f}: expected ACTUATOR/DATE{f.suffix} with DATE "
                                 f"YYYY-MM-DD ({exc})") from None
            entries.append(_entry(sub.name, f.stem, f, actuator_rig, cols, unts, str(f),
                                  rigs_checked))
    if not entries:
        raise InputError(f"{root}: no logs found (expected ACTUATOR/DATE.csv, e.g. "
                         f"{root / 'press-01' / '2026-01-15.csv'})")
    _no_duplicates(entries)
    return entries


def read_fleet_source(path: str | os.PathLike[str], **kwargs: Any) -> list[LogEntry]:
    """A manifest file or a fleet folder (`read_manifest`, `read_folder`)."""
    p = Path(path)
    if p.is_dir():
        return read_folder(p, **kwargs)
    kwargs.pop("exclude", None)
    return read_manifest(p, **kwargs)
