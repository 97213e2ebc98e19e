"""Private: Parquet tables (pyarrow), shared by every stage: the fast path for big records."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from ._csv import arrow_table
from .errors import InputError

__all__ = ["ParquetFile", "open_parquet", "write_parquet"]


def write_parquet(path: str | os.PathLike[str], frame: pd.DataFrame) -> None:
    """Write ``frame`` as Parquet (no index). Float columns are byte-stream-split and zstd
    compressed: measured values compress to about half the size of snappy's and write
    faster; nothing is lost. The caller makes the write atomic.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = arrow_table(frame)
    floats = {f.name: "BYTE_STREAM_SPLIT" for f in table.schema if pa.types.is_floating(f.type)}
    pq.write_table(table, path, compression="zstd", use_dictionary=False,
                   column_encoding=floats or None)


@dataclass(frozen=True)
class ParquetFile:
    """A Parquet file opened (its footer read): its column names; `frame` reads columns."""

    label: str
    names: tuple[str, ...]
    handle: Any

    def _read(self, columns: Sequence[str] | None) -> Any:
        if columns is not None:
            missing = [c for c in columns if c not in self.names]
            if missing:
                raise InputError(f"{self.label}: missing column {missing[0]!r}; columns in "
                                 f"the file: {', '.join(self.names)}")
        try:
            return self.handle.read(columns=None if columns is None else list(columns))
        except Exception as exc:  # pyarrow's ArrowInvalid and friends
            raise _unreadable(self.label, exc) from None

    def frame(self, columns: Sequence[str] | None = None) -> pd.DataFrame:
        """The columns (all when None) as a DataFrame; `InputError` for an unreadable file."""
        table = self._read(columns)
        try:
            return table.to_pandas()
        except Exception as exc:  # pyarrow's ArrowInvalid and friends
            raise _unreadable(self.label, exc) from None

    def float_arrays(self, columns: Sequence[str], *,
                     labels: Mapping[str, str] | None = None) -> dict[str, np.ndarray]:
        """The columns as float64 NumPy arrays (nulls as NaN), read straight from Arrow (no
        DataFrame; a float64 column without nulls in one chunk is not copied, and read-only).
        ``labels`` names columns in errors (default ``column 'NAME'``).

        Raises
        ------
        InputError
            A missing column, a column that is not numbers (integers, floats, booleans),
            an unreadable file.
        """
        import pyarrow as pa

        names = list(dict.fromkeys(columns))
        schema = self.handle.schema_arrow
        for name in names:
            typ = schema.field(name).type if name in self.names else None
            if typ is not None and not (pa.types.is_floating(typ) or pa.types.is_integer(typ)
                                        or pa.types.is_boolean(typ)):
                what = (labels or {}).get(name, f"column {name!r}")
                raise InputError(f"{self.label}: {what}: not a numeric column ({typ})")
        table = self._read(names)
        out: dict[str, np.ndarray] = {}
        for name in table.column_names:
            col = table.column(name)
            typ = col.type
            if typ != pa.float64():
                col = col.cast(pa.float64())
            out[name] = col.to_numpy()
        return out


def _unreadable(label: object, exc: Exception) -> InputError:
    """The one-line error for a file pyarrow cannot read as Parquet."""
    return InputError(f"{label}: not a readable Parquet file ({type(exc).__name__})")


def open_parquet(path: str | os.PathLike[str], *, what: str = "a Parquet file"
                 ) -> ParquetFile:
    """Open a Parquet file (see `ParquetFile`).

    Raises
    ------
    InputError
        Missing, unreadable or corrupt file, a pipe or device (`check_input_file`).
    """
    import pyarrow.parquet as pq

    from ._io import check_input_file

    p = check_input_file(path, what=what.removeprefix("a ").removeprefix("an "))
    try:
        handle = pq.ParquetFile(p)
    except FileNotFoundError:
        raise InputError(f"{p}: file not found") from None
    except OSError as exc:
        if exc.errno is not None:
            raise InputError(f"{p}: cannot read {what} ({exc.strerror})") from None
        raise _unreadable(p, exc) from None
    except Exception as exc:  # pyarrow's ArrowInvalid for a corrupt file
        raise _unreadable(p, exc) from None
    return ParquetFile(label=str(p), names=tuple(handle.schema_arrow.names), handle=handle)
