"""Private: training patterns (SPEC §5) from a validated log; patterns files."""

from __future__ import annotations

import contextlib
import importlib.util
import json
import math
import os
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .._io import atomic_paths, json_default, read_json, shown_path, sidecar_json
from .._version import __version__
from ..errors import InputError, ParameterError
from ..params import CylinderParams
from ._diff import get_differentiator
from ._fastcsv import write_csv
from ._log import LogData

__all__ = ["Patterns", "make_patterns", "read_patterns", "PATTERN_COLUMNS",
           "DEFAULT_METHOD", "DEFAULT_PARAMS"]

PATTERN_COLUMNS = ("t", "force", "velocity", "acceleration", "friction")
_TRUTH = ("true_friction", "true_v")
DEFAULT_METHOD = "savgol"
DEFAULT_PARAMS: dict[str, dict[str, Any]] = {"savgol": {}, "butter-central": {}}
_FORMAT = "frictionnet-patterns"
_DECIMATION_EDGE = 10  # output samples spoiled at each end by scipy.signal.decimate's FIR


@dataclass(frozen=True)
class Patterns:
    """Training patterns: e1 (force), e2 (velocity) and the friction target FAc.

    Attributes
    ----------
    frame : pandas.DataFrame
        Columns ``t`` [s], ``force`` [N] (e1 = A·(pa − pb) or the logged force, filtered),
        ``velocity`` [m/s] (e2 = ẏ), ``acceleration`` [m/s²] (ÿ), ``friction`` [N]
        (FAc = e1 − M·ÿ), plus ``true_friction`` [N] and ``true_v`` [m/s] from a simulated log.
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
    """Check the patterns file extension (and Parquet support) before any work is done."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in (".csv", ".parquet"):
        raise InputError(f"{p}: patterns output must end in .csv or .parquet")
    if suffix == ".parquet" and importlib.util.find_spec("pyarrow") is None:
        raise InputError(f"{p}: writing Parquet needs the pyarrow package, which is not "
                         "installed; write a .csv file instead")
    return p


def check_prepare_outputs(log: str | os.PathLike[str], out: str | os.PathLike[str],
                          plot: str | os.PathLike[str] | None) -> None:
    """Before any work: the patterns file, its ``.json`` and the figure can be written, are
    distinct files, and none of them is the log or the log's ``LOG.json`` (SPEC §8).
    """
    from .._io import check_output_file

    check_output_path(out)
    inputs = (log, sidecar_json(log))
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
    if final.suffix.lower() == ".parquet":
        frame.to_parquet(tmp, index=False)
    else:
        write_csv(tmp, list(frame.columns), frame.to_numpy(dtype=np.float64))


def _rig_value(metadata: Mapping[str, Any], key: str) -> float | None:
    rig = metadata.get("rig")
    if not isinstance(rig, Mapping):
        return None
    for section in (rig, rig.get("cylinder"), rig.get("params")):
        if isinstance(section, Mapping) and isinstance(section.get(key), int | float):
            return float(section[key])
    return None


def _choose(name: str, option: float | None, log: LogData, default: float
            ) -> tuple[float, str]:
    if option is not None:
        if not (math.isfinite(option) and option > 0):
            raise ParameterError(name, f"must be a finite number > 0, got {option}")
        return float(option), "option"
    meta = _rig_value(log.metadata, name)
    if meta is not None and math.isfinite(meta) and meta > 0:
        return meta, f"log metadata ({shown_path(log.info.get('sidecar'))})"
    return default, "CylinderParams default"


