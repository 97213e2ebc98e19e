"""Private fast CSV reader and writer for float tables (numba-compiled, GIL released).

Writer: pandas' ``to_csv`` and ``np.savetxt`` format about 1–3 million numbers per second;
this writer formats ~50 million per second per thread (ten digits of text built eight at a
time in 64-bit words). Numbers are written with 10 significant digits, like ``'%.10g'`` (fixed
notation for exponents −5…9, scientific otherwise, trailing zeros removed); a value read back
is within 5e-10 relative of the original (the last digit may differ from C's correctly
rounded ``%.10g`` in rare half-way cases). Ten digits, not the shortest round-trip repr: the
patterns are filtered, differentiated measurements whose noise is at the 1e-3…1e-6 relative
level, so 5e-10 is far below anything downstream (training, baselines) can see, and the
fixed width is ~2x cheaper to produce than a shortest-repr search.

Reader: a plain line (``1.5,-2e-3,...``) is taken by a fast path that works on 64-bit words
(SWAR): digits are found and converted eight at a time, fields that are not read are skipped
by counting delimiters eight bytes a step, lines are counted the same way. Anything else
(quotes, spaces, empty cells, missing-value words, wrong field counts, the file's last bytes)
goes through the general byte-at-a-time path. Both paths convert with Clinger's exact fast
path (mantissa ≤ 2^53, |exponent| ≤ 22) and otherwise the Eisel–Lemire algorithm, so every
number of up to 19 significant digits is correctly rounded (what Python's ``float()`` gives);
beyond 19 digits the dropped ones can only decide between two neighbours, within 1 ulp.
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
_POW10_U64 = np.array([10**k for k in range(20)], dtype=np.uint64)
_POW10_FLOAT = np.array([float(f"1e{k}") for k in range(-349, 350)], dtype=np.float64)


def _format_rows(values: np.ndarray, out: np.ndarray, pow10: np.ndarray,
                 pow10f: np.ndarray) -> int:  # pragma: no cover - compiled
    """Format a 2-D float64 array into ``out`` (uint8), comma-separated rows; return the length."""
    n, k = values.shape
    pos = 0
    sc = np.zeros(32, dtype=np.uint8)  # scratch: the digits of one number, as text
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
            # (floor(e2·log10 2) as (e2·78913) >> 18, exact for |e2| < 2^11; x is normal here)
            e2 = np.int64((_float_bits(x) >> np.uint64(52)) & np.uint64(0x7FF)) - 1023
            e = (e2 * 78913) >> 18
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
            # the ten digits as text, most significant first, in two words kept in
            # registers: bytes 0-7 in `ta`, 8-9 in `tb`
            hi = mi // np.uint64(100000000)
            raw = _eight_digits(mi - hi * np.uint64(100000000))
            text = raw + np.uint64(0x3030303030303030)
            ta = (np.uint64(48) + hi // np.uint64(10)) | (
                (np.uint64(48) + hi % np.uint64(10)) << np.uint64(8)) | (text << np.uint64(16))
            tb = text >> np.uint64(48)
            # significant digits: strip the trailing zeros (the zero bytes at raw's top)
            if raw != 0:
                nd = _SIG - (np.int64(_leading_zeros(raw)) >> 3)
            else:
                nd = 2 if hi % np.uint64(10) != 0 else 1
            if 0 <= e < _SIG:  # ddd.ddd: all ten digits, then the fraction one byte on
                _store_u64(out, pos, ta)
                _store_u64(out, pos + 8, tb)
                if nd > e + 1:
                    out[pos + e + 1] = 46  # '.'
                    sh = e + 1  # the text from digit sh on: shift the 80-bit pair by sh bytes
                    if sh < 8:
                        lo = (ta >> np.uint64(8 * sh)) | (tb << np.uint64(64 - 8 * sh))
                        hi8 = tb >> np.uint64(8 * sh)
                    else:
                        lo = tb >> np.uint64(8 * (sh - 8))
                        hi8 = np.uint64(0)
                    _store_u64(out, pos + sh + 1, lo)
                    _store_u64(out, pos + sh + 9, hi8)
                    pos += nd + 1
                else:
                    pos += e + 1
            elif -4 <= e < 0:  # 0.000ddd
                _store_u64(out, pos, np.uint64(0x3030303030302E30))  # '0.000000'
                z = pos + 1 - e
                _store_u64(out, z, ta)
                _store_u64(out, z + 8, tb)
                pos = z + nd
            else:
                _store_u64(sc, 0, ta)
                _store_u64(sc, 8, tb)
                out[pos] = sc[0]
                pos += 1
                if nd > 1:
                    out[pos] = 46
                    pos += 1
                    for d in range(1, nd):
                        out[pos] = sc[d]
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

        _install_helpers()
        _compiled = numba.njit(cache=True, nogil=True)(_format_rows)
    return _compiled


def _format_block(values: np.ndarray, out: np.ndarray | None = None) -> memoryview:
    """The text of ``values``' rows, formatted into ``out`` (reused) or a new buffer."""
    # (+32: the formatter stores eight bytes at a time past a field's end)
    size = values.shape[0] * (values.shape[1] * _MAX_FIELD + 1) + 32
    if out is None or out.size < size:
        out = np.empty(size, dtype=np.uint8)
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
            buf = None
            for block in blocks:
                text = _format_block(block, buf)
                fh.write(text)
                buf = text.obj
            return
        # a ring of 2 x workers text buffers, reused: block i is formatted into buffer
        # i mod ring once block i - ring has been written (fresh pages cost the kernel a
        # fault and a zeroing each, ~20 % of the formatting itself)
        from collections import deque

        ring = 2 * workers
        size = min(block_rows, arr.shape[0]) * (arr.shape[1] * _MAX_FIELD + 1) + 32
        buffers = [np.empty(size, dtype=np.uint8) for _ in range(min(ring, len(blocks)))]
        pending: deque = deque()
        with ThreadPoolExecutor(max_workers=workers) as pool:
            for i, block in enumerate(blocks):
                if len(pending) == ring:
                    fh.write(pending.popleft().result())
                pending.append(pool.submit(_format_block, block, buffers[i % ring]))
            while pending:
                fh.write(pending.popleft().result())


