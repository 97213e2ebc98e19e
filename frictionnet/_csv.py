"""Private: CSV tables of numbers, shared by every stage (Parquet: `frictionnet._parquet`).

Read with pandas' C parser (floats correctly rounded; the header is peeked at first, the data
parsed in one pass) and written with pyarrow (every float64 as its shortest round-trip repr),
so a table written and read back is bit-exact. Errors are one line naming the file and the
1-based file line or the column.
"""

from __future__ import annotations

import csv
import io
import os
import re
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .errors import InputError

__all__ = ["CsvFile", "read_csv_file", "write_csv", "arrow_table", "column_label"]

_BOM = b"\xef\xbb\xbf"
_DELIMITERS = ((";", "semicolon"), ("\t", "tab"), ("|", "vertical bar"))
_FIELDS_RE = re.compile(r"Expected (\d+) fields in line (\d+), saw (\d+)")


def _float_options() -> dict[str, str]:
    """Options that make pandas' C parser round every float correctly.

    From pandas 3.1 on its one converter does (``float_precision`` is deprecated); before,
    only the ``round_trip`` one does.
    """
    m = re.match(r"(\d+)\.(\d+)", pd.__version__)
    new = m is not None and (int(m.group(1)), int(m.group(2))) >= (3, 1)
    return {} if new else {"float_precision": "round_trip"}


_FLOAT_OPTIONS = _float_options()


def column_label(name: str, col: str) -> str:
    """``column 'src'``, with the canonical name when it differs: ``column 'qm_m' (y)``."""
    return f"column {col!r}" + (f" ({name})" if col != name else "")


def _line_at(data: bytes, pos: int) -> tuple[bytes, int]:
    """The line starting at ``pos`` (without its end: LF, CR LF or CR) and the next offset."""
    lf = data.find(b"\n", pos)
    stop = len(data) if lf < 0 else lf
    cr = data.find(b"\r", pos, stop)
    if cr >= 0:
        return data[pos:cr], cr + (2 if data[cr + 1:cr + 2] == b"\n" else 1)
    return data[pos:stop], stop + 1 if lf >= 0 else stop


def _unquote(name: str) -> str:
    name = name.strip()
    if len(name) >= 2 and name[0] == name[-1] == '"':
        name = name[1:-1].replace('""', '"').strip()
    return name


