"""Private: training patterns (SPEC §5) from a validated log; patterns files."""

from __future__ import annotations

import contextlib
import dataclasses
import json
import logging
import math
import os
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .._csv import read_csv_file, write_csv
from .._io import (
    atomic_paths,
    check_input_file,
    json_default,
    shown_path,
    sidecar_json,
)
from .._parquet import open_parquet, write_parquet
from .._sidecar import PATTERNS_FORMAT, check_sidecar, read_sidecar
from .._version import __version__
from ..bounds import bound_of, check_bounds
from ..errors import InputError, ParameterError
from ._cutoff import choose_cutoff
from ._diff import ButterCentralDifferentiator, get_differentiator
from ._log import TRUTH_COLUMNS, LogData
from ._plausibility import inertia_check

__all__ = ["Patterns", "make_patterns", "read_patterns", "PATTERN_COLUMNS",
           "DEFAULT_METHOD", "DEFAULT_PARAMS"]

PATTERN_COLUMNS = ("t", "force", "velocity", "acceleration", "friction", "position")
# columns a patterns file must have (`position` only a network that reads it needs)
_REQUIRED = ("force", "velocity", "acceleration", "friction")
DEFAULT_METHOD = "butter-central"
DEFAULT_PARAMS: dict[str, dict[str, Any]] = {"savgol": {}, "butter-central": {}}
_FORMAT = PATTERNS_FORMAT
_log = logging.getLogger(__name__)
#: Fewest patterns `make_patterns` writes: fit-baseline fits up to 6 parameters on more
#: than twice as many rows, train validates on ≥ 2 of ≥ 10.
MIN_PATTERNS = 20
_COMPARE_MIN = 250      # compare: 200 training + 20 held-out rows at its default 20 % split
_DECIMATION_EDGE = 10  # output samples spoiled at each end by scipy.signal.decimate's FIR


@dataclass(frozen=True)
class Patterns:
    """Training patterns: e1 (force), e2 (velocity) and the friction target FAc.

    Attributes
    ----------
    frame : pandas.DataFrame
        Columns ``t`` [s], ``force`` [N] (e1 = A·(pa − pb) or the logged force, filtered),
        ``velocity`` [m/s] (e2 = ẏ), ``acceleration`` [m/s²] (ÿ), ``friction`` [N]
        (FAc = e1 − M·ÿ), ``position`` [m] (filtered y), plus ``true_friction`` [N] and
        ``true_v`` [m/s] from a simulated log.
    metadata : dict
        Settings: method and parameters, mass, area, source log, mapping, units, counts.
    """

    frame: pd.DataFrame
    metadata: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.frame)

    @property
    def mass_kg(self) -> float | None:
        """Mass M [kg] used for the friction target (None if unknown)."""
        m = self.metadata.get("mass_kg")
        return float(m) if m is not None else None

    def write(self, path: str | os.PathLike[str], *, plot: str | os.PathLike[str] | None = None
              ) -> None:
        """Write the patterns (CSV, or Parquet by extension), ``PATTERNS.json`` beside them and
        optionally the figure; all atomically (a failure leaves none of them behind).
        """
        with _atomic_outputs(path, plot) as (data_tmp, json_tmp, plot_tmp):
            _write_frame(self.frame, data_tmp, Path(path))
            json_tmp.write_text(json.dumps(self.metadata, indent=2, allow_nan=False,
                                           default=json_default) + "\n")
            if plot_tmp is not None:
                from ._plot import plot_patterns

                plot_patterns(self, plot_tmp)


def check_output_path(path: str | os.PathLike[str]) -> Path:
    """Check the patterns file extension before any work is done."""
    p = Path(path)
    if p.suffix.lower() not in (".csv", ".parquet"):
        raise InputError(f"{p}: patterns output must end in .csv or .parquet")
    return p


def check_prepare_outputs(log: str | os.PathLike[str] | None, out: str | os.PathLike[str],
                          plot: str | os.PathLike[str] | None) -> None:
    """Before any work: the patterns file, its ``.json`` and the figure can be written, are
    distinct files, and none of them is the log or the log's ``LOG.json`` (SPEC §8).
    """
    from .._io import check_output_file

    check_output_path(out)
    inputs = (log, sidecar_json(log)) if log is not None else ()
    outputs = [("--out", Path(out)), ("--out (its .json sidecar)", sidecar_json(out))]
    if plot is not None:
        if Path(plot).suffix.lower() != ".png":
            raise InputError(f"{plot}: --plot: the figure is a PNG; the path must end in .png")
        outputs.append(("--plot", Path(plot)))
    for i, (option, path) in enumerate(outputs):
        check_output_file(path, option=option, inputs=inputs)
        for other_option, other in outputs[:i]:
            if path.resolve() == other.resolve():
                raise InputError(f"{path}: {option} is the same file as {other_option}")


