"""``fleet.parquet``: one row per log, read, merged and written atomically (pyarrow).

Merging keeps every earlier row and replaces those of the same (actuator, date): running a
manifest of new logs adds rows; rerunning a changed log replaces its row. The columns are
the union of all rows' (an identification parameter a log lacks is NaN); the identifying
and status columns come first.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import pandas as pd

from .._io import atomic_path
from ..errors import InputError

__all__ = ["read_table", "merge_rows", "write_table", "TABLE_FILE", "LEADING_COLUMNS",
           "TEXT_COLUMNS"]

TABLE_FILE = "fleet.parquet"
#: The first columns of the table, in this order.
LEADING_COLUMNS = ("actuator", "date", "status", "stage", "error", "log", "key", "seed",
                   "software_version", "friction_model")
#: Columns holding text (empty string, never NaN, when missing).
TEXT_COLUMNS = ("actuator", "date", "status", "stage", "error", "log", "key",
                "software_version", "friction_model", "identify_warning", "selected_model",
                "selected_kind", "best_baseline", "worker", "finished_at")


def read_table(path: str | os.PathLike[str]) -> pd.DataFrame | None:
    """The table at ``path``; None when it does not exist.

    Raises
    ------
    InputError
        A file that is not a fleet table (one line naming it).
    """
    p = Path(path)
    if not p.exists():
        return None
    try:
        df = pd.read_parquet(p)
    except Exception as exc:  # pyarrow raises several kinds for a corrupt file
        raise InputError(f"{p}: not a readable Parquet table ({' '.join(str(exc).split())[:200]}"
                         "); move it away to start a new fleet table") from None
    missing = [c for c in ("actuator", "date", "status", "key") if c not in df.columns]
    if missing:
        raise InputError(f"{p}: not a fleet table (no column {missing[0]!r})")
    return df


def _ordered(df: pd.DataFrame) -> pd.DataFrame:
    lead = [c for c in LEADING_COLUMNS if c in df.columns]
    rest = [c for c in df.columns if c not in lead]
    df = df[lead + rest]
    for c in TEXT_COLUMNS:
        if c in df.columns:
            df[c] = df[c].astype("object").where(df[c].notna(), "").astype(str)
    if "seed" in df.columns:
        df["seed"] = pd.to_numeric(df["seed"], errors="coerce").fillna(-1).astype("int64")
    return df.sort_values(["actuator", "date"], kind="stable").reset_index(drop=True)


def merge_rows(old: pd.DataFrame | None, rows: Iterable[Mapping[str, Any]]) -> pd.DataFrame:
    """``old`` with ``rows`` added, a row replacing an old one of the same actuator and date.

    Parameters
    ----------
    old : DataFrame or None
        The table so far.
    rows : iterable of mapping
        New rows (`run_log` results).

    Returns
    -------
    DataFrame
        Sorted by actuator, then date.
    """
    new = pd.DataFrame([dict(r) for r in rows])
    if old is None or old.empty:
        return _ordered(new) if not new.empty else new
    if new.empty:
        return _ordered(old.copy())
    key_new = set(zip(new["actuator"], new["date"], strict=True))
    keep = [(a, d) not in key_new for a, d in zip(old["actuator"], old["date"], strict=True)]
    parts = [df for df in (old[keep], new) if not df.empty]
    merged = pd.concat(parts, ignore_index=True, sort=False) if len(parts) > 1 else parts[0]
    return _ordered(merged)


def write_table(df: pd.DataFrame, path: str | os.PathLike[str]) -> Path:
    """Write ``df`` as Parquet, atomically (the old table stays until the new one is whole)."""
    p = Path(path)
    with atomic_path(p) as tmp:
        df.to_parquet(tmp, index=False, engine="pyarrow")
    return p