# ---------------------------------------------------------------------------------------------
# Reader: comma-separated numbers, optional double quotes and whitespace around fields, CR LF
# or LF line ends. Compiled with numba; the GIL is released so blocks of lines parse in threads.

_OK, _E_FIELDS, _E_NUMBER, _E_QUOTE = 0, 1, 2, 3


def _scan_number(buf: np.ndarray, i: int, end: int, pow10f: np.ndarray
                 ) -> tuple[float, int]:  # pragma: no cover - compiled
    """The longest decimal number at ``buf[i:end]``: ``(value, index after it)``; the index is
    ``i`` when no number starts there.
    """
    start = i
    neg = False
    if i < end and (buf[i] == 45 or buf[i] == 43):  # '-' '+'
        neg = buf[i] == 45
        i += 1
    mant = np.uint64(0)
    nd = 0  # significant digits taken into mant
    exp10 = 0
    seen = False
    truncated = False
    while i < end and 48 <= buf[i] <= 57:
        seen = True
        d = buf[i] - 48
        if nd < 19:
            if nd > 0 or d != 0:
                mant = mant * np.uint64(10) + np.uint64(d)
                nd += 1
        else:
            exp10 += 1
            truncated |= d != 0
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
            else:
                truncated |= d != 0
            i += 1
    if not seen:
        return 0.0, start
    if i < end and (buf[i] == 101 or buf[i] == 69):  # 'e' 'E'
        j = i + 1
        eneg = False
        if j < end and (buf[j] == 45 or buf[j] == 43):
            eneg = buf[j] == 45
            j += 1
        if j < end and 48 <= buf[j] <= 57:  # else the number ends before the 'e'
            e = 0
            while j < end and 48 <= buf[j] <= 57:
                if e < 100000:
                    e = e * 10 + (buf[j] - 48)
                j += 1
            exp10 += -e if eneg else e
            i = j
    x = _to_double(mant, exp10, truncated, pow10f)
    return (-x if neg else x), i