@contextlib.contextmanager
def _atomic_outputs(path: str | os.PathLike[str], plot: str | os.PathLike[str] | None
                    ) -> Iterator[tuple[Path, Path, Path | None]]:
    p = check_output_path(path)
    finals = [p, sidecar_json(p), *([Path(plot)] if plot is not None else [])]
    with atomic_paths(*finals) as tmps:
        yield tmps[0], tmps[1], (tmps[2] if plot is not None else None)


def _write_frame(frame: pd.DataFrame, tmp: Path, final: Path) -> None:
    """Parquet, or CSV with every float as its shortest round-trip repr (read back exact)."""
    if final.suffix.lower() == ".parquet":
        write_parquet(tmp, frame)
    else:
        write_csv(tmp, frame)


def _rig_value(metadata: Mapping[str, Any], key: str) -> float | None:
    rig = metadata.get("rig")
    if not isinstance(rig, Mapping):
        return None
    for section in (rig, rig.get("cylinder"), rig.get("params")):
        if isinstance(section, Mapping) and isinstance(section.get(key), int | float):
            return float(section[key])
    return None


def _option(name: str, quantity: str, value: float | None, log: LogData
            ) -> tuple[float | None, str | None]:
    """An option's value (checked against `frictionnet.bounds`), else the log metadata's."""
    if value is not None:
        check_bounds(quantity, float(value), source=_OPTION_NAMES.get(name, name))
        return float(value), "option"
    meta = _rig_value(log.metadata, name)
    if meta is not None:
        where = log.info.get("sidecar") or log.source
        check_bounds(quantity, meta, source=str(where), column=f"rig.{name}")
        return meta, f"log metadata ({shown_path(where)})"
    return None, None


_OPTION_NAMES = {"mass_kg": "--mass", "area_m2": "--area", "area_a_m2": "--area-a",
                 "area_b_m2": "--area-b"}


def _estimate_mass(out: dict[str, np.ndarray], dt: float) -> tuple[float, float, int]:
    """Inverse-dynamics least squares force = M·ÿ + Fv·ẏ + Fc·sign(ẏ) + offset (SPEC §7)
    on the filtered signals, with the regressors decimated in parallel (IDIM-LS practice,
    `frictionnet.estimators.CoulombViscousBaseline`); returns (M [kg], its std [kg], q).
    """
    from ..estimators import CoulombViscousBaseline

    n = out["force"].size
    q = 10 if n > 27 * 10 * 4 else 1
    frame = pd.DataFrame({"force": out["force"], "velocity": out["velocity"],
                          "acceleration": out["acceleration"], "friction": out["force"]})
    fit = CoulombViscousBaseline(estimate_mass=True, decimate=q).fit(frame, frame["force"])
    return float(fit.mass_kg_), float(fit.std_["mass_kg"]), q


def _check_length(src: str, n: int, diff: Any, method: str, decimate: int, dt: float) -> None:
    edge = diff.edge_samples(dt)
    need = 2 * edge + (decimate * (2 * _DECIMATION_EDGE + 2) if decimate > 1 else 2)
    if hasattr(diff, "window"):
        need = max(need, diff.window)
    if n < need:
        raise InputError(f"{src}: {n} samples, too few for method {method!r} "
                         f"({diff.params()}): need at least {need} "
                         f"({edge} edge samples dropped at each end)")


def _filtered(diff: Any, force: np.ndarray, y: np.ndarray, v: np.ndarray | None, dt: float,
              filter_force: bool, n: int) -> dict[str, np.ndarray]:
    """Force (low-passed unless ``filter_force`` is off), position, velocity (differentiated,
    or the measured ``v`` low-passed) and acceleration, every sample.
    """
    # position and force are filtered concurrently on long logs (scipy's filters and
    # numpy release the GIL); the results are the same as one after the other
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=2 if n > 200_000 else 1) as pool:
        smoothed = pool.submit(diff.smooth, force, dt) if filter_force else None
        velocity_in = pool.submit(diff.smooth, v, dt) if v is not None else None
        pos, vel, acc = diff.differentiate(y, dt)
        if smoothed is not None:
            force = smoothed.result()
        if velocity_in is not None:
            vel = velocity_in.result()
            acc = np.gradient(vel, dt)
    return {"force": force, "position": pos, "velocity": vel, "acceleration": acc}


