"""Simulation logs (SPEC §8): a DataFrame of samples plus a metadata dict, written as
``LOG.csv`` + ``LOG.json`` and read back bit-exact.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .._csv import read_csv_file, write_csv
from .._io import (
    LOG_FORMAT,
    LOG_FORMAT_VERSION,
    atomic_paths,
    json_default,
    read_json,
    sidecar_json,
)
from .._sidecar import check_sidecar
from ..errors import InputError

__all__ = ["SimulationLog", "read_log_file", "LOG_COLUMNS", "LOG_FORMAT", "LOG_FORMAT_VERSION"]

#: Column name -> SI unit, in file order.
LOG_COLUMNS: dict[str, str] = {
    "t": "s",
    "y": "m",
    "pa": "Pa",
    "pb": "Pa",
    "u": "V",
    "uc": "V",
    "yd": "m",
    "fault": "1",
    "friction_estimate": "N",
    "true_y": "m",
    "true_v": "m/s",
    "true_a": "m/s^2",
    "true_pa": "Pa",
    "true_pb": "Pa",
    "true_friction": "N",
}


def _plain(obj: Any) -> Any:
    """JSON-native copy (tuples become lists, NumPy scalars Python numbers)."""
    return json.loads(json.dumps(obj, default=json_default, allow_nan=False))


@dataclass(frozen=True, eq=False)
class SimulationLog:
    """One closed-loop run of the simulated rig.

    Attributes
    ----------
    frame : pandas.DataFrame
        One row per control period; columns `LOG_COLUMNS` (measured ``y``, ``pa``, ``pb`` are
        raw noisy sensor values; ``true_*`` the simulator's truth at the same instants).
    metadata : dict
        JSON-native settings: sample period, rig, valve, friction, sensors, controller,
        trajectory, seed, software version (layout in SPEC §8 / the shared contract).
    """

    frame: pd.DataFrame
    metadata: dict[str, Any]

    def __post_init__(self) -> None:
        object.__setattr__(self, "metadata", _plain(self.metadata))

    @property
    def sample_period_s(self) -> float:
        """Control / sample period ts [s]."""
        return float(self.metadata["sample_period_s"])

    def tracking_error_rms_m(self) -> float:
        """RMS of true position − desired position over the run [m]."""
        err = self.frame["true_y"].to_numpy() - self.frame["yd"].to_numpy()
        return float(np.sqrt(np.mean(err * err)))

    def write(self, csv_path: str | Path) -> Path:
        """Write ``csv_path`` and its JSON sidecar, both atomically (nothing left on failure).

        Returns
        -------
        Path
            The CSV path.
        """
        csv_path = Path(csv_path)
        json_path = sidecar_json(csv_path)
        if json_path == csv_path:
            raise InputError(f"{csv_path}: the log needs a .csv name (its metadata goes to .json)")
        text = json.dumps(self.metadata, indent=2, allow_nan=False) + "\n"
        with atomic_paths(csv_path, json_path) as (tmp_csv, tmp_json):
            write_csv(tmp_csv, self.frame)
            tmp_json.write_text(text)
        return csv_path


def read_log_file(path: str | Path) -> SimulationLog:
    """Read a log written by `SimulationLog.write` (CSV + JSON sidecar), bit-exact.

    The CSV goes through the toolkit's one CSV reader (the dialects of
    `frictionnet.data.read_log`: quotes, spaces, BOM, CR LF or CR line ends).

    Parameters
    ----------
    path : path-like
        The CSV file; its metadata is read from the ``.json`` beside it.

    Raises
    ------
    InputError
        Missing or unreadable file, wrong format, or a missing / non-numeric column (the
        message names the file and the column).
    """
    path = Path(path)
    meta = read_json(sidecar_json(path))
    if not isinstance(meta, dict) or meta.get("format") != LOG_FORMAT:
        raise InputError(f"{sidecar_json(path)}: not a {LOG_FORMAT} metadata file")
    if meta.get("format_version") != LOG_FORMAT_VERSION:
        raise InputError(f"{sidecar_json(path)}: format_version {meta.get('format_version')!r}"
                         f" not supported (expected {LOG_FORMAT_VERSION})")
    check_sidecar(meta, source=sidecar_json(path), expected=LOG_FORMAT,
                  what="the log's metadata")                # types and ranges, key by key
    table = read_csv_file(path, what="a CSV log")
    columns = meta.get("columns") or LOG_COLUMNS
    for name in columns:
        if name not in table.names:
            raise InputError(f"{path}: column {name!r} missing")
    frame = table.frame([c for c in table.names if c in columns])
    if "fault" in frame.columns:
        fault = frame["fault"].to_numpy()
        bad = ~np.isfinite(fault) | (fault != np.round(fault))
        if bad.any():
            i = int(np.argmax(bad))
            raise InputError(f"{path}: line {i + table.first_line}: column 'fault': "
                             f"{float(fault[i])!r} is not an integer flag")
        frame["fault"] = fault.astype(np.int64)
    return SimulationLog(frame=frame, metadata=meta)