def _parse_number(buf: np.ndarray, i: int, end: int, pow10f: np.ndarray
                  ) -> tuple[float, bool]:  # pragma: no cover - compiled
    """The float in ``buf[i:end]`` (already trimmed); ``(nan, True)`` for an empty field or a
    missing-value word (nan, na, n/a, null, none), ``(0, False)`` for anything else that is
    not a number.
    """
    if i >= end:
        return math.nan, True
    x, stop = _scan_number(buf, i, end, pow10f)
    if stop == end:
        return x, True
    if stop != i:
        return 0.0, False
    neg = False
    if buf[i] == 45 or buf[i] == 43:
        neg = buf[i] == 45
        i += 1
    # words: nan, inf, infinity, na, n/a, null, none (any case)
    n = end - i
    if n > 8 or n < 2:
        return 0.0, False
    w = np.zeros(8, dtype=np.uint8)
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
            c = out_col[field] if field < n_fields else -1
            done = False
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
                if c >= 0:  # fast path: a plain number read in one pass
                    x, stop = _scan_number(buf, pos, end, pow10f)
                    if stop > pos:
                        q = stop
                        while q < end and (buf[q] == 32 or buf[q] == 9 or buf[q] == 13):
                            q += 1
                        if q >= end or buf[q] == 44 or buf[q] == 10:
                            out[row0 + row, c] = x
                            pos = q
                            done = True
                if not done:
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
            if c >= 0 and not done:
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


# --- word-at-a-time helpers (SWAR: eight bytes per 64-bit operation) -------------------------
_ONES = 0x0101010101010101
_HIGH = 0x8080808080808080
_LOW7 = 0x7F7F7F7F7F7F7F7F


def _intrinsics():
    """Unaligned little-endian 64-bit load/store on a uint8 array (numba intrinsics)."""
    from llvmlite import ir
    from numba import types
    from numba.extending import intrinsic

    @intrinsic
    def load_u64(typingctx, arr, idx):  # pragma: no cover - compiled
        def codegen(context, builder, signature, args):
            a = context.make_array(signature.args[0])(context, builder, args[0])
            ptr = builder.bitcast(builder.gep(a.data, [args[1]]), ir.IntType(64).as_pointer())
            return builder.load(ptr, align=1)

        return types.uint64(arr, idx), codegen

    @intrinsic
    def store_u64(typingctx, arr, idx, val):  # pragma: no cover - compiled
        def codegen(context, builder, signature, args):
            a = context.make_array(signature.args[0])(context, builder, args[0])
            ptr = builder.bitcast(builder.gep(a.data, [args[1]]), ir.IntType(64).as_pointer())
            builder.store(args[2], ptr, align=1)
            return context.get_dummy_value()

        return types.void(arr, idx, types.uint64), codegen

    @intrinsic
    def mul_u128(typingctx, a, b):  # pragma: no cover - compiled
        def codegen(context, builder, signature, args):
            wide = ir.IntType(128)
            p = builder.mul(builder.zext(args[0], wide), builder.zext(args[1], wide))
            lo = builder.trunc(p, ir.IntType(64))
            hi = builder.trunc(builder.lshr(p, ir.Constant(wide, 64)), ir.IntType(64))
            return context.make_tuple(builder, signature.return_type, [hi, lo])

        return types.UniTuple(types.uint64, 2)(types.uint64, types.uint64), codegen

    @intrinsic
    def bits_to_float(typingctx, x):  # pragma: no cover - compiled
        def codegen(context, builder, signature, args):
            return builder.bitcast(args[0], ir.DoubleType())

        return types.float64(types.uint64), codegen

    @intrinsic
    def float_bits(typingctx, x):  # pragma: no cover - compiled
        def codegen(context, builder, signature, args):
            return builder.bitcast(args[0], ir.IntType(64))

        return types.uint64(types.float64), codegen

    return load_u64, store_u64, mul_u128, bits_to_float, float_bits


