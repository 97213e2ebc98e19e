"""Private: read and validate a log (CSV) into canonical SI columns."""

from __future__ import annotations

import io
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .._io import read_json, sidecar_json
from ..errors import InputError
from ._units import DIMENSIONS, to_si_factor

__all__ = ["LogData", "read_log", "CANONICAL_COLUMNS"]

CANONICAL_COLUMNS = tuple(DIMENSIONS)
_TRUTH = ("true_friction", "true_v")
_DEFAULT_SAMPLING_TOLERANCE = 0.01
_LOG_FORMAT = "frictionnet-log"


@dataclass(frozen=True)
class LogData:
    """A validated log in SI units.

    Attributes
    ----------
    path : Path
        The file read.
    frame : pandas.DataFrame
        Canonical columns in SI: ``t`` [s], ``y`` [m], either ``pa``, ``pb`` [Pa] or
        ``force`` [N], and ``true_friction`` [N], ``true_v`` [m/s] when the log has them.
    sample_period_s : float
        Sampling period [s] (median step; the exact step after resampling).
    metadata : dict
        The ``LOG.json`` sidecar, or ``{}`` when there is none.
    info : dict
        How the log was read: column mapping, units, dropped rows, resampling.
    """

    path: Path
    frame: pd.DataFrame
    sample_period_s: float
    metadata: dict[str, Any] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def input_kind(self) -> str:
        """``"pressures"`` (y, pa, pb) or ``"force"`` (y, force)."""
        return "pressures" if "pa" in self.frame.columns else "force"


def _header(path: Path) -> list[str]:
    try:
        with open(path, encoding="utf-8-sig", newline="") as fh:
            first = fh.readline()
    except FileNotFoundError:
        raise InputError(f"{path}: file not found") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a directory, expected a CSV log") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: line 1: not a UTF-8 text header") from None
    names = [c.strip() for c in first.rstrip("\r\n").split(",")]
    if not first.strip():
        raise InputError(f"{path}: empty file (expected a CSV header and data rows)")
    return names


def _resolve_columns(path: Path, header: list[str], columns: Mapping[str, str]
                     ) -> dict[str, str]:
    """Canonical name -> source column, for the columns that will be read."""
    for name in columns:
        if name not in CANONICAL_COLUMNS:
            raise InputError(f"{path}: --column: unknown column name {name!r} "
                             f"(known: {', '.join(CANONICAL_COLUMNS)})")
    src = {name: columns.get(name, name) for name in CANONICAL_COLUMNS}
    present = set(header)
    for name in dict.fromkeys(src.values()):
        where = [i + 1 for i, h in enumerate(header) if h == name]
        if len(where) > 1:
            raise InputError(f"{path}: line 1: duplicate column name {name!r} (columns "
                             f"{where[0]} and {where[1]}); rename one so the reader knows "
                             "which to use")

    def need(name: str, why: str) -> None:
        if src[name] not in present:
            mapped = f" (mapped from {name!r})" if src[name] != name else ""
            raise InputError(f"{path}: missing column {src[name]!r}{mapped}, needed for {why}; "
                             f"columns in the file: {', '.join(header)}")

    need("t", "time")
    need("y", "position")
    if "force" in columns or (src["force"] in present
                              and not (src["pa"] in present and src["pb"] in present)):
        need("force", "the (y, force) input")
        kind = ("force",)
    else:
        need("pa", "the (y, pa, pb) input (or map a force column)")
        need("pb", "the (y, pa, pb) input (or map a force column)")
        kind = ("pa", "pb")
    used = {"t": src["t"], "y": src["y"]}
    used.update({k: src[k] for k in kind})
    for k in _TRUTH:
        if src[k] in present:
            used[k] = src[k]
        elif k in columns:
            need(k, "the truth comparison")
    seen: dict[str, str] = {}
    for name, col in used.items():
        if col in seen:
            raise InputError(f"{path}: --column: source column {col!r} is mapped to both "
                             f"{seen[col]!r} and {name!r}; each canonical column needs its own "
                             "source column")
        seen[col] = name
    return used