def make_patterns(log: LogData, *, method: str = DEFAULT_METHOD,
                  params: Mapping[str, Any] | None = None, mass_kg: float | None = None,
                  area_m2: float | None = None, area_a_m2: float | None = None,
                  area_b_m2: float | None = None, estimate_mass: bool = False,
                  decimate: int = 1, filter_force: bool = True) -> Patterns:
    """Turn a validated log into training patterns (SPEC §5, Eq. 13).

    e1 = A·(pa − pb) (or pa·Aa − pb·Ab for a single-rod cylinder, or the logged force),
    e2 = ẏ, FAc = e1 − M·ÿ. Position is filtered and differentiated by a zero-phase method
    (``method``); the force channel goes through the same zero-phase low-pass
    (``filter_force``), so that e1 and M·ÿ see identical filtering. A measured velocity
    column (``v`` in the log) replaces the differentiated one (it is smoothed by the same
    low-pass, and ÿ is its central difference). The samples the filter spoils at both ends
    are dropped; optional decimation follows (IDIM-LS style, after filtering:
    scipy.signal.decimate with its zero-phase FIR anti-alias filter — unity DC gain, unlike
    the Chebyshev IIR whose −0.05 dB ripple would scale every channel by 0.989 — on the
    force, velocity, acceleration and friction; ``t``, position and truth columns are
    subsampled; 10 decimated samples are dropped at each end). For an IDIM-LS
    identification with parallel filtering of the regressors (the EMPS table), decimate in
    the baseline fit instead (`frictionnet.estimators`, ``decimate=``).

    Parameters
    ----------
    log : LogData
        From `read_log`.
    method : str
        A registered differentiator: ``"butter-central"`` (default: Butterworth +
        sosfiltfilt + central differences, cut-off chosen from the position spectrum's noise
        floor unless ``params`` gives ``cutoff_hz``) or ``"savgol"``.
    params : mapping, optional
        The method's parameters (``cutoff_hz``, ``order``, ``edge`` / ``window``,
        ``polyorder``).
    mass_kg : float, optional
        Moving mass M [kg]. Default: the log metadata's rig section (a simulated log);
        without either, ``estimate_mass`` must be set.
    area_m2 : float, optional
        Piston area A [m²] of a double-rod cylinder (pressure logs only). Default: the log
        metadata's.
    area_a_m2, area_b_m2 : float, optional
        Piston-side and rod-side areas [m²] of a single-rod cylinder (pressure logs only):
        e1 = pa·Aa − pb·Ab. Both or neither; not with ``area_m2``.
    estimate_mass : bool
        Estimate M by inverse-dynamics least squares (force = M·ÿ + Fv·ẏ + Fc·sign(ẏ) +
        offset) when neither ``mass_kg`` nor the metadata gives it; recorded with its
        standard deviation (``mass_std_kg``).
    decimate : int
        Keep one sample in ``decimate`` (after filtering); 1 = none.
    filter_force : bool
        Low-pass the force channel with the method's smoother (default True).

    Returns
    -------
    Patterns

    Raises
    ------
    InputError
        No mass, no area for a pressure log, an implausible mass or area
        (`frictionnet.bounds`), too few samples.
    """
    if int(decimate) != decimate or decimate < 1:
        raise ParameterError("decimate", f"must be an integer ≥ 1, got {decimate}")
    decimate = int(decimate)
    diff = get_differentiator(method, **dict(params or {}))
    src = log.source
    pressures = log.input_kind == "pressures"
    if (area_a_m2 is None) != (area_b_m2 is None):
        raise InputError(f"{src}: --area-a and --area-b go together (piston and rod side)")
    if area_a_m2 is not None and area_m2 is not None:
        raise InputError(f"{src}: --area is for a double-rod cylinder, --area-a/--area-b for "
                         "a single-rod one; give one or the other")
    if not pressures:
        for name, val in (("--area", area_m2), ("--area-a", area_a_m2)):
            if val is not None:
                raise InputError(f"{src}: {name}: this log has a force column, the area is "
                                 "not used (map pa/pb to use pressures)")
    mass, mass_src = _option("mass_kg", "mass_kg", mass_kg, log)
    if mass is not None and estimate_mass and mass_src == "option":
        raise InputError(f"{src}: --mass and --estimate-mass: give one or the other")
    if mass is None and not estimate_mass:
        raise InputError(f"{src}: no moving mass: the log's metadata does not give one; pass "
                         "--mass KG (mass_kg=) or --estimate-mass (estimate_mass=True)")
    areas: dict[str, Any] = {}
    frame = log.frame
    if pressures:
        if area_a_m2 is not None:
            aa, _ = _option("area_a_m2", "area_m2", area_a_m2, log)
            ab, _ = _option("area_b_m2", "area_m2", area_b_m2, log)
            areas = {"area_a_m2": aa, "area_b_m2": ab, "area_source": "option"}
        else:
            area, area_src = _option("area_m2", "area_m2", area_m2, log)
            if area is None:
                raise InputError(f"{src}: no piston area: the log's metadata does not give "
                                 "one; pass --area M2 (double-rod) or --area-a A1 --area-b A2 "
                                 "(single-rod)")
            areas = {"area_m2": area, "area_source": area_src}
    dt = log.sample_period_s
    n = len(frame)
    y = frame["y"].to_numpy()
    if pressures and "area_a_m2" in areas:
        force = (areas["area_a_m2"] * frame["pa"].to_numpy()
                 - areas["area_b_m2"] * frame["pb"].to_numpy())
        force_src = "pa·Aa − pb·Ab"
    elif pressures:
        force = areas["area_m2"] * (frame["pa"].to_numpy() - frame["pb"].to_numpy())
        force_src = "A·(pa − pb)"
    else:
        force = frame["force"].to_numpy()
        force_src = "logged force"
    v_in = frame["v"].to_numpy() if "v" in frame.columns else None
    choice = None
    if isinstance(diff, ButterCentralDifferentiator) and diff.cutoff_hz is None:
        choice_mass = mass
        if choice_mass is None:  # a first estimate of M, on the position noise floor's filter
            first = diff.fit_to(y, dt)
            _check_length(src, n, first, method, decimate, dt)
            sig = _filtered(first, force, y, v_in, dt, filter_force, n)
            e = first.edge_samples(dt)
            choice_mass = _estimate_mass({k: sig[k][e:n - e] for k in sig}, dt)[0]
        choice = choose_cutoff(force, y, dt, choice_mass, velocity=v_in)
        diff = dataclasses.replace(diff, cutoff_hz=choice.cutoff_hz)
    fit_to = getattr(diff, "fit_to", None)
    if fit_to is not None:
        diff = fit_to(y, dt)
    edge = diff.edge_samples(dt)
    _check_length(src, n, diff, method, decimate, dt)
    sig = _filtered(diff, force, y, v_in, dt, filter_force, n)
    force, pos, vel, acc = sig["force"], sig["position"], sig["velocity"], sig["acceleration"]
    if v_in is not None:
        vel_src = f"measured column {log.info['columns']['v']!r} (low-passed)"
    else:
        vel_src = "differentiated position"
    sl = slice(edge, n - edge)
    # the patterns own their arrays (t, a logged force and the truth are copied, not views
    # of the log's columns)
    out = {"t": frame["t"].to_numpy()[sl].copy(),
           "force": force[sl] if filter_force or pressures else force[sl].copy(),
           "velocity": vel[sl], "acceleration": acc[sl], "position": pos[sl]}
    mass_std = None
    mass_q = None
    if mass is None:
        mass, mass_std, mass_q = _estimate_mass(out, dt)
        check_bounds("mass_kg", mass, source=src, column="estimated mass")
        mass_src = ("estimated: inverse-dynamics least squares force = M·a + Fv·v + "
                    f"Fc·sign(v) + offset (decimated by {mass_q})")
    out["friction"] = out["force"] - mass * out["acceleration"]
    truth = [k for k in TRUTH_COLUMNS if k in frame.columns]
    for k in truth:
        out[k] = frame[k].to_numpy()[sl].copy()
    n_edge_kept = len(out["t"])
    dec_edge = 0
    if decimate > 1:
        from scipy.signal import decimate as _decimate

        # FIR anti-alias filter (unity DC gain, zero phase); its half-length (10 output
        # samples) is spoiled at each end and dropped too.
        dec_edge = _DECIMATION_EDGE
        keep = slice(dec_edge, -dec_edge)
        for k in ("force", "velocity", "acceleration", "friction"):
            out[k] = _decimate(out[k], decimate, ftype="fir", zero_phase=True)[keep]
        for k in ("t", "position", *truth):
            out[k] = out[k][::decimate][keep]
    names = (*PATTERN_COLUMNS, *truth)
    patterns = pd.DataFrame({k: out[k] for k in names}, copy=False)
    warnings = [*(choice.warnings if choice is not None else ()),
                *inertia_check(out["force"], out["acceleration"], mass, label=src,
                               force_source=force_src, mass_source=mass_src)]
    for w in warnings:
        _log.warning("%s: %s", shown_path(src), w)
    warnings = [*log.info.get("warnings", []), *warnings]   # the log's were told at reading
    params_out = diff.params()
    metadata = {
        "format": _FORMAT, "format_version": 1, "software_version": __version__,
        "source_log": str(shown_path(src)), "log_format": log.metadata.get("format"),
        "input": log.input_kind, "force_source": force_src, "velocity_source": vel_src,
        "columns_mapping": log.info.get("columns"), "units": log.info.get("units"),
        "method": method, "params": params_out,
        "cutoff_source": (f"chosen from the data: {choice.method}" if choice is not None
                          else "option" if "cutoff_hz" in params_out else None),
        "cutoff_choice": choice.to_dict() if choice is not None else None,
        "filter_force": bool(filter_force),
        "mass_kg": mass, "mass_source": mass_src,
        **({"mass_std_kg": mass_std} if mass_std is not None else {}),
        **areas,
        "sample_period_s": dt * decimate, "log_sample_period_s": dt,
        "decimate": decimate,
        "decimation": ("scipy.signal.decimate(ftype='fir', zero_phase=True) on force, "
                       "velocity, acceleration, friction; t, position and truth subsampled; "
                       f"{dec_edge} decimated samples dropped at each end")
        if decimate > 1 else None,
        "rows_read": log.info.get("rows_read"),
        "rows_dropped_invalid": log.info.get("rows_dropped_invalid", 0),
        "rows_dropped_edges": int(n - n_edge_kept),
        "decimated_samples_dropped_edges": 2 * dec_edge,
        "edge_samples_each_end": int(edge),
        "resampled": log.info.get("resampled"),
        "n_patterns": int(len(patterns)), "columns": {
            "t": "s", "force": "N", "velocity": "m/s", "acceleration": "m/s^2",
            "friction": "N", "position": "m",
            **{k: ("N" if k == "true_friction" else "m/s") for k in truth}},
        "warnings": list(warnings),
    }
    for w in _check_written(patterns, metadata, src):
        _log.warning("%s: %s", shown_path(src), w)
        metadata["warnings"].append(w)
    return Patterns(frame=patterns, metadata=metadata)