def _mul_u128(a, b):  # pragma: no cover - replaced by the intrinsic when compiled
    p = int(a) * int(b)
    return np.uint64(p >> 64), np.uint64(p & (2**64 - 1))


def _float_bits(x):  # pragma: no cover - replaced by the intrinsic when compiled
    return np.array([x], dtype=np.float64).view(np.uint64)[0]


def _bits_to_float(x):  # pragma: no cover - replaced by the intrinsic when compiled
    return float(np.array([x], dtype=np.uint64).view(np.float64)[0])


def _powers_of_five_128() -> np.ndarray:
    """5**q for q = −342 … 308 as 128-bit normalised mantissas (high, low words), truncated
    (q ≥ 0) or rounded up (q < 0): the table of the Eisel–Lemire algorithm (Lemire, "Number
    parsing at a gigabyte per second", 2021; the fast_float library's generator).
    """
    out = []
    for q in range(-342, 309):
        if q < 0:
            p5 = 5**-q
            z = p5.bit_length()  # 2**(z-1) < p5 < 2**z
            if q >= -27:
                c = 2 ** (z + 127) // p5 + 1
            else:
                c = 2 ** (2 * z + 128) // p5 + 1
                while c >= 1 << 128:
                    c //= 2
        else:
            c = 5**q
            while c < 1 << 127:
                c *= 2
            while c >= 1 << 128:
                c //= 2
        out += [c >> 64, c & (2**64 - 1)]
    return np.array(out, dtype=np.uint64)


_POW5_128 = _powers_of_five_128()


def _eisel_lemire(w, q):  # pragma: no cover - compiled
    """The double nearest to ``w``·10^``q`` (``w`` > 0 exact, at most 19 digits), correctly
    rounded (ties to even), subnormals, zero and infinity included — the Eisel–Lemire
    algorithm; its 128-bit product needs no fallback for such ``w`` (Mushtak & Lemire,
    "Fast number parsing without fallback", 2023).
    """
    if q < -342:
        return 0.0
    if q > 308:
        return math.inf
    lz = np.int64(_leading_zeros(w))
    w = w << np.uint64(lz)
    k = 2 * (q + 342)
    hi, lo = _mul_u128(w, _POW5_128[k])
    if (hi & np.uint64(0x1FF)) == np.uint64(0x1FF):
        hi2, _ = _mul_u128(w, _POW5_128[k + 1])
        lo = lo + hi2
        if hi2 > lo:
            hi += np.uint64(1)
    upper = np.int64(hi >> np.uint64(63))
    shift = np.uint64(upper + 9)
    mant = hi >> shift
    p2 = (((152170 + 65536) * q) >> 16) + 63 + upper - lz + 1023
    if p2 <= 0:  # subnormal
        if 1 - p2 >= 64:
            return 0.0
        mant = mant >> np.uint64(1 - p2)
        mant += mant & np.uint64(1)
        mant = mant >> np.uint64(1)
        p2 = 0 if mant < np.uint64(1 << 52) else 1
        return _bits_to_float(mant | (np.uint64(p2) << np.uint64(52)))
    if (lo <= np.uint64(1) and -4 <= q <= 23 and (mant & np.uint64(3)) == np.uint64(1)
            and (mant << shift) == hi):
        mant &= ~np.uint64(1)  # exactly half-way: round to even
    mant += mant & np.uint64(1)
    mant = mant >> np.uint64(1)
    if mant >= np.uint64(1 << 53):
        mant = np.uint64(1 << 52)
        p2 += 1
    mant &= ~np.uint64(1 << 52)
    if p2 >= 0x7FF:
        return math.inf
    return _bits_to_float(mant | (np.uint64(p2) << np.uint64(52)))