def _split(text: str) -> list[str]:
    """The fields of one CSV line, unquoted and stripped (pandas' tokenizer: no field size
    limit, unlike the csv module's 128 KiB).
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", pd.errors.ParserWarning)
        row = pd.read_csv(io.StringIO(text), engine="c", header=None, dtype=str,
                          keep_default_na=False, skipinitialspace=True, index_col=False)
    return [str(f).strip() for f in row.iloc[0]] if len(row) else [""]


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return "_" not in text


@dataclass(frozen=True)
class CsvFile:
    """A CSV file's header (the data are parsed by `frame` / `columns`, in one pass).

    Attributes
    ----------
    path : Path
        The file (named in every message).
    names : tuple of str
        Column names (unquoted, stripped).
    header_line : int
        1-based file line of the header (comment lines above it are skipped).
    skip : int
        Lines before the first data line.
    first_data : bytes or None
        The first data line (None: the file ends with the header).
    """

    path: Path
    names: tuple[str, ...]
    header_line: int
    skip: int
    first_data: bytes | None

    @property
    def label(self) -> str:
        """How messages name the file."""
        return str(self.path)

    @property
    def first_line(self) -> int:
        """1-based file line of the first data row."""
        return self.skip + 1

    def frame(self, floats: Sequence[str]) -> pd.DataFrame:
        """Every column, named as in the header; those in ``floats`` as float64 (NaN for an
        empty cell or a missing-value word), the others as pandas infers them. Blank lines
        at the end of the file are no rows.

        Raises
        ------
        InputError
            A line with more fields than the header, a misplaced double quote, a value in a
            ``floats`` column that is not a number; the message names the file line and
            the column.
        """
        where = {self.names.index(c): c for c in floats}
        return self._frame(where, {c: c for c in floats})

    def columns(self, used: Mapping[str, str]) -> dict[str, np.ndarray]:
        """The columns ``used`` (name -> source column) as float64 arrays (NaN for an empty
        cell, a missing-value word or a field missing from a short line); messages name a
        column ``column 'source' (name)``. Raises `InputError` as `frame`.
        """
        where = {self.names.index(col): col for col in used.values()}
        frame = self._frame(where, {col: name for name, col in used.items()})
        return {name: frame[col].to_numpy(dtype=np.float64) for name, col in used.items()}

    # ------------------------------------------------------------------ parsing
    def _read(self, dtype: Mapping[int, Any]) -> pd.DataFrame:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", pd.errors.ParserWarning)
            warnings.simplefilter("ignore", pd.errors.DtypeWarning)
            return pd.read_csv(self.path, engine="c", header=None,
                               names=range(len(self.names)), index_col=False,
                               skiprows=self.skip, skipinitialspace=True,
                               skip_blank_lines=False, encoding="utf-8",
                               encoding_errors="replace", dtype=dict(dtype), **_FLOAT_OPTIONS)

    def _frame(self, where: Mapping[int, str], shown: Mapping[str, str]) -> pd.DataFrame:
        n = len(self.names)
        first = self.first_data or b""
        if first.count(b",") >= n:  # more fields than names: pandas would drop the extra
            try:
                k = len(_split(first.decode("utf-8", "replace")))
            except pd.errors.ParserError:  # a quote opened there: said below
                k = n
            if k > n:
                self._raise_fields(self.first_line, k)
        try:
            frame = self._read({i: np.float64 for i in where})
        except pd.errors.ParserError as exc:
            self._raise_quote(None, shown)
            m = _FIELDS_RE.search(str(exc))
            if m:
                self._raise_fields(int(m.group(2)), int(m.group(3)))
            raise InputError(f"{self.label}: not a readable CSV file "
                             f"({str(exc).strip().splitlines()[-1]})") from None
        except (ValueError, TypeError, OverflowError) as exc:
            self._raise_value(where, shown)
            raise InputError(f"{self.label}: not a readable CSV file ({exc})"
                             .splitlines()[0]) from None
        frame.columns = list(self.names)
        if len(frame) and frame.iloc[-1].isna().all():  # blank lines at the end: no rows
            filled = np.flatnonzero(frame.notna().to_numpy().any(axis=1))
            frame = frame.iloc[:filled[-1] + 1 if filled.size else 0]
        return frame

    # ------------------------------------------------------------------ diagnosis
    def _lines(self) -> list[bytes]:
        """The file's lines (read again: only a bad file is diagnosed)."""
        try:
            return self.path.read_bytes().splitlines()
        except OSError:
            return []

    def _fields(self, line: bytes) -> list[str]:
        """The raw fields of a line as written (quotes kept) where a plain split holds."""
        text = line.decode("utf-8", "replace")
        raw = text.split(",")
        if len(raw) == len(self.names):
            return [f.strip() for f in raw]
        return _split(text)

    def _raise_fields(self, line: int, saw: int) -> None:
        raise InputError(f"{self.label}: line {line}: {saw} fields, the header (line "
                         f"{self.header_line}) has {len(self.names)} (a decimal comma splits a "
                         "number in two: this reader needs '.' as the decimal mark and ',' "
                         "between fields)")

    def _raise_quote(self, upto: int | None, shown: Mapping[str, str]) -> None:
        """Raise for the first line (up to file line ``upto``) with an odd number of double
        quotes: a quote opened and never closed.
        """
        lines = self._lines()
        stop = len(lines) if upto is None else min(upto, len(lines))
        for k in range(self.skip, stop):
            if lines[k].count(b'"') % 2:
                raw = lines[k].decode("utf-8", "replace").split(",")
                j = next(i for i, f in enumerate(raw) if f.count('"') % 2)
                col = self.names[min(j, len(self.names) - 1)]
                raise InputError(f"{self.label}: line {k + 1}: "
                                 f"{column_label(shown.get(col, col), col)}: unbalanced "
                                 f"double quote in {raw[j].strip()!r}")

    def _raise_value(self, where: Mapping[int, str], shown: Mapping[str, str]) -> None:
        """Raise for the first value of a ``where`` column that is not a number."""
        frame = self._read({i: object for i in where})
        best: tuple[int, int] | None = None
        for i in where:
            s = frame[i]
            text = s[s.notna()].astype(str).str.strip()
            num = pd.to_numeric(text, errors="coerce")
            bad = text.index[num.isna().to_numpy() & (text != "").to_numpy()]
            if len(bad) and (best is None or (int(bad[0]), i) < best):
                best = (int(bad[0]), i)
        if best is None:
            return
        row, i = best
        line = row + self.first_line
        self._raise_quote(line, shown)
        col = where[i]
        label = column_label(shown.get(col, col), col)
        fields = self._fields(self._lines()[line - 1])
        text = fields[i] if i < len(fields) else str(frame[i].iloc[row])
        if '"' in text:
            raise InputError(f"{self.label}: line {line}: {label}: misplaced double quote in "
                             f"{text!r} (a quoted field is \"...\" with only spaces around it)")
        text = _unquote(text)
        hint = ""
        for delim, word in _DELIMITERS:
            if delim in text:
                hint = f" (a {word} inside a field: this reader needs ',' between fields)"
                break
        else:
            if "," in text:
                hint = " (a decimal comma: this reader needs '.' as the decimal mark)"
        raise InputError(f"{self.label}: line {line}: {label}: non-numeric value "
                         f"{text!r}{hint}")