def _check_field_counts(path: Path, data: bytes, n_lines: int, thorough: bool) -> None:
    """Refuse data lines with more fields than the header (pandas ignores them with usecols).

    ``data`` is the file's content and ``n_lines`` its number of lines (header + rows). Lines
    with fewer fields show up as empty cells and are reported by the NaN check. The per-line
    scan runs only when the total comma count is off (or ``thorough``: with --drop-invalid a
    short row could hide a long one in the total); files with quoted fields are then left to
    pandas (a quoted comma is not a separator).
    """
    end = data.find(b"\n")
    header_commas = data[:end if end >= 0 else len(data)].count(b",")
    a = np.frombuffer(data, dtype=np.uint8)
    commas = a == 44  # a vectorised compare counts ~3× faster than bytes.count
    if not thorough and int(np.count_nonzero(commas)) == header_commas * n_lines:
        return
    if b'"' in data:
        return
    newlines = np.flatnonzero(a == 10)
    ends = np.append(newlines, a.size)
    commas_before = np.searchsorted(np.flatnonzero(commas), ends)
    per_line = np.diff(commas_before, prepend=0)
    bad = np.flatnonzero(per_line > per_line[0])
    if bad.size:
        k = int(bad[0])
        raise InputError(f"{path}: line {k + 1}: {int(per_line[k]) + 1} fields, the header "
                         f"(line 1) has {int(per_line[0]) + 1}")


def _find_non_numeric(path: Path, used: dict[str, str]) -> InputError:
    """Slow path after a failed float parse: locate the first non-numeric cell."""
    raw = pd.read_csv(path, usecols=list(used.values()), dtype=str, engine="c",
                      skip_blank_lines=False, keep_default_na=False, encoding="utf-8-sig")
    best: tuple[int, str, str, str] | None = None
    for name, col in used.items():
        s = raw[col].str.strip()
        num = pd.to_numeric(s, errors="coerce")
        nan_words = s.str.lower().isin({"", "nan", "na", "n/a", "null", "none", "-nan",
                                        "inf", "-inf", "+inf", "infinity", "-infinity"})
        bad = np.flatnonzero(num.isna().to_numpy() & ~nan_words.to_numpy())
        if bad.size and (best is None or bad[0] < best[0]):
            best = (int(bad[0]), name, col, str(raw[col].iloc[bad[0]]))
    if best is None:
        return InputError(f"{path}: could not parse the numeric columns "
                          f"{', '.join(used.values())}")
    i, name, col, val = best
    label = f"column {col!r}" + (f" ({name})" if col != name else "")
    return InputError(f"{path}: line {i + 2}: {label}: non-numeric value {val!r}")


def _label(name: str, col: str) -> str:
    return f"column {col!r}" + (f" ({name})" if col != name else "")


