"""Private: read and validate a log (CSV or Parquet) into canonical SI columns."""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .._csv import column_label, read_csv_file
from .._io import LOG_FORMAT, sidecar_json
from .._parquet import open_parquet
from .._sidecar import read_sidecar
from ..bounds import check_bounds
from ..errors import InputError
from ._plausibility import log_plausibility
from ._units import DIMENSIONS, QUANTITIES, to_si_factor

__all__ = ["LogData", "read_log", "CANONICAL_COLUMNS", "TRUTH_COLUMNS", "EXTRA_COLUMNS"]

CANONICAL_COLUMNS = tuple(DIMENSIONS)
#: Truth columns a simulated log carries that the patterns keep beside the measurements.
TRUTH_COLUMNS = ("true_friction", "true_v")
#: Columns read only when a caller asks for them (`read_log`'s ``extra``): the controller's
#: output u [V], the valve command uc [V], the reference yd [m] and the fault flag.
EXTRA_COLUMNS = ("u", "uc", "yd", "fault")
_DEFAULT_SAMPLING_TOLERANCE = 0.01
_log = logging.getLogger(__name__)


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
        [N], ``true_v`` [m/s] when the log has them.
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


def _resolve_columns(path: str, header: list[str], columns: Mapping[str, str],
                     extra: Sequence[str] = ()) -> dict[str, str]:
    """Canonical name -> source column, for the columns that will be read."""
    for name in columns:
        if name not in CANONICAL_COLUMNS:
            raise InputError(f"{path}: --column: unknown column name {name!r} "
                             f"(known: {', '.join(CANONICAL_COLUMNS)})")
        if name in EXTRA_COLUMNS and name not in extra:
            raise InputError(f"{path}: --column {name}={columns[name]}: this command does not "
                             f"read column {name!r}")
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
    for k in TRUTH_COLUMNS:
        if src[k] in present:
            used[k] = src[k]
        elif k in columns:
            need(k, "the truth comparison")
    for k in extra:
        if src[k] in present:
            used[k] = src[k]
        elif k in columns:
            need(k, f"--column {k}={columns[k]}")
    seen: dict[str, str] = {}
    for name, col in used.items():
        if col in seen:
            raise InputError(f"{path}: --column: source column {col!r} is mapped to both "
                             f"{seen[col]!r} and {name!r}; each canonical column needs its own "
                             "source column")
        seen[col] = name
    return used


_SI_UNIT = {"time": "s", "length": "m", "pressure": "Pa", "force": "N", "velocity": "m/s",
            "voltage": "V", "dimensionless": "1"}