def _cell(value: Any) -> Any:
    """A cell as the user wrote it (plain float, not ``np.float64(nan)``)."""
    return float(value) if isinstance(value, np.floating) else value


_QUANTITY = {"t": "time_s", "force": "force_N", "friction": "force_N",
             "true_friction": "force_N", "velocity": "velocity_m_per_s",
             "true_v": "velocity_m_per_s", "acceleration": "acceleration_m_per_s2",
             "position": "position_m"}


def read_patterns(path: str | os.PathLike[str] | Patterns | pd.DataFrame, *,
                  required: tuple[str, ...] = _REQUIRED) -> Patterns:
    """Read a patterns file (CSV or Parquet) and its ``PATTERNS.json`` (if present), and
    validate it: every known column finite and within its physical bounds
    (`frictionnet.bounds`), so that no later stage overflows on a corrupt file.

    Parameters
    ----------
    path : path-like, Patterns or pandas.DataFrame
        The patterns file, or patterns in memory (validated the same way).
    required : tuple of str
        Columns that must be present (default: ``force, velocity, acceleration, friction``;
        training needs only ``force``, ``velocity`` and ``friction``).

    Raises
    ------
    InputError
        Missing file or column, non-numeric, non-finite or implausible value (naming the
        line), too few rows.
    """
    metadata: Any = {}
    if isinstance(path, Patterns | pd.DataFrame):
        label, row_word, first = "patterns", "row", 0
        frame = (path.frame if isinstance(path, Patterns) else path).copy()
        metadata = dict(path.metadata) if isinstance(path, Patterns) else {}
        p = None
        if frame.columns.has_duplicates:
            dup = frame.columns[frame.columns.duplicated()][0]
            raise InputError(f"{label}: duplicate column name {dup!r}")
    else:
        p = Path(path)
        label = str(p)
        frame, row_word, first = _read_pattern_frame(p)
    missing = [c for c in required if c not in frame.columns]
    if missing:
        raise InputError(f"{label}: missing column {missing[0]!r} (a patterns file has "
                         f"{', '.join(PATTERN_COLUMNS)})")
    if len(frame) == 0:
        raise InputError(f"{label}: header only, no patterns")
    _check_columns(frame, label, row_word, first)
    if p is not None:
        metadata = read_sidecar(sidecar_json(p), expected=PATTERNS_FORMAT,
                                what="the patterns' settings")
    return Patterns(frame=frame, metadata=metadata if isinstance(metadata, dict) else {})