def read_log(path: str | os.PathLike[str], *, columns: Mapping[str, str] | None = None,
             units: Mapping[str, str] | None = None, drop_invalid: bool = False,
             resample: bool = False,
             sampling_tolerance: float = _DEFAULT_SAMPLING_TOLERANCE) -> LogData:
    """Read a CSV log, map its columns to canonical names, convert to SI and validate it.

    Parameters
    ----------
    path : path-like
        The CSV file (header row, one row per sample). A ``LOG.json`` sidecar beside it
        (SPEC §8) is read when present: its ``columns`` units are the default units.
    columns : mapping, optional
        Canonical name -> source column, e.g. ``{"t": "t_s", "y": "qm_m",
        "force": "force_N"}``. Canonical names: ``t, y, pa, pb, force, true_friction,
        true_v``; unmapped ones are looked up under their own name. Mapping ``force`` selects
        the (y, force) input; otherwise (y, pa, pb) is used when present.
    units : mapping, optional
        Canonical name -> unit of the source column (``m, mm, um; Pa, kPa, bar, MPa, psi;
        N, kN; s, ms; m/s, mm/s``). Default: the sidecar's units, else SI.
    drop_invalid : bool
        Drop rows with NaN/inf in a used column (counted in ``info``) instead of failing.
    resample : bool
        Interpolate onto a uniform grid (cubic spline, the median step) instead of failing
        when the sampling is irregular.
    sampling_tolerance : float
        Largest allowed relative deviation of a time step from the median step.

    Returns
    -------
    LogData

    Raises
    ------
    InputError
        One line naming the file and the line (1-based file line; the header is line 1)
        or the column.
    """
    p = Path(path)
    columns = dict(columns or {})
    units = dict(units or {})
    header = _header(p)
    side = sidecar_json(p)
    metadata: dict[str, Any] = {}
    if side.is_file() and side != p:
        try:
            loaded = read_json(side)
        except UnicodeDecodeError:
            raise InputError(f"{side}: not a UTF-8 JSON file (the log's metadata sidecar)"
                             ) from None
        except OSError as exc:
            raise InputError(f"{side}: cannot read the log's metadata sidecar "
                             f"({exc.strerror})") from None
        if isinstance(loaded, dict) and loaded.get("format", _LOG_FORMAT) == _LOG_FORMAT:
            metadata = loaded
    meta_units = metadata.get("columns", {}) if isinstance(metadata.get("columns"), dict) else {}
    used = _resolve_columns(p, header, columns)
    for name in units:
        if name not in CANONICAL_COLUMNS:
            raise InputError(f"{p}: --unit: unknown column name {name!r} "
                             f"(known: {', '.join(CANONICAL_COLUMNS)})")
        if name not in used:
            raise InputError(f"{p}: --unit {name}={units[name]}: column {name!r} is not read "
                             f"from this log (read: {', '.join(used)})")
    factors: dict[str, float] = {}
    unit_used: dict[str, str] = {}
    for name, col in used.items():
        if name in units:
            unit, origin = units[name], "option"
        elif col in meta_units and isinstance(meta_units[col], str):
            unit, origin = meta_units[col], str(side)
        else:
            unit, origin = None, "SI"
        if unit is None:
            factors[name] = 1.0
            unit_used[name] = {"time": "s", "length": "m", "pressure": "Pa", "force": "N",
                               "velocity": "m/s"}[DIMENSIONS[name]]
            continue
        try:
            factors[name] = to_si_factor(name, unit)
        except KeyError as exc:
            where = f"{side}: " if origin != "option" else f"{p}: --unit: "
            raise InputError(f"{where}{exc.args[0]}") from None
        unit_used[name] = unit

    data = p.read_bytes()  # read once: parsed from memory, then checked for long rows
    try:
        df = pd.read_csv(io.BytesIO(data), usecols=list(used.values()),
                         dtype=dict.fromkeys(used.values(), np.float64), engine="c",
                         skip_blank_lines=False, encoding="utf-8-sig")
    except pd.errors.EmptyDataError:
        raise InputError(f"{p}: empty file (expected a CSV header and data rows)") from None
    except pd.errors.ParserError as exc:
        msg = str(exc).strip().splitlines()[-1].replace("Error tokenizing data. C error: ", "")
        raise InputError(f"{p}: {msg}") from None
    except (ValueError, TypeError):
        raise _find_non_numeric(p, used) from None
    if len(df) == 0:
        raise InputError(f"{p}: header only, no data rows")
    _check_field_counts(p, data, len(df) + 1, thorough=drop_invalid)
    del data

    arrays = {name: df[col].to_numpy(dtype=np.float64) for name, col in used.items()}
    # blank lines at the end of the file (an editor's or spreadsheet's) are not data rows
    empty = np.ones(len(df), dtype=bool)
    for v in arrays.values():
        empty &= np.isnan(v)
    n_rows = len(df) - (int(np.argmin(empty[::-1])) if not empty.all() else len(df))
    if n_rows == 0:
        raise InputError(f"{p}: header only, no data rows")
    if n_rows < len(df):
        arrays = {k: v[:n_rows] for k, v in arrays.items()}
        df = df.iloc[:n_rows]
        empty = empty[:n_rows]
    line = None  # file line of each kept row, only built when rows are dropped
    finite = np.ones(len(df), dtype=bool)
    for name in used:
        finite &= np.isfinite(arrays[name])
    n_invalid = int(len(df) - np.count_nonzero(finite))
    if n_invalid:
        if not drop_invalid:
            i = int(np.argmin(finite))
            if empty[i]:
                raise InputError(f"{p}: line {i + 2}: empty row (expected numbers in "
                                 f"{', '.join(used.values())}; use drop_invalid / "
                                 "--drop-invalid to drop such rows)")
            name = next(n for n in used if not math.isfinite(arrays[n][i]))
            raise InputError(f"{p}: line {i + 2}: {_label(name, used[name])}: "
                             f"{float(arrays[name][i])!r} is not a finite number "
                             "(use drop_invalid / --drop-invalid to drop such rows)")
        keep = np.flatnonzero(finite)
        line = keep + 2
        arrays = {k: v[keep] for k, v in arrays.items()}
        if keep.size == 0:
            raise InputError(f"{p}: all {len(df)} data rows have NaN/inf values")

    for name, f in factors.items():
        if f != 1.0:
            arrays[name] = arrays[name] * f
    t = arrays["t"]
    if t.size < 2:
        raise InputError(f"{p}: only {t.size} valid data row; need a time series")
    dt = np.diff(t)
    if not np.all(dt > 0):
        k = int(np.argmax(~(dt > 0))) + 1
        ln = int(line[k]) if line is not None else k + 2
        prev = int(line[k - 1]) if line is not None else k + 1
        what = "duplicate time stamp" if dt[k - 1] == 0 else "time goes backwards"
        raise InputError(f"{p}: line {ln}: {_label('t', used['t'])}: {what} "
                         f"({float(t[k])!r} s after {float(t[k - 1])!r} s on line {prev}); "
                         "time must strictly increase")
    period = float(np.median(dt))
    dev = np.abs(dt - period) > sampling_tolerance * period
    resampled = None
    if np.any(dev):
        k = int(np.argmax(dev)) + 1
        if not resample:
            ln = int(line[k]) if line is not None else k + 2
            raise InputError(f"{p}: line {ln}: {_label('t', used['t'])}: irregular sampling "
                             f"(step {dt[k - 1]:.6g} s, median {period:.6g} s, tolerance "
                             f"{sampling_tolerance:.3g} relative); use resample / --resample")
        from scipy.interpolate import make_interp_spline

        n_new = int(math.floor((t[-1] - t[0]) / period + 1e-9)) + 1
        grid = t[0] + period * np.arange(n_new)
        names = list(arrays)
        stack = np.column_stack([arrays[k] for k in names])
        spline = make_interp_spline(t, stack, k=3 if t.size > 3 else 1)
        values = spline(grid)
        arrays = {k: values[:, j] for j, k in enumerate(names)}
        arrays["t"] = grid
        resampled = {"method": "cubic spline (scipy.interpolate.make_interp_spline)",
                     "rows_before": int(t.size), "rows_after": int(n_new),
                     "period_s": period}
    frame = pd.DataFrame(arrays, copy=False)
    info = {"source": str(p), "sidecar": str(side) if metadata else None,
            "columns": used, "units": unit_used, "rows_read": int(len(df)),
            "rows_dropped_invalid": n_invalid, "resampled": resampled,
            "sampling_tolerance": sampling_tolerance}
    return LogData(path=p, frame=frame, sample_period_s=period, metadata=metadata, info=info)