def _to_double(mant, exp10, truncated, pow10f):  # pragma: no cover - compiled
    """``mant``·10^``exp10`` correctly rounded: Clinger's exact fast path when it applies
    (``mant`` ≤ 2^53, |exp10| ≤ 22), else Eisel–Lemire. ``truncated``: digits beyond the 19
    in ``mant`` were dropped (and not all zero); the result is then that of ``mant`` or
    ``mant + 1`` — correctly rounded unless the two differ, and within 1 ulp always.
    """
    if mant == np.uint64(0):
        return 0.0
    if not truncated and mant <= np.uint64(9007199254740992) and -22 <= exp10 <= 22:
        x = float(mant)
        if exp10 > 0:
            return x * pow10f[exp10 + 349]
        if exp10 < 0:
            return x / pow10f[-exp10 + 349]
        return x
    return _eisel_lemire(mant, exp10)


def _load_u64(buf, i):  # pragma: no cover - replaced by the intrinsic when compiled
    return np.uint64(int.from_bytes(bytes(buf[i:i + 8]), "little"))


def _store_u64(out, i, val):  # pragma: no cover - replaced by the intrinsic when compiled
    out[i:i + 8] = np.frombuffer(int(val).to_bytes(8, "little"), dtype=np.uint8)


def _trailing_zeros(x):  # pragma: no cover - replaced by numba's intrinsic when compiled
    return (int(x) & -int(x)).bit_length() - 1


def _leading_zeros(x):  # pragma: no cover - replaced by numba's intrinsic when compiled
    return 64 - int(x).bit_length()