def _check_columns(frame: pd.DataFrame, label: str, row_word: str, first: int) -> None:
    """Every known column finite and within its bounds (converted to float in place)."""
    for col in frame.columns:
        if col not in _QUANTITY:
            continue
        floats = frame[col].dtype == np.float64        # already floats: no conversion
        vals = (frame[col].to_numpy() if floats else
                pd.to_numeric(frame[col], errors="coerce").to_numpy(dtype=float))
        lo, hi = (float(vals.min()), float(vals.max())) if vals.size else (0.0, 0.0)
        if not (math.isfinite(lo) and math.isfinite(hi)):     # (NaN propagates: min, max)
            bad = np.flatnonzero(~np.isfinite(vals))
            raise InputError(f"{label}: {row_word} {bad[0] + first}: column {col!r}: "
                             f"{_cell(frame[col].iloc[bad[0]])!r} is not a finite number")
        if not bound_of(_QUANTITY[col]).contains(np.array([lo, hi])).all():
            check_bounds(_QUANTITY[col], vals, source=label, column=col, first_row=first,
                         row_word=row_word)
        if not floats:
            frame[col] = vals


def _check_written(patterns: pd.DataFrame, metadata: dict[str, Any], src: str) -> list[str]:
    """Refuse patterns that `read_patterns` (or every command) would refuse; warnings for
    the commands that would (compare's minimum).
    """
    n = len(patterns)
    if n < MIN_PATTERNS:
        raise InputError(f"{src}: only {n} patterns remain after the "
                         f"{metadata['rows_dropped_edges']} edge rows the filter spoils are "
                         f"dropped (and decimation by {metadata['decimate']}); need at least "
                         f"{MIN_PATTERNS} (a longer log, a higher --cutoff-hz or a smaller "
                         "--edge / --decimate)")
    try:
        _check_columns(patterns.copy(deep=False), f"{src}: the patterns", "pattern", 1)
    except InputError as exc:
        raise InputError(f"{exc} — not written: the log's signals give no plausible training "
                         "patterns (a unit, the mass or the filter is wrong)") from None
    check_sidecar(metadata, source=f"{src}: the patterns' settings",
                  expected=PATTERNS_FORMAT, what="the patterns' settings")
    if n < _COMPARE_MIN:
        return [f"only {n} patterns: compare needs at least {_COMPARE_MIN} (its default "
                "split); fit-baseline and train accept them"]
    return []


def _read_pattern_frame(p: Path) -> tuple[pd.DataFrame, str, int]:
    """The patterns file as a frame (known columns as floats), the row word and the row
    number of its first row.
    """
    check_input_file(p, what="patterns file")
    if p.suffix.lower() == ".parquet":
        table = open_parquet(p, what="a patterns file")
        names, row_word, first, where = list(table.names), "row", 1, ""
    else:
        csv_file = read_csv_file(p, what="a patterns CSV")
        names, row_word, first = list(csv_file.names), "line", csv_file.first_line
        where = f"line {csv_file.header_line}: "
    dup = next((c for c in names if names.count(c) > 1), None)
    if dup is not None:
        raise InputError(f"{p}: {where}duplicate column name {dup!r}")
    if p.suffix.lower() == ".parquet":
        return table.frame(), row_word, first
    return csv_file.frame([c for c in names if c in _QUANTITY]), row_word, first
