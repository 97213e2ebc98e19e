"""Private: read and validate a log (CSV) into canonical SI columns."""

from __future__ import annotations

import csv
import math
import mmap
import os
import stat
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .._io import LOG_FORMAT, read_json, sidecar_json
from ..bounds import check_bounds
from ..errors import InputError
from ._units import DIMENSIONS, QUANTITIES, to_si_factor

__all__ = ["LogData", "read_log", "CANONICAL_COLUMNS", "TRUTH_COLUMNS", "COMMAND_COLUMNS"]

CANONICAL_COLUMNS = tuple(DIMENSIONS)
#: Truth columns a simulated log carries that the patterns keep beside the measurements.
TRUTH_COLUMNS = ("true_friction", "true_v")
#: The valve command (uc, or u), the reference yd and the fault flag, read when the log has
#: them (identification uses them, the patterns do not).
COMMAND_COLUMNS = ("uc", "u", "yd", "fault")
_DEFAULT_SAMPLING_TOLERANCE = 0.01
_MAP_MIN_BYTES = 1 << 20  # CSV logs from this size on are memory-mapped, not copied


@dataclass(frozen=True)
class LogData:
    """A validated log in SI units.

    Attributes
    ----------
    path : Path or None
        The file read (None for a log given in memory).
    frame : pandas.DataFrame
        Canonical columns in SI: ``t`` [s], ``y`` [m], either ``pa``, ``pb`` [Pa] or
        ``force`` [N], a measured velocity ``v`` [m/s] when mapped, and ``true_friction``
        [N], ``true_v`` [m/s], the valve command ``uc`` / ``u`` [V], the reference ``yd``
        [m] and the ``fault`` flag when the log has them.
    sample_period_s : float
        Sampling period [s] (median step; the exact step after resampling).
    metadata : dict
        The ``LOG.json`` sidecar, or ``{}`` when there is none.
    info : dict
        How the log was read: column mapping, units, dropped rows, resampling.
    """

    path: Path | None
    frame: pd.DataFrame
    sample_period_s: float
    metadata: dict[str, Any] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def source(self) -> str:
        """How errors name this log: its path, or ``info["source"]`` for an in-memory log."""
        return str(self.path) if self.path is not None else str(self.info.get("source", "log"))

    @property
    def input_kind(self) -> str:
        """``"pressures"`` (y, pa, pb) or ``"force"`` (y, force)."""
        return "pressures" if "pa" in self.frame.columns else "force"