def _eight_digits(n):  # pragma: no cover - compiled
    """The eight decimal digits of ``n`` < 10⁸ as bytes 0…9 of a word, most significant in
    the lowest byte (so that a little-endian store writes them in reading order).
    """
    merged = (n // np.uint64(10000)) | ((n % np.uint64(10000)) << np.uint64(32))
    div100 = ((merged * np.uint64(10486)) >> np.uint64(20)) & np.uint64(0x0000007F0000007F)
    merged = div100 | ((merged - div100 * np.uint64(100)) << np.uint64(16))
    div10 = ((merged * np.uint64(103)) >> np.uint64(10)) & np.uint64(0x000F000F000F000F)
    return div10 | ((merged - div10 * np.uint64(10)) << np.uint64(8))


def _zero_bytes(x):  # pragma: no cover - compiled
    """High bit set in every zero byte of ``x`` (exact: no false positives)."""
    low7 = np.uint64(_LOW7)
    return ~(((x & low7) + low7) | x) & np.uint64(_HIGH)


def _non_digits(w):  # pragma: no cover - compiled
    """High bit set in every byte of ``w`` that is not an ASCII digit."""
    x = w & np.uint64(_LOW7)
    above = x + np.uint64(0x4646464646464646)  # ≥ 0x80 where x ≥ ':'
    below = ~(x + np.uint64(0x5050505050505050))  # ≥ 0x80 where x < '0'
    return (above | below | w) & np.uint64(_HIGH)


def _digits_value(w, k):  # pragma: no cover - compiled
    """The integer written by the first ``k`` (1…8) bytes of ``w``, all ASCII digits."""
    v = (w - np.uint64(0x3030303030303030)) << np.uint64(8 * (8 - k))
    v = v * np.uint64(10) + (v >> np.uint64(8))
    mask = np.uint64(0x000000FF000000FF)
    return ((v & mask) * np.uint64(0x000F424000000064)
            + ((v >> np.uint64(16)) & mask) * np.uint64(0x0000271000000001)) >> np.uint64(32)


def _scan_plain_number(buf, i, pow10f):  # pragma: no cover - compiled
    """`_scan_number` for the common forms (``-12.5``, ``6.2e-07``: at most 19 digits, an
    exponent of at most 3 digits), eight digits per step, at least 32 bytes before the end
    of ``buf``; ``(value, stop)`` with ``stop == -1`` where the general scanner must decide
    (no number, or another form).
    """
    neg = buf[i] == 45
    if neg:
        i += 1
    mant = np.uint64(0)
    nd = 0
    while True:  # integer digits
        w = _load_u64(buf, i)
        nond = _non_digits(w)
        k = 8 if nond == 0 else np.int64(_trailing_zeros(nond)) >> 3
        if k:
            mant = mant * np.uint64(_POW10_U64[k]) + _digits_value(w, k)
            nd += k
            i += k
        if k < 8 or nd > 19:
            break
    exp10 = 0
    if buf[i] == 46:  # '.'
        i += 1
        while True:
            w = _load_u64(buf, i)
            nond = _non_digits(w)
            k = 8 if nond == 0 else np.int64(_trailing_zeros(nond)) >> 3
            if k:
                mant = mant * np.uint64(_POW10_U64[k]) + _digits_value(w, k)
                nd += k
                exp10 -= k
                i += k
            if k < 8 or nd > 19:
                break
    if nd == 0 or nd > 19:
        return 0.0, -1
    c = buf[i]
    if c == 101 or c == 69:  # 'e' 'E'
        j = i + 1
        eneg = buf[j] == 45
        if eneg or buf[j] == 43:
            j += 1
        e = 0
        m = 0
        while m < 4 and 48 <= buf[j] <= 57:
            e = e * 10 + (buf[j] - 48)
            j += 1
            m += 1
        if m == 0 or m == 4:
            return 0.0, -1
        exp10 += -e if eneg else e
        i = j
    x = _to_double(mant, exp10, False, pow10f)
    return (-x if neg else x), i


def _gather_high_bits(x):  # pragma: no cover - compiled
    """The high bit of each byte of ``x`` as an 8-bit mask (bit k: byte k)."""
    return (((x >> np.uint64(7)) & np.uint64(_ONES)) * np.uint64(0x0102040810204080)
            ) >> np.uint64(56)


def _skip_fields(buf, pos, m):  # pragma: no cover - compiled
    """Index of the ``m``-th field delimiter (',' or LF) from ``pos``, eight bytes a step, or
    −1 when a LF comes before it (a short line) or the scan nears the end of ``buf``.
    """
    comma = np.uint64(0x2C2C2C2C2C2C2C2C)
    lf = np.uint64(0x0A0A0A0A0A0A0A0A)
    ones = np.uint64(_ONES)
    while pos + 8 <= buf.size:
        x = _load_u64(buf, pos)
        lz = _zero_bytes(x ^ lf)
        d = lz | _zero_bytes(x ^ comma)
        c = np.int64(((d >> np.uint64(7)) * ones) >> np.uint64(56))  # delimiters here
        if c >= m:
            for _ in range(m - 1):
                d &= d - np.uint64(1)
            p = np.int64(_trailing_zeros(d)) >> 3
            if lz & ((np.uint64(1) << np.uint64(8 * p)) - np.uint64(1)):
                return -1
            return pos + p
        if lz:
            return -1
        m -= c
        pos += 8
    return -1


def _parse_plain(buf: np.ndarray, start: int, end: int, n_fields: int, out_col: np.ndarray,
                 out: np.ndarray, row0: int, pow10f: np.ndarray
                 ) -> tuple[int, int]:  # pragma: no cover - compiled
    """Fast path for plain lines (``1.5,-2e3,...`` with LF or CR LF): parse lines from
    ``start`` until one is not plain; return ``(rows parsed, offset of that line)``.

    ``buf[end - 1]`` must be a newline (the scans need no bounds check before it). Lines
    closer than 64 bytes to the end of ``buf`` are left to the general path (the scans read
    eight bytes at a time).
    """
    pos = start
    row = 0
    last = n_fields - 1
    safe = buf.size - 64
    skip_run = np.zeros(n_fields, dtype=np.int64)  # fields not read from f on
    for f in range(n_fields - 1, -1, -1):
        if out_col[f] < 0:
            skip_run[f] = 1 + (skip_run[f + 1] if f + 1 < n_fields else 0)
    while pos < end:
        line = pos
        f = 0
        while f < n_fields:
            if pos > safe:
                return row, line
            c = out_col[f]
            if c >= 0:
                x, stop = _scan_plain_number(buf, pos, pow10f)
                if stop < 0:
                    x, stop = _scan_number(buf, pos, end, pow10f)
                    if stop == pos:
                        return row, line
                pos = stop
                out[row0 + row, c] = x
                if buf[pos] == 13 and f == last:  # CR LF
                    pos += 1
            else:
                r = skip_run[f]
                pos = _skip_fields(buf, pos, r)
                f += r - 1
                if pos < 0:
                    return row, line
            if buf[pos] != (44 if f < last else 10):
                return row, line
            pos += 1
            f += 1
        row += 1
    return row, pos


def _parse_fast(buf: np.ndarray, start: int, end: int, n_fields: int, out_col: np.ndarray,
                out: np.ndarray, row0: int, pow10f: np.ndarray
                ) -> tuple[int, int, int, int, int, int]:  # pragma: no cover - compiled
    """`_parse_block`'s result, taking plain lines by `_parse_plain` and every other line
    (quotes, spaces, empty cells, words, wrong field counts, a last line without newline) by
    `_parse_block`.
    """
    lim = end
    while lim > start and buf[lim - 1] != 10:
        lim -= 1
    pos = start
    row = 0
    while pos < end:
        if pos < lim:
            done, pos = _parse_plain(buf, pos, lim, n_fields, out_col, out, row0 + row, pow10f)
            row += done
            if pos >= end:
                break
        nl = pos
        while nl < end and buf[nl] != 10:
            nl += 1
        stop = nl + 1 if nl < end else end
        done, code, erow, field, a, b = _parse_block(buf, pos, stop, n_fields, out_col, out,
                                                     row0 + row, pow10f)
        if code != _OK:
            return row + erow, code, row + erow, field, a, b
        row += done
        pos = stop
    return row, _OK, 0, 0, 0, 0


def _count_lines(buf: np.ndarray, start: int, end: int) -> int:  # pragma: no cover - compiled
    """Lines in ``buf[start:end]`` (a last line without newline counts), eight bytes a step."""
    n = np.uint64(0)
    lf = np.uint64(0x0A0A0A0A0A0A0A0A)
    ones = np.uint64(_ONES)
    i = start
    while i + 8 <= end:
        hit = _zero_bytes(_load_u64(buf, i) ^ lf) >> np.uint64(7)  # one bit per LF byte
        n += (hit * ones) >> np.uint64(56)  # their sum, in the top byte
        i += 8
    while i < end:
        n += np.uint64(buf[i] == 10)
        i += 1
    if end > start and buf[end - 1] != 10:
        n += np.uint64(1)
    return int(n)


_readers = None
_helpers = False


def _install_helpers() -> None:
    """Compile the word-at-a-time helpers shared by the reader and the writer (once)."""
    global _helpers
    if _helpers:
        return
    import numba
    from numba.cpython.unsafe.numbers import leading_zeros, trailing_zeros

    glob = globals()
    (glob["_load_u64"], glob["_store_u64"], glob["_mul_u128"], glob["_bits_to_float"],
     glob["_float_bits"]) = _intrinsics()
    glob["_trailing_zeros"] = trailing_zeros
    glob["_leading_zeros"] = leading_zeros
    for name in ("_zero_bytes", "_non_digits", "_digits_value", "_scan_plain_number",
                 "_gather_high_bits", "_skip_fields", "_eight_digits", "_eisel_lemire",
                 "_to_double"):
        glob[name] = numba.njit(cache=True, nogil=True, inline="always")(glob[name])
    _helpers = True


def _reader_kernels():
    global _readers
    if _readers is None:
        import numba

        _install_helpers()
        glob = _parse_block.__globals__
        glob["_scan_number"] = numba.njit(cache=True, nogil=True)(_scan_number)
        glob["_parse_number"] = numba.njit(cache=True, nogil=True)(_parse_number)
        glob["_parse_block"] = numba.njit(cache=True, nogil=True)(_parse_block)
        glob["_parse_plain"] = numba.njit(cache=True, nogil=True)(_parse_plain)
        _readers = (numba.njit(cache=True, nogil=True)(_parse_fast),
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