class _Peek:
    """The beginning of a file, read in chunks as far as the lines asked for."""

    def __init__(self, fh: Any) -> None:
        self.fh, self.buf, self.eof = fh, b"", False

    def line(self, pos: int) -> tuple[bytes, int]:
        """The whole line at ``pos`` (see `_line_at`), reading on as needed."""
        while True:
            lf = self.buf.find(b"\n", pos)
            cr = self.buf.find(b"\r", pos, lf if lf >= 0 else len(self.buf))
            if self.eof or lf >= 0 or 0 <= cr < len(self.buf) - 1:
                return _line_at(self.buf, pos)
            chunk = self.fh.read(1 << 16)
            self.eof = not chunk
            self.buf += chunk

    def blank_from(self, pos: int) -> bool:
        """Whether the file holds only whitespace from ``pos`` on."""
        if self.buf[pos:].strip():
            return False
        while chunk := self.fh.read(1 << 20):
            if chunk.strip():
                return False
        return True


def _header(label: str, peek: _Peek, what: str) -> tuple[list[str], int, int, bytes | None]:
    """``(names, header line, lines before the data, the first data line)``.

    Accepted: comma-delimited, names optionally double-quoted, whitespace around them, a
    UTF-8 byte-order mark, LF, CR LF or CR line ends, ``#`` comment lines above the header
    (the last one may be the header itself, as ``numpy.savetxt`` writes it). Refused with a
    hint: another delimiter.
    """
    peek.line(0)
    pos = len(_BOM) if peek.buf.startswith(_BOM) else 0
    line = 0
    comment: tuple[int, str] | None = None
    while True:
        raw, nxt = peek.line(pos)
        line += 1
        if not raw.strip() and peek.blank_from(pos):
            raise InputError(f"{label}: empty file (expected {what})")
        try:
            text = raw.decode("utf-8").strip("\r\n")
        except UnicodeDecodeError:
            raise InputError(f"{label}: line {line}: not a UTF-8 text header (expected "
                             f"{what})") from None
        if not text.lstrip().startswith("#"):
            break
        comment = (line, text.lstrip()[1:])
        pos = nxt
        if pos >= len(peek.buf) and peek.eof:
            raise InputError(f"{label}: only comment lines, no header (expected {what})")
    if any(ord(c) < 32 and c not in "\t" for c in text):
        raise InputError(f"{label}: line {line}: not a UTF-8 text header (control characters; "
                         f"expected {what})")
    if "," not in text:
        for delim, word in _DELIMITERS:
            if delim in text:
                raise InputError(
                    f"{label}: line {line}: the header is {word}-delimited ({delim!r}); this "
                    "reader needs comma-delimited CSV with '.' as the decimal mark (convert it, "
                    f"e.g. pandas.read_csv(path, sep={delim!r}, decimal=',').to_csv(out, "
                    "index=False))")
    try:
        names = _split(text)
    except pd.errors.ParserError:
        raise InputError(f"{label}: line {line}: unbalanced double quote in the header"
                         ) from None
    if not names or not any(names):
        raise InputError(f"{label}: line {line}: empty header (expected column names)")
    if comment is not None and all(_is_number(n) for n in names):
        # numbers under a commented header ('# t,y,pa,pb' from numpy.savetxt)
        try:
            commented = _split(comment[1])
        except pd.errors.ParserError:
            commented = []
        if len(commented) == len(names) and not any(_is_number(n) for n in commented):
            return commented, comment[0], line - 1, raw
    if nxt >= len(peek.buf) and peek.eof:
        return names, line, line, None
    return names, line, line, peek.line(nxt)[0]


def read_csv_file(path: str | os.PathLike[str], *, what: str = "a CSV log") -> CsvFile:
    """Check a CSV file and read its header (see `CsvFile`).

    Parameters
    ----------
    path : path-like
        A regular file (a pipe or device is refused: the file is read twice, header first).
    what : str
        What the file should be, for the messages (``"a CSV log"``).

    Raises
    ------
    InputError
        Missing, unreadable or empty file, a header that is not UTF-8 text, a delimiter
        other than the comma.
    """
    from ._io import check_input_file

    p = check_input_file(path)
    try:
        with open(p, "rb") as fh:
            names, header_line, skip, first = _header(str(p), _Peek(fh), what)
    except OSError as exc:
        raise InputError(f"{p}: cannot read {what} ({exc.strerror})") from None
    return CsvFile(path=p, names=tuple(names), header_line=header_line, skip=skip,
                   first_data=first)


def _header_text(names: Sequence[str]) -> bytes:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(names)
    return buf.getvalue().encode()


def arrow_table(frame: pd.DataFrame) -> Any:
    """The frame's columns as an Arrow table (NaN stays NaN, not a missing value)."""
    import pyarrow as pa

    return pa.Table.from_arrays([pa.array(frame[c].to_numpy()) for c in frame.columns],
                                names=[str(c) for c in frame.columns])


def write_csv(path: str | os.PathLike[str], frame: pd.DataFrame) -> None:
    """Write ``frame`` (numeric columns) as CSV: a header line, then one line per row, each
    float as its shortest round-trip repr (read back bit-exact; ``nan``, ``inf`` as such).

    The caller makes the write atomic.
    """
    import pyarrow.csv as pacsv

    table = arrow_table(frame)
    with open(path, "wb") as fh:
        fh.write(_header_text([str(c) for c in frame.columns]))
        pacsv.write_csv(table, fh, write_options=pacsv.WriteOptions(include_header=False))