def _read_source(source: Any) -> tuple[str, Path | None, list[str], Any, dict[str, Any],
                                       Path | None, str, int]:
    """Locate the table: ``(label, path, header, loader, metadata, sidecar, row_word,
    first)``: ``loader(used)`` returns the used columns as float arrays, ``first`` is the
    row number of the first one (a CSV file: its file line).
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
                    raise InputError(f"{label}: row {bad}: {column_label(name, col)}: non-numeric "
                                     f"value {s.iloc[bad]!r}") from None
            return out

        return label, None, header, load, meta, None, "row", 0
    p = Path(source)
    label = str(p)
    if p.is_dir():
        raise InputError(f"{p}: is a directory, expected a CSV log")
    side = sidecar_json(p)
    metadata: dict[str, Any] = {}
    if side != p:
        metadata = read_sidecar(side, expected=LOG_FORMAT, what="the log's metadata")
    if p.suffix.lower() == ".parquet":
        table = open_parquet(p, what="a Parquet log")

        def load_parquet(used: dict[str, str]) -> dict[str, np.ndarray]:
            labels = {col: column_label(name, col) for name, col in used.items()}
            arrays = table.float_arrays(list(used.values()), labels=labels)
            return {name: arrays[col] for name, col in used.items()}

        return label, p, list(table.names), load_parquet, metadata, side, "row", 1
    csv_file = read_csv_file(p, what="a CSV log")
    if csv_file.first_data is None:
        raise InputError(f"{p}: header only, no data rows")
    return (label, p, list(csv_file.names), csv_file.columns, metadata, side, "line",
            csv_file.first_line)


def read_log(source: Any, *, columns: Mapping[str, str] | None = None,
             units: Mapping[str, str] | None = None, drop_invalid: bool = False,
             resample: bool = False,
             sampling_tolerance: float = _DEFAULT_SAMPLING_TOLERANCE,
             extra: Sequence[str] = (),
             default_units: Mapping[str, str] | None = None) -> LogData:
    """Read a log, map its columns to canonical names, convert to SI and validate it.

    Parameters
    ----------
    source : path-like, pandas.DataFrame or SimulationLog
        A CSV file (header row, one row per sample; comma-delimited, names and numbers
        optionally double-quoted, whitespace around fields, UTF-8 with or without a BOM, LF,
        CR LF or CR line ends, ``#`` comment lines above the header, blank lines at the end;
        read once, with pandas' C parser), a ``.parquet`` file, or a log in memory: a
        DataFrame, or an object with ``frame`` and ``metadata`` (a
        `frictionnet.rig.SimulationLog`). A ``LOG.json`` sidecar beside a file (SPEC §8) is
        read when present: its ``columns`` units are the default units.
    columns : mapping, optional
        Canonical name -> source column, e.g. ``{"t": "t_s", "y": "qm_m",
        "force": "force_N"}``. Canonical names: ``t, y, pa, pb, force, v, true_friction,
        true_v`` and the `EXTRA_COLUMNS` ``u, uc, yd, fault``; unmapped ones are looked up
        under their own name. Mapping ``force`` selects the (y, force) input; otherwise
        (y, pa, pb) is used when present. ``v`` (a measured velocity) is read only when
        mapped.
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
    extra : sequence of str
        `EXTRA_COLUMNS` to read too, when the log has them (or they are mapped): ``u``,
        ``uc`` [V], ``yd`` [m], ``fault`` (finite, any value), validated like the others;
        e.g. ``extra=("uc", "u", "yd", "fault")`` for identification.
    default_units : mapping, optional
        Units for the columns that neither ``units`` nor the sidecar gives (``prepare
        --like``: those of the first record); entries for columns not read are ignored.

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
    extra = tuple(extra)
    for name in extra:
        if name not in EXTRA_COLUMNS:
            raise InputError(f"read_log: extra: {name!r} is not one of "
                             f"{', '.join(EXTRA_COLUMNS)}")
    label, p, header, load, metadata, side, row_word, first = _read_source(source)
    meta_units = metadata.get("columns", {}) if isinstance(metadata.get("columns"), dict) else {}
    used = _resolve_columns(label, header, columns, extra)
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
        elif default_units and name in default_units:
            unit, origin = default_units[name], "--like"
        elif name == "yd" and "y" in unit_used:  # the reference, in the position's unit
            factors[name], unit_used[name] = factors["y"], unit_used["y"]
            continue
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
                raise InputError(f"{label}: {row_word} {i + first}: "
                                 f"{column_label(name, used[name])}: {x!r} is not a finite "
                                 "number (use drop_invalid / "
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
        raise InputError(f"{label}: {row_word} {ln}: {column_label('t', used['t'])}: {what} "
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
            raise InputError(f"{label}: {row_word} {ln}: {column_label('t', used['t'])}: irregular "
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
    # what an actuator can do (stroke, speed, pressures, sampling; AXIS_LIMITS): an
    # implausible log is refused naming the column and the likely unit mistake
    warnings = log_plausibility(frame, period, label=label, used=used, units=unit_used)
    for w in warnings:
        _log.warning("%s: %s", label, w)
    info = {"source": label, "sidecar": str(side) if metadata and side is not None else None,
            "columns": used, "units": unit_used, "rows_read": int(n_rows),
            "rows_dropped_invalid": n_invalid, "resampled": resampled,
            "sampling_tolerance": sampling_tolerance, "warnings": warnings}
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

    lo, hi = float(values.min()), float(values.max())
    if name not in QUANTITIES:  # finite is all that is asked
        return math.isfinite(lo) and math.isfinite(hi)
    b = bound_of(QUANTITIES[name])
    return (lo >= b.low if b.low_inclusive else lo > b.low) and hi <= b.high


def _plausible(name: str, values: np.ndarray) -> np.ndarray:
    from ..bounds import bound_of

    if name not in QUANTITIES:
        return np.isfinite(values)
    return bound_of(QUANTITIES[name]).contains(values)
