"""Private fast CSV writer for float tables (numba-compiled number formatting).

pandas' ``to_csv`` and ``np.savetxt`` format about 1–3 million numbers per second, which
dominates the ``prepare`` path; this writer formats ~30 million per second. Numbers are written
with 10 significant digits, like ``'%.10g'`` (fixed notation for exponents −5…9, scientific
otherwise, trailing zeros removed); a value read back is within 5e-10 relative of the original
(the last digit may differ from C's correctly rounded ``%.10g`` in rare half-way cases).
"""

from __future__ import annotations

import math
import os

import numpy as np

__all__ = ["write_csv", "parse_numeric_csv"]

_SIG = 10  # significant digits
_MAX_FIELD = 26  # sign + 10 digits + point + up to 4 leading zeros + 'e-308' + separator, padded
_POW10_INT = np.array([10**k for k in range(_SIG + 1)], dtype=np.int64)
# 10**k for k = -349 … 349 (index k + 349), correctly rounded by Python's float parser
_POW10_FLOAT = np.array([float(f"1e{k}") for k in range(-349, 350)], dtype=np.float64)


def _format_rows(values: np.ndarray, out: np.ndarray, pow10: np.ndarray,
                 pow10f: np.ndarray) -> int:  # pragma: no cover - compiled
    """Format a 2-D float64 array into ``out`` (uint8), comma-separated rows; return the length."""
    n, k = values.shape
    pos = 0
    digits = np.empty(_SIG, dtype=np.uint8)
    for i in range(n):
        for j in range(k):
            x = values[i, j]
            if j > 0:
                out[pos] = 44  # ','
                pos += 1
            if x != x:
                out[pos] = 110  # 'nan'
                out[pos + 1] = 97
                out[pos + 2] = 110
                pos += 3
                continue
            if x < 0.0:
                out[pos] = 45  # '-'
                pos += 1
                x = -x
            if x == 0.0:
                out[pos] = 48
                pos += 1
                continue
            if x == math.inf:
                out[pos] = 105  # 'inf'
                out[pos + 1] = 110
                out[pos + 2] = 102
                pos += 3
                continue
            shift = 0
            if x < 1e-280:
                x = x * 1e100
                shift = -100
            elif x > 1e280:
                x = x * 1e-100
                shift = 100
            # decimal exponent from the binary one, then fixed up against the power table
            e = int(math.floor((math.frexp(x)[1] - 1) * 0.30102999566398120))
            if x >= pow10f[e + 350]:
                e += 1
            elif x < pow10f[e + 349]:
                e -= 1
            s = _SIG - 1 - e
            mi = np.uint64(x * pow10f[s + 349] + 0.5)
            if mi >= np.uint64(pow10[_SIG]):
                mi = np.uint64(pow10[_SIG - 1])
                e += 1
            e += shift
            # digits, most significant first; count significant ones (strip trailing zeros)
            nd = _SIG
            # two halves of five digits in 32-bit arithmetic (cheaper than 64-bit division)
            hi = np.uint32(mi // np.uint64(100000))
            lo = np.uint32(mi - np.uint64(hi) * np.uint64(100000))
            for d in range(4, -1, -1):
                q = lo // np.uint32(10)
                digits[d + 5] = np.uint8(lo - q * np.uint32(10))
                lo = q
                q = hi // np.uint32(10)
                digits[d] = np.uint8(hi - q * np.uint32(10))
                hi = q
            while nd > 1 and digits[nd - 1] == 0:
                nd -= 1
            if -4 <= e < _SIG:
                if e >= 0:
                    for d in range(e + 1):
                        out[pos] = 48 + (digits[d] if d < nd else 0)
                        pos += 1
                    if nd > e + 1:
                        out[pos] = 46  # '.'
                        pos += 1
                        for d in range(e + 1, nd):
                            out[pos] = 48 + digits[d]
                            pos += 1
                else:
                    out[pos] = 48
                    out[pos + 1] = 46
                    pos += 2
                    for _ in range(-e - 1):
                        out[pos] = 48
                        pos += 1
                    for d in range(nd):
                        out[pos] = 48 + digits[d]
                        pos += 1
            else:
                out[pos] = 48 + digits[0]
                pos += 1
                if nd > 1:
                    out[pos] = 46
                    pos += 1
                    for d in range(1, nd):
                        out[pos] = 48 + digits[d]
                        pos += 1
                out[pos] = 101  # 'e'
                pos += 1
                if e < 0:
                    out[pos] = 45
                    e = -e
                else:
                    out[pos] = 43
                pos += 1
                if e >= 100:
                    out[pos] = 48 + e // 100
                    pos += 1
                out[pos] = 48 + (e // 10) % 10
                out[pos + 1] = 48 + e % 10
                pos += 2
        out[pos] = 10  # '\n'
        pos += 1
    return pos


_compiled = None


def _kernel():
    global _compiled
    if _compiled is None:
        import numba

        _compiled = numba.njit(cache=True, nogil=True)(_format_rows)
    return _compiled


def _format_block(values: np.ndarray) -> memoryview:
    out = np.empty(values.shape[0] * (values.shape[1] * _MAX_FIELD + 1), dtype=np.uint8)
    n = _kernel()(values, out, _POW10_INT, _POW10_FLOAT)
    return memoryview(out)[:n]


def write_csv(path: str | os.PathLike[str], header: list[str], values: np.ndarray,
              *, block_rows: int = 32_768, threads: int | None = None) -> None:
    """Write a header line and the rows of a 2-D float array as CSV.

    Parameters
    ----------
    path : path-like
        Destination (the caller makes it atomic).
    header : list of str
        Column names (written as they are; they must not contain commas).
    values : ndarray, shape (n_rows, len(header))
        The numbers.
    block_rows : int
        Rows formatted per block (bounds the memory of the text buffers).
    threads : int, optional
        Blocks formatted concurrently (the compiled kernel releases the GIL); default: the
        number of CPUs, at most 4.
    """
    from concurrent.futures import ThreadPoolExecutor

    arr = np.asarray(values, dtype=np.float64)
    if not (arr.flags.c_contiguous or arr.flags.f_contiguous):
        arr = np.ascontiguousarray(arr)
    if arr.ndim != 2 or arr.shape[1] != len(header):
        raise ValueError("values must be 2-D with one column per header name")
    blocks = [arr[s:s + block_rows] for s in range(0, arr.shape[0], block_rows)]
    workers = threads or min(4, os.cpu_count() or 1)
    _kernel()
    with open(path, "wb") as fh:
        fh.write((",".join(header) + "\n").encode())
        if workers <= 1 or len(blocks) <= 1:
            for block in blocks:
                fh.write(_format_block(block))
            return
        with ThreadPoolExecutor(max_workers=workers) as pool:
            for text in pool.map(_format_block, blocks):
                fh.write(text)


# ---------------------------------------------------------------------------------------------
# Reader: comma-separated numbers, optional double quotes and whitespace around fields, CR LF
# or LF line ends. Compiled with numba; the GIL is released so blocks of lines parse in threads.

_OK, _E_FIELDS, _E_NUMBER, _E_QUOTE = 0, 1, 2, 3


def _parse_number(buf: np.ndarray, i: int, end: int, pow10f: np.ndarray
                  ) -> tuple[float, bool]:  # pragma: no cover - compiled
    """The float in ``buf[i:end]`` (already trimmed); ``(nan, True)`` for an empty field or a
    missing-value word (nan, na, n/a, null, none), ``(0, False)`` for anything else that is
    not a number.
    """
    if i >= end:
        return math.nan, True
    neg = False
    c = buf[i]
    if c == 45 or c == 43:  # '-' '+'
        neg = c == 45
        i += 1
        if i >= end:
            return 0.0, False
    mant = np.uint64(0)
    nd = 0  # significant digits taken into mant
    exp10 = 0
    seen = False
    while i < end and 48 <= buf[i] <= 57:
        seen = True
        d = buf[i] - 48
        if nd < 19:
            if nd > 0 or d != 0:
                mant = mant * np.uint64(10) + np.uint64(d)
                nd += 1
        else:
            exp10 += 1
        i += 1
    if i < end and buf[i] == 46:  # '.'
        i += 1
        while i < end and 48 <= buf[i] <= 57:
            seen = True
            d = buf[i] - 48
            if nd < 19:
                if nd > 0 or d != 0:
                    mant = mant * np.uint64(10) + np.uint64(d)
                    nd += 1
                exp10 -= 1
            i += 1
    if not seen:
        # words: nan, inf, infinity, na, n/a, null, none (any case)
        n = end - i
        w = np.zeros(8, dtype=np.uint8)
        if n > 8:
            return 0.0, False
        for k in range(n):
            ch = buf[i + k]
            if 65 <= ch <= 90:
                ch += 32
            w[k] = ch
        if n == 3 and w[0] == 110 and w[1] == 97 and w[2] == 110:  # nan
            return math.nan, True
        if (n == 3 and w[0] == 105 and w[1] == 110 and w[2] == 102) or (
                n == 8 and w[0] == 105 and w[1] == 110 and w[2] == 102 and w[3] == 105
                and w[4] == 110 and w[5] == 105 and w[6] == 116 and w[7] == 121):
            return (-math.inf if neg else math.inf), True
        if not neg and ((n == 2 and w[0] == 110 and w[1] == 97)
                        or (n == 3 and w[0] == 110 and w[1] == 47 and w[2] == 97)
                        or (n == 4 and w[0] == 110 and w[1] == 117 and w[2] == 108
                            and w[3] == 108)
                        or (n == 4 and w[0] == 110 and w[1] == 111 and w[2] == 110
                            and w[3] == 101)):
            return math.nan, True
        return 0.0, False
    if i < end and (buf[i] == 101 or buf[i] == 69):  # 'e' 'E'
        i += 1
        eneg = False
        if i < end and (buf[i] == 45 or buf[i] == 43):
            eneg = buf[i] == 45
            i += 1
        if i >= end or not (48 <= buf[i] <= 57):
            return 0.0, False
        e = 0
        while i < end and 48 <= buf[i] <= 57:
            if e < 100000:
                e = e * 10 + (buf[i] - 48)
            i += 1
        exp10 += -e if eneg else e
    if i != end:
        return 0.0, False
    x = float(mant)
    if mant == np.uint64(0):
        x = 0.0
    elif exp10 != 0:
        # exact powers of ten up to 1e22: one correctly rounded operation when mant ≤ 2^53
        # (Clinger's fast path); beyond, the error stays within 2 ulp
        if 0 < exp10 <= 22:
            x = x * pow10f[exp10 + 349]
        elif -22 <= exp10 < 0:
            x = x / pow10f[-exp10 + 349]
        elif exp10 > 0:
            if exp10 + nd > 330:
                x = math.inf
            else:
                x = x * pow10f[22 + 349] * pow10f[exp10 - 22 + 349]
        else:
            if exp10 + nd < -345:
                x = 0.0
            elif exp10 < -300:
                x = x / pow10f[22 + 349] / pow10f[-exp10 - 22 + 349]
            else:
                x = x / pow10f[-exp10 + 349]
    return (-x if neg else x), True


def _parse_block(buf: np.ndarray, start: int, end: int, n_fields: int, out_col: np.ndarray,
                 out: np.ndarray, row0: int, pow10f: np.ndarray
                 ) -> tuple[int, int, int, int, int, int]:  # pragma: no cover - compiled
    """Parse the lines in ``buf[start:end]`` into ``out[row0:, :]``.

    ``out_col[f]`` is the output column of field ``f`` (−1: not read). Returns ``(rows, code,
    row, field, a, b)``: the rows parsed and, on an error, its code, the row (within the
    block), the field index (or the field count) and the byte range of the field.
    """
    pos = start
    row = 0
    while pos < end:
        field = 0
        while True:
            while pos < end and (buf[pos] == 32 or buf[pos] == 9):
                pos += 1
            if pos < end and buf[pos] == 34:  # '"'
                pos += 1
                a = pos
                while pos < end and buf[pos] != 34 and buf[pos] != 10:
                    pos += 1
                if pos >= end or buf[pos] != 34:
                    return row, _E_QUOTE, row, field, a - 1, pos
                b = pos
                pos += 1
                while pos < end and (buf[pos] == 32 or buf[pos] == 9 or buf[pos] == 13):
                    pos += 1
                if pos < end and buf[pos] != 44 and buf[pos] != 10:
                    return row, _E_QUOTE, row, field, a - 1, pos + 1
                while a < b and (buf[a] == 32 or buf[a] == 9):
                    a += 1
                while b > a and (buf[b - 1] == 32 or buf[b - 1] == 9):
                    b -= 1
            else:
                a = pos
                while pos < end and buf[pos] != 44 and buf[pos] != 10:
                    pos += 1
                b = pos
                while b > a and (buf[b - 1] == 32 or buf[b - 1] == 9 or buf[b - 1] == 13):
                    b -= 1
            if field >= n_fields:
                count = field + 1
                while pos < end and buf[pos] != 10:
                    if buf[pos] == 44:
                        count += 1
                    pos += 1
                return row, _E_FIELDS, row, count, a, b
            c = out_col[field]
            if c >= 0:
                val, ok = _parse_number(buf, a, b, pow10f)
                if not ok:
                    return row, _E_NUMBER, row, field, a, b
                out[row0 + row, c] = val
            field += 1
            if pos >= end or buf[pos] == 10:
                pos += 1
                break
            pos += 1
        for f in range(field, n_fields):
            c = out_col[f]
            if c >= 0:
                out[row0 + row, c] = math.nan
        row += 1
    return row, _OK, 0, 0, 0, 0


def _count_lines(buf: np.ndarray, start: int, end: int) -> int:  # pragma: no cover - compiled
    n = 0
    for i in range(start, end):
        n += buf[i] == 10  # branch-free: vectorised by LLVM
    if end > start and buf[end - 1] != 10:
        n += 1
    return n


_readers = None


def _reader_kernels():
    global _readers
    if _readers is None:
        import numba

        number = numba.njit(cache=True, nogil=True)(_parse_number)
        glob = _parse_block.__globals__
        glob["_parse_number"] = number
        _readers = (numba.njit(cache=True, nogil=True)(_parse_block),
                    numba.njit(cache=True, nogil=True)(_count_lines))
    return _readers


def parse_numeric_csv(buf: np.ndarray, start: int, n_fields: int, out_col: np.ndarray,
                      n_out: int, *, threads: int | None = None
                      ) -> tuple[np.ndarray, tuple[int, int, int, int, int] | None]:
    """Parse the data lines of a CSV buffer (after the header) into a float64 array.

    Parameters
    ----------
    buf : ndarray of uint8
        The whole file.
    start : int
        Offset of the first data line.
    n_fields : int
        Fields in the header.
    out_col : ndarray of int64, shape (n_fields,)
        Output column of each field, −1 for the fields not read.
    n_out : int
        Number of output columns.
    threads : int, optional
        Blocks parsed concurrently (default: CPUs, at most 4).

    Returns
    -------
    values : ndarray, shape (n_rows, n_out), Fortran order
        NaN for empty cells, missing-value words and fields missing from short lines.
    error : tuple or None
        ``(code, line_index, field, a, b)`` of the first error: code 1 too many fields
        (``field`` is then the line's field count), 2 not a number, 3 bad quoting;
        ``line_index`` counts data lines from 0, ``a:b`` is the field's byte range.
    """
    from concurrent.futures import ThreadPoolExecutor

    parse, count = _reader_kernels()
    end = buf.size
    workers = threads or min(4, os.cpu_count() or 1)
    n_blocks = workers if end - start > (1 << 22) else 1
    bounds = [start]
    for k in range(1, n_blocks):
        cut = start + (end - start) * k // n_blocks
        nl = int(np.argmax(buf[cut:cut + (1 << 20)] == 10)) if cut < end else 0
        if cut >= end or buf[cut + nl] != 10:
            continue
        bounds.append(max(bounds[-1], cut + nl + 1))
    bounds.append(end)
    spans = list(zip(bounds[:-1], bounds[1:], strict=True))
    if len(spans) > 1:
        with ThreadPoolExecutor(max_workers=len(spans)) as pool:
            counts = list(pool.map(lambda s: count(buf, s[0], s[1]), spans))
    else:
        counts = [count(buf, s, e) for s, e in spans]
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    out = np.empty((int(offsets[-1]), n_out), dtype=np.float64, order="F")

    def work(k: int) -> tuple[int, int, int, int, int, int]:
        s, e = spans[k]
        return parse(buf, s, e, n_fields, out_col, out, int(offsets[k]), _POW10_FLOAT)

    if len(spans) > 1:
        with ThreadPoolExecutor(max_workers=len(spans)) as pool:
            results = list(pool.map(work, range(len(spans))))
    else:
        results = [work(0)]
    for k, (_, code, row, field, a, b) in enumerate(results):
        if code != _OK:
            return out, (int(code), int(offsets[k]) + int(row), int(field), int(a), int(b))
    return out, None
