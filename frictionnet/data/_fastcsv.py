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

__all__ = ["write_csv"]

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
            v = mi
            for d in range(_SIG - 1, -1, -1):
                q = v // np.uint64(10)
                digits[d] = np.uint8(v - q * np.uint64(10))
                v = q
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

    arr = np.ascontiguousarray(values, dtype=np.float64)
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