def make_patterns(log: LogData, *, method: str = DEFAULT_METHOD,
                  params: Mapping[str, Any] | None = None, mass_kg: float | None = None,
                  area_m2: float | None = None, decimate: int = 1,
                  filter_force: bool = True) -> Patterns:
    """Turn a validated log into training patterns (SPEC §5, Eq. 13).

    e1 = A·(pa − pb) (or the logged force), e2 = ẏ, FAc = e1 − M·ÿ. Position is filtered and
    differentiated by a zero-phase method (``method``); the force channel goes through the
    same zero-phase low-pass (``filter_force``), so that e1 and M·ÿ see identical filtering.
    The samples the filter spoils at both ends are dropped; optional decimation follows
    (IDIM-LS style, after filtering: scipy.signal.decimate with its zero-phase FIR anti-alias
    filter — unity DC gain, unlike the Chebyshev IIR whose −0.05 dB ripple would scale every
    channel by 0.989 — on the force, velocity, acceleration and friction; ``t`` and truth
    columns are subsampled; 10 decimated samples are dropped at each end). For an IDIM-LS
    identification with parallel filtering of the regressors (the EMPS table), decimate in the
    baseline fit instead (`frictionnet.baselines`, ``decimate=``).

    Parameters
    ----------
    log : LogData
        From `read_log`.
    method : str
        A registered differentiator: ``"savgol"`` (default) or ``"butter-central"``.
    params : mapping, optional
        The method's parameters (``window``, ``polyorder`` / ``cutoff_hz``, ``order``,
        ``edge``); defaults are tuned for the simulated 1 kHz rig.
    mass_kg, area_m2 : float, optional
        Moving mass M [kg] and piston area A [m²]; default: the log metadata's rig section,
        else `CylinderParams` defaults.
    decimate : int
        Keep one sample in ``decimate`` (after filtering); 1 = none.
    filter_force : bool
        Low-pass the force channel with the method's smoother (default True).

    Returns
    -------
    Patterns
    """
    if int(decimate) != decimate or decimate < 1:
        raise ParameterError("decimate", f"must be an integer ≥ 1, got {decimate}")
    decimate = int(decimate)
    diff = get_differentiator(method, **dict(params or {}))
    defaults = CylinderParams()
    mass, mass_src = _choose("mass_kg", mass_kg, log, defaults.mass_kg)
    area, area_src = _choose("area_m2", area_m2, log, defaults.area_m2)
    frame = log.frame
    dt = log.sample_period_s
    n = len(frame)
    edge = diff.edge_samples(dt)
    need = 2 * edge + (decimate * (2 * _DECIMATION_EDGE + 2) if decimate > 1 else 2)
    if hasattr(diff, "window"):
        need = max(need, diff.window)
    if n < need:
        raise InputError(f"{log.path}: {n} samples, too few for method {method!r} "
                         f"({diff.params()}): need at least {need} "
                         f"({edge} edge samples dropped at each end)")
    y = frame["y"].to_numpy()
    _, vel, acc = diff.differentiate(y, dt)
    if log.input_kind == "pressures":
        force = area * (frame["pa"].to_numpy() - frame["pb"].to_numpy())
        force_src = "A·(pa − pb)"
    else:
        force = frame["force"].to_numpy()
        force_src = "logged force"
    if filter_force:
        force = diff.smooth(force, dt)
    sl = slice(edge, n - edge)
    out = {"t": frame["t"].to_numpy()[sl], "force": force[sl], "velocity": vel[sl],
           "acceleration": acc[sl]}
    out["friction"] = out["force"] - mass * out["acceleration"]
    truth = [k for k in _TRUTH if k in frame.columns]
    for k in truth:
        out[k] = frame[k].to_numpy()[sl]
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
        for k in ("t", *truth):
            out[k] = out[k][::decimate][keep]
    patterns = pd.DataFrame({k: out[k] for k in (*PATTERN_COLUMNS, *truth)}, copy=False)
    metadata = {
        "format": _FORMAT, "format_version": 1, "software_version": __version__,
        "source_log": str(shown_path(log.path)), "log_format": log.metadata.get("format"),
        "input": log.input_kind, "force_source": force_src,
        "columns_mapping": log.info.get("columns"), "units": log.info.get("units"),
        "method": method, "params": diff.params(), "filter_force": bool(filter_force),
        "mass_kg": mass, "mass_source": mass_src, "area_m2": area, "area_source": area_src,
        "sample_period_s": dt * decimate, "log_sample_period_s": dt,
        "decimate": decimate,
        "decimation": ("scipy.signal.decimate(ftype='fir', zero_phase=True) on force, "
                       "velocity, acceleration, friction; t and truth subsampled; "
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
            "friction": "N", **{k: ("N" if k == "true_friction" else "m/s") for k in truth}},
    }
    return Patterns(frame=patterns, metadata=metadata)


def _cell(value: Any) -> Any:
    """A cell as the user wrote it (plain float, not ``np.float64(nan)``)."""
    return float(value) if isinstance(value, np.floating) else value


def read_patterns(path: str | os.PathLike[str], *,
                  required: tuple[str, ...] = PATTERN_COLUMNS[1:]) -> Patterns:
    """Read a patterns file (CSV or Parquet) and its ``PATTERNS.json`` (if present).

    Parameters
    ----------
    path : path-like
        The patterns file.
    required : tuple of str
        Columns that must be present (default: all of `PATTERN_COLUMNS` but ``t``; training
        needs only ``force``, ``velocity`` and ``friction``).

    Raises
    ------
    InputError
        Missing file or column, non-numeric or non-finite value (naming the line), too few rows.
    """
    p = Path(path)
    if p.is_dir():
        raise InputError(f"{p}: is a folder, expected a patterns file")
    if not p.is_file():
        raise InputError(f"{p}: file not found")
    if p.suffix.lower() == ".parquet":
        if importlib.util.find_spec("pyarrow") is None:
            raise InputError(f"{p}: reading Parquet needs the pyarrow package (not installed)")
        frame = pd.read_parquet(p)
    else:
        try:
            frame = pd.read_csv(p, engine="c", skip_blank_lines=False)
        except pd.errors.EmptyDataError:
            raise InputError(f"{p}: empty file (expected a patterns CSV)") from None
        except pd.errors.ParserError as exc:
            raise InputError(f"{p}: {str(exc).strip().splitlines()[-1]}") from None
        except UnicodeDecodeError:
            raise InputError(f"{p}: not a UTF-8 text CSV (expected a patterns CSV)") from None
    dup = [c for c in frame.columns if isinstance(c, str) and "." in c
           and c.rsplit(".", 1)[0] in frame.columns and c.rsplit(".", 1)[1].isdigit()]
    if dup:
        raise InputError(f"{p}: line 1: duplicate column name {dup[0].rsplit('.', 1)[0]!r}")
    missing = [c for c in required if c not in frame.columns]
    if missing:
        raise InputError(f"{p}: missing column {missing[0]!r} (a patterns file has "
                         f"{', '.join(PATTERN_COLUMNS)})")
    if len(frame) == 0:
        raise InputError(f"{p}: header only, no patterns")
    for col in frame.columns:
        if col not in (*PATTERN_COLUMNS, *_TRUTH):
            continue
        vals = pd.to_numeric(frame[col], errors="coerce").to_numpy(dtype=float)
        bad = np.flatnonzero(~np.isfinite(vals))
        if bad.size:
            raise InputError(f"{p}: line {bad[0] + 2}: column {col!r}: "
                             f"{_cell(frame[col].iloc[bad[0]])!r} is not a finite number")
        frame[col] = vals
    side = sidecar_json(p)
    try:
        metadata = read_json(side) if side.is_file() else {}
    except UnicodeDecodeError:
        raise InputError(f"{side}: not a UTF-8 JSON file (the patterns' settings)") from None
    return Patterns(frame=frame, metadata=metadata if isinstance(metadata, dict) else {})