def _resolve_columns(path: str, header: list[str], columns: Mapping[str, str]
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
    if "v" in columns:
        need("v", "the measured velocity (--column v=...)")
        used["v"] = src["v"]
    for k in (*TRUTH_COLUMNS, *COMMAND_COLUMNS):
        if src[k] in present:
            used[k] = src[k]
        elif k in columns:
            need(k, "the truth comparison" if k in TRUTH_COLUMNS else "identification")
    seen: dict[str, str] = {}
    for name, col in used.items():
        if col in seen:
            raise InputError(f"{path}: --column: source column {col!r} is mapped to both "
                             f"{seen[col]!r} and {name!r}; each canonical column needs its own "
                             "source column")
        seen[col] = name
    return used


def _label(name: str, col: str) -> str:
    return f"column {col!r}" + (f" ({name})" if col != name else "")




_DELIMITERS = ((";", "semicolon"), ("\t", "tab"), ("|", "vertical bar"))
_SI_UNIT = {"time": "s", "length": "m", "pressure": "Pa", "force": "N", "velocity": "m/s",
            "voltage": "V", "flag": "1"}


def _unquote(name: str) -> str:
    name = name.strip()
    if len(name) >= 2 and name[0] == name[-1] == '"':
        name = name[1:-1].replace('""', '"').strip()
    return name


def _csv_header(label: str, data: bytes | mmap.mmap) -> tuple[list[str], int]:
    """Column names of the header line and the offset of the first data line.

    Accepted: comma-delimited, names optionally double-quoted, whitespace around them, a
    UTF-8 byte-order mark, LF or CR LF. Refused with a hint: another delimiter.
    """
    if not len(data) or (data[:4096].isspace() and bytes(data).isspace()):
        raise InputError(f"{label}: empty file (expected a CSV header and data rows)")
    end = data.find(b"\n")
    start = len(data) if end < 0 else end + 1
    raw = data[:start]
    try:
        text = raw.decode("utf-8-sig").rstrip("\r\n")
    except UnicodeDecodeError:
        raise InputError(f"{label}: line 1: not a UTF-8 text header (expected a CSV log)"
                         ) from None
    if any(ord(c) < 32 and c not in "\t\r" for c in text):
        raise InputError(f"{label}: line 1: not a UTF-8 text header (control characters; "
                         "expected a CSV log)")
    if "," not in text:
        for delim, word in _DELIMITERS:
            if delim in text:
                raise InputError(
                    f"{label}: line 1: the header is {word}-delimited ({delim!r}); this reader "
                    "needs comma-delimited CSV with '.' as the decimal mark (convert it, e.g. "
                    f"pandas.read_csv(path, sep={delim!r}, decimal=',').to_csv(out, "
                    "index=False))")
    names = [_unquote(n) for n in next(csv.reader([text], skipinitialspace=True), [])]
    if not names or not any(names):
        raise InputError(f"{label}: line 1: empty header (expected column names)")
    return names, start


def _field_text(data: bytes | mmap.mmap, a: int, b: int) -> str:
    return data[a:b].decode("utf-8", errors="replace")


def _parse_csv(label: str, data: bytes | mmap.mmap, header: list[str], start: int,
               used: dict[str, str]
               ) -> dict[str, np.ndarray]:
    """The used columns of a CSV buffer as float arrays (data line k is file line k + 2)."""
    from ._fastcsv import parse_numeric_csv

    names = list(used)
    index = {col: j for j, col in enumerate(used.values())}
    out_col = np.array([index.get(h, -1) for h in header], dtype=np.int64)
    buf = np.frombuffer(data, dtype=np.uint8)
    values, err = parse_numeric_csv(buf, start, len(header), out_col, len(names))
    if err is not None:
        code, row, fld, a, b = err
        line = row + 2
        if code == 1:
            raise InputError(f"{label}: line {line}: {fld} fields, the header (line 1) has "
                             f"{len(header)} (a decimal comma splits a number in two: this "
                             "reader needs '.' as the decimal mark and ',' between fields)")
        col = header[fld]
        name = names[out_col[fld]] if out_col[fld] >= 0 else col
        text = _field_text(data, a, b)
        if code == 3:
            raise InputError(f"{label}: line {line}: {_label(name, col)}: unbalanced double "
                             f"quote in {text!r}")
        hint = ""
        for delim, word in _DELIMITERS:
            if delim in text:
                hint = f" (a {word} inside a field: this reader needs ',' between fields)"
                break
        else:
            if "," in text:
                hint = " (a decimal comma: this reader needs '.' as the decimal mark)"
        raise InputError(f"{label}: line {line}: {_label(name, col)}: non-numeric value "
                         f"{text!r}{hint}")
    return {name: values[:, j] for j, name in enumerate(names)}


def _read_source(source: Any, columns: Mapping[str, str]
                 ) -> tuple[str, Path | None, list[str], Any, dict[str, Any], Path | None, str]:
    """Locate the table: ``(label, path, header, loader, metadata, sidecar, row_word)``.

    ``loader(used)`` returns the used columns as float arrays.
    """
    if isinstance(source, pd.DataFrame) or hasattr(source, "frame"):
        frame = source if isinstance(source, pd.DataFrame) else source.frame
        if not isinstance(frame, pd.DataFrame):
            raise InputError(f"log: expected a pandas DataFrame, got {type(frame).__name__}")
        meta = getattr(source, "metadata", None)
        meta = dict(meta) if isinstance(meta, Mapping) else {}
        label = "SimulationLog" if not isinstance(source, pd.DataFrame) else "DataFrame"
        header = [str(c) for c in frame.columns]

        def load(used: dict[str, str]) -> dict[str, np.ndarray]:
            out = {}
            for name, col in used.items():
                s = frame[col]
                try:
                    out[name] = s.to_numpy(dtype=np.float64, copy=True)
                except (TypeError, ValueError):
                    num = pd.to_numeric(s, errors="coerce").to_numpy(dtype=float)
                    bad = int(np.argmax(np.isnan(num) & s.notna().to_numpy()))
                    raise InputError(f"{label}: row {bad}: {_label(name, col)}: non-numeric "
                                     f"value {s.iloc[bad]!r}") from None
            return out

        return label, None, header, load, meta, None, "row"
    p = Path(source)
    label = str(p)
    if p.is_dir():
        raise InputError(f"{p}: is a directory, expected a CSV log")
    side = sidecar_json(p)
    metadata: dict[str, Any] = {}
    if side != p and side.is_file():
        try:
            loaded = read_json(side)
        except UnicodeDecodeError:
            raise InputError(f"{side}: not a UTF-8 JSON file (the log's metadata sidecar)"
                             ) from None
        except RecursionError:
            raise InputError(f"{side}: JSON nested too deeply (the log's metadata sidecar)"
                             ) from None
        except OSError as exc:
            raise InputError(f"{side}: cannot read the log's metadata sidecar "
                             f"({exc.strerror})") from None
        if isinstance(loaded, dict) and loaded.get("format", LOG_FORMAT) == LOG_FORMAT:
            metadata = loaded
    if p.suffix.lower() == ".parquet":
        import importlib.util

        if importlib.util.find_spec("pyarrow") is None:
            raise InputError(f"{p}: reading Parquet needs the pyarrow package (pip install "
                             "'frictionnet[parquet]')")
        try:
            import pyarrow.parquet as pq

            schema = pq.read_schema(p)
        except FileNotFoundError:
            raise InputError(f"{p}: file not found") from None
        except Exception as exc:  # pyarrow raises its own ArrowInvalid for a corrupt file
            raise InputError(f"{p}: not a readable Parquet file ({type(exc).__name__})"
                             ) from None
        header = list(schema.names)

        def load_parquet(used: dict[str, str]) -> dict[str, np.ndarray]:
            frame = pd.read_parquet(p, columns=list(used.values()))
            for name, col in used.items():
                if not pd.api.types.is_numeric_dtype(frame[col]):
                    raise InputError(f"{p}: {_label(name, col)}: not a numeric column "
                                     f"({frame[col].dtype})")
            return {name: frame[col].to_numpy(dtype=np.float64) for name, col in used.items()}

        return label, p, header, load_parquet, metadata, side, "row"
    try:
        data = _file_bytes(p)
    except FileNotFoundError:
        raise InputError(f"{p}: file not found") from None
    except OSError as exc:
        raise InputError(f"{p}: cannot read the log ({exc.strerror})") from None
    header, start = _csv_header(label, data)
    if start >= len(data):
        raise InputError(f"{p}: header only, no data rows")
    return (label, p, header, lambda used: _parse_csv(label, data, header, start, used),
            metadata, side, "line")


def _file_bytes(p: Path) -> bytes | mmap.mmap:
    """The file's bytes, read once (a pipe cannot be read twice); a large regular file is
    mapped instead of copied (read-only, pre-faulted: ~15x cheaper than reading 100 MB).
    """
    with open(p, "rb") as fh:
        st = os.fstat(fh.fileno())
        if stat.S_ISREG(st.st_mode) and st.st_size >= _MAP_MIN_BYTES:
            try:
                return mmap.mmap(fh.fileno(), 0, flags=mmap.MAP_PRIVATE
                                 | getattr(mmap, "MAP_POPULATE", 0), prot=mmap.PROT_READ)
            except (OSError, ValueError, AttributeError):  # no mmap here: read it
                pass
        return fh.read()


def read_log(source: Any, *, columns: Mapping[str, str] | None = None,
             units: Mapping[str, str] | None = None, drop_invalid: bool = False,
             resample: bool = False,
             sampling_tolerance: float = _DEFAULT_SAMPLING_TOLERANCE) -> LogData:
    """Read a log, map its columns to canonical names, convert to SI and validate it.

    Parameters
    ----------
    source : path-like, pandas.DataFrame or SimulationLog
        A CSV file (header row, one row per sample; comma-delimited, names and numbers
        optionally double-quoted, whitespace around fields, UTF-8 with or without a BOM, LF or
        CR LF line ends, blank lines at the end), a ``.parquet`` file (optional ``parquet``
        extra), or a log in memory: a DataFrame, or an object with ``frame`` and ``metadata``
        (a `frictionnet.rig.SimulationLog`). A ``LOG.json`` sidecar beside a file (SPEC §8)
        is read when present: its ``columns`` units are the default units.
    columns : mapping, optional
        Canonical name -> source column, e.g. ``{"t": "t_s", "y": "qm_m",
        "force": "force_N"}``. Canonical names: ``t, y, pa, pb, force, v, true_friction,
        true_v, uc, u, yd, fault``; unmapped ones are looked up under their own name. Mapping
        ``force`` selects the (y, force) input; otherwise (y, pa, pb) is used when present.
        ``v`` (a measured velocity) is read only when mapped; the truth, command, reference
        and fault columns whenever the log has them.
    units : mapping, optional
        Canonical name -> unit of the source column (``m, mm, um; Pa, kPa, bar, MPa, psi;
        N, kN; s, ms; m/s, mm/s; V, mV``). Default: the sidecar's units, else SI (``yd``:
        the unit of ``y``).
    drop_invalid : bool
        Drop rows with NaN/inf or physically implausible values (`frictionnet.bounds`) in a
        used column (counted in ``info``) instead of failing. The gaps they leave in the time
        grid are filled by cubic-spline interpolation (as with ``resample``).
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
        or the column; for a Parquet file or a frame, the row.
    """
    columns = dict(columns or {})
    units = dict(units or {})
    label, p, header, load, metadata, side, row_word = _read_source(source, columns)
    meta_units = metadata.get("columns", {}) if isinstance(metadata.get("columns"), dict) else {}
    used = _resolve_columns(label, header, columns)
    for name in units:
        if name not in CANONICAL_COLUMNS:
            raise InputError(f"{label}: --unit: unknown column name {name!r} "
                             f"(known: {', '.join(CANONICAL_COLUMNS)})")
        if name not in used:
            raise InputError(f"{label}: --unit {name}={units[name]}: column {name!r} is not "
                             f"read from this log (read: {', '.join(used)})")
    factors: dict[str, float] = {}
    unit_used: dict[str, str] = {}
    for name, col in used.items():
        if name in units:
            unit, origin = units[name], "option"
        elif col in meta_units and isinstance(meta_units[col], str):
            unit, origin = meta_units[col], str(side) if side is not None else label
        elif name == "yd" and "y" in unit_used:  # the reference is in the position's unit
            unit, origin = unit_used["y"], "y"
        else:
            unit, origin = None, "SI"
        if unit is None:
            factors[name] = 1.0
            unit_used[name] = _SI_UNIT[DIMENSIONS[name]]
            continue
        try:
            factors[name] = to_si_factor(name, unit)
        except KeyError as exc:
            where = f"{origin}: " if origin != "option" else f"{label}: --unit: "
            raise InputError(f"{where}{exc.args[0]}") from None
        unit_used[name] = unit

    arrays = load(used)
    first = 2 if row_word == "line" else (0 if p is None else 1)
    n_read = len(next(iter(arrays.values())))
    if n_read == 0:
        raise InputError(f"{label}: header only, no data rows")
    # blank lines at the end of the file (an editor's or spreadsheet's) are not data rows
    n_rows = n_read
    if any(math.isnan(v[-1]) for v in arrays.values()):  # (one row read: no copy)
        empty = _empty_rows(arrays, n_read)
        n_rows = n_read - (int(np.argmin(empty[::-1])) if not empty.all() else n_read)
    if n_rows == 0:
        raise InputError(f"{label}: header only, no data rows")
    if n_rows < n_read:
        arrays = {k: v[:n_rows] for k, v in arrays.items()}
    for name, f in factors.items():
        if f != 1.0:
            arrays[name] = arrays[name] * f
    # finite and within the physical bounds (frictionnet.bounds; NaN is outside); the common
    # case, every value valid, costs a min and a max per column, no mask
    n_invalid = 0
    if not all(_all_plausible(name, arrays[name]) for name in used):
        valid = np.ones(n_rows, dtype=bool)
        plausible = {name: _plausible(name, arrays[name]) for name in used}
        for ok in plausible.values():
            valid &= ok
        n_invalid = int(n_rows - np.count_nonzero(valid))
        empty = _empty_rows(arrays, n_rows)
    line = None  # row number of each kept row, only built when rows are dropped
    if n_invalid:
        if not drop_invalid:
            i = int(np.argmin(valid))
            if empty[i]:
                raise InputError(f"{label}: {row_word} {i + first}: empty row (expected "
                                 f"numbers in {', '.join(used.values())}; use drop_invalid / "
                                 "--drop-invalid to drop such rows)")
            name = next(n for n in used if not plausible[n][i])
            x = float(arrays[name][i])
            if not math.isfinite(x):
                raise InputError(f"{label}: {row_word} {i + first}: {_label(name, used[name])}"
                                 f": {x!r} is not a finite number (use drop_invalid / "
                                 "--drop-invalid to drop such rows)")
            check_bounds(QUANTITIES[name], arrays[name][i:i + 1], source=label,
                         column=used[name], first_row=i + first, row_word=row_word)
        keep = np.flatnonzero(valid)
        if keep.size == 0:
            raise InputError(f"{label}: all {n_rows} data rows have NaN/inf or implausible "
                             "values")
        line = keep + first
        arrays = {k: v[keep] for k, v in arrays.items()}

    t = arrays["t"]
    if t.size < 2:
        raise InputError(f"{label}: only {t.size} valid data row; need a time series")
    dt = np.diff(t)
    dt_min, dt_max = float(dt.min()), float(dt.max())
    if not dt_min > 0:
        k = int(np.argmax(~(dt > 0))) + 1
        ln = int(line[k]) if line is not None else k + first
        prev = int(line[k - 1]) if line is not None else k - 1 + first
        what = "duplicate time stamp" if dt[k - 1] == 0 else "time goes backwards"
        raise InputError(f"{label}: {row_word} {ln}: {_label('t', used['t'])}: {what} "
                         f"({float(t[k])!r} s after {float(t[k - 1])!r} s on {row_word} "
                         f"{prev}); time must strictly increase")
    period = float(np.median(dt))
    check_bounds("time_step_s", period, source=label, column=used["t"])
    # (rounding is monotonic: the extreme steps tell whether any step deviates)
    tol = sampling_tolerance * period
    resampled = None
    if dt_max - period > tol or period - dt_min > tol:
        dev = np.abs(dt - period) > tol
        k = int(np.argmax(dev)) + 1
        # gaps left by dropped rows are whole multiples of the period: fill them
        gaps_only = line is not None and bool(np.all(
            np.abs(dt[dev] / period - np.round(dt[dev] / period))
            <= sampling_tolerance * np.round(dt[dev] / period)))
        if not (resample or (drop_invalid and gaps_only)):
            ln = int(line[k]) if line is not None else k + first
            raise InputError(f"{label}: {row_word} {ln}: {_label('t', used['t'])}: irregular "
                             f"sampling (step {dt[k - 1]:.6g} s, median {period:.6g} s, "
                             f"tolerance {sampling_tolerance:.3g} relative); use resample / "
                             "--resample")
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
                     "reason": "resample" if resample else "gaps left by dropped rows",
                     "rows_before": int(t.size), "rows_after": int(n_new),
                     "period_s": period}
    frame = pd.DataFrame(arrays, copy=False)
    info = {"source": label, "sidecar": str(side) if metadata and side is not None else None,
            "columns": used, "units": unit_used, "rows_read": int(n_rows),
            "rows_dropped_invalid": n_invalid, "resampled": resampled,
            "sampling_tolerance": sampling_tolerance}
    return LogData(path=p, frame=frame, sample_period_s=period, metadata=metadata, info=info)


def _empty_rows(arrays: Mapping[str, np.ndarray], n: int) -> np.ndarray:
    """Rows where every read column is NaN (a blank line)."""
    empty = np.ones(n, dtype=bool)
    for v in arrays.values():
        empty &= np.isnan(v[:n])
    return empty


def _all_plausible(name: str, values: np.ndarray) -> bool:
    """Whether every value is within its bounds (NaN propagates through min/max: False)."""
    from ..bounds import bound_of

    b = bound_of(QUANTITIES[name])
    lo, hi = float(values.min()), float(values.max())
    return (lo >= b.low if b.low_inclusive else lo > b.low) and hi <= b.high


def _plausible(name: str, values: np.ndarray) -> np.ndarray:
    from ..bounds import bound_of

    return bound_of(QUANTITIES[name]).contains(values)
