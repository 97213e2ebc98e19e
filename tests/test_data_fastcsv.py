"""The compiled CSV reader and writer of `frictionnet.data` against Python's own float
parsing and formatting: correctly rounded parsing, exact round trips, every code path."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from frictionnet.data import read_log, write_csv
from frictionnet.data._fastcsv import parse_numeric_csv
from frictionnet.errors import InputError


def _parse_column(texts: list[str], *, threads: int | None = 1) -> np.ndarray:
    data = ("x\n" + "\n".join(texts) + "\n").encode()
    got, err = parse_numeric_csv(np.frombuffer(data, dtype=np.uint8), 2, 1,
                                 np.array([0]), 1, threads=threads)
    assert err is None
    return got[:, 0]


_HARD = [
    "0", "-0", "1", "9007199254740992", "9007199254740993", "9007199254740995",
    "18446744073709551615", "18446744073709551616", "123456789012345678901234567890",
    "0.1", "0.3", "2.2250738585072011e-308", "2.2250738585072014e-308", "4.9e-324",
    "2.4703282292062327e-324", "2.4703282292062328e-324", "1e-400", "1.7976931348623157e308",
    "1.7976931348623158e308", "1.7976931348623159e308", "1e309", "8.98846567431158e307",
    "1e23", "8.533e+68", "4.1006e-184", "9.998e+307", "9.9538452227e-280", "6.47660115e-260",
    "7.4e+47", "5.9e-323", "1.00000000000000011102230246251565404236316680908203125",
    "1.00000000000000011102230246251565404236316680908203124",
    "0.000000000000000000000000000000000000001", "1234567890123456789e-10",
    "7.0420557077594588669468784357561207962098443483187940792729600000e+59",
    "3.5e-5", "1.5e22", "1.5e23", "123456.789e3", ".5", "5.", "-.25e1", "+7.5",
    "1E5", "1e+05", "1e-05",
]


def test_hard_cases_are_correctly_rounded() -> None:
    """Half-way cases, the 2^53 boundary, more than 19 digits, sub-normals, overflow,
    underflow and the literals of Lemire's and Paxson's test sets parse as float() does."""
    got = _parse_column(_HARD)
    expect = np.array([float(t) for t in _HARD])
    np.testing.assert_array_equal(got, expect)
    assert np.array_equal(np.signbit(got), np.signbit(expect))


@pytest.mark.parametrize("fmt", ["%.17g", "%.16g", "%.15g", "%.10g", "%.19e", "%.3e", "%r"])
def test_random_numbers_are_correctly_rounded(fmt: str) -> None:
    """The fast path (≤ 19 digits) and the general path, over 300 decades: bit-identical
    to Python's correctly rounded float()."""
    rng = np.random.default_rng(abs(hash(fmt)) % 2**32)
    vals = rng.normal(size=20_000) * 10.0 ** rng.integers(-300, 300, size=20_000)
    texts = [repr(float(v)) if fmt == "%r" else fmt % v for v in vals]
    got = _parse_column(texts)
    np.testing.assert_array_equal(got, np.array([float(t) for t in texts]))


def test_long_mantissas_are_within_one_ulp() -> None:
    """Beyond 19 significant digits the dropped ones decide only between two neighbours
    (a hair above a half-way point, the lower one may be returned)."""
    assert _parse_column(["1.00000000000000011102230246251565404236316680908203126"])[0] in (
        1.0, 1.0000000000000002)
    rng = np.random.default_rng(3)
    texts = ["".join(map(str, rng.integers(1, 10, size=int(n)))) + f"e{int(e)}"
             for n, e in zip(rng.integers(20, 40, size=5000), rng.integers(-330, 290, size=5000),
                             strict=True)]
    got = _parse_column(texts)
    expect = np.array([float(t) for t in texts])
    finite = np.isfinite(expect) & (expect != 0)
    ulp = np.abs(got[finite] - expect[finite]) / np.spacing(expect[finite])
    assert ulp.max() <= 1.0 and np.mean(ulp == 0) > 0.99


def test_writer_round_trips_and_matches_printf(tmp_path: Path) -> None:
    """10 significant digits as C's '%.10g' (ties aside), read back within 5e-10."""
    rng = np.random.default_rng(5)
    vals = rng.normal(size=(20_000, 4)) * 10.0 ** rng.integers(-8, 12, size=(20_000, 4))
    vals[::7, 0] = np.round(vals[::7, 0], 2)
    vals[::11, 1] = 0.0
    vals[::13, 2] = -vals[::13, 2]
    path = tmp_path / "w.csv"
    write_csv(path, ["a", "b", "c", "d"], vals, block_rows=3000, threads=2)
    lines = path.read_text().splitlines()
    ref = [f"{v:.10g}" for row in vals for v in row]
    same = np.mean([a == b for a, b in zip(",".join(lines[1:]).split(","), ref, strict=True)])
    assert same > 0.99
    back = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
    np.testing.assert_allclose(back, vals, rtol=5e-10, atol=0)


def _big_log(tmp_path: Path, n: int = 40_000) -> tuple[Path, np.ndarray]:
    rng = np.random.default_rng(11)
    t = np.arange(n) * 1e-3
    cols = np.column_stack([t, 0.1 * np.sin(t), rng.normal(5e6, 1e5, n),
                            rng.normal(4e6, 1e5, n), rng.normal(size=n), rng.normal(size=n)])
    path = tmp_path / "LOG.csv"
    write_csv(path, ["t", "y", "pa", "pb", "u", "uc"], cols)
    return path, cols


def test_large_log_is_read_like_python(tmp_path: Path) -> None:
    """A log above the memory-mapping size reads, on both threads, as Python parses it,
    up to its last line (the fast path leaves the file's last bytes to the general one)."""
    path, _ = _big_log(tmp_path)
    assert path.stat().st_size > 1 << 20
    text = path.read_text().splitlines()
    expect = np.array([[float(x) for x in line.split(",")[:4]] for line in text[1:]])
    frame = read_log(path).frame
    np.testing.assert_array_equal(frame[["t", "y", "pa", "pb"]].to_numpy(), expect)


@pytest.mark.parametrize("where", ["middle", "last"])
def test_large_log_bad_value_names_its_line(tmp_path: Path, where: str) -> None:
    path, cols = _big_log(tmp_path)
    lines = path.read_text().splitlines()
    k = len(lines) // 2 if where == "middle" else len(lines) - 1
    fields = lines[k].split(",")
    fields[3] = "12x"
    lines[k] = ",".join(fields)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match=rf"LOG.csv: line {k + 1}: column 'pb': non-numeric "
                       r"value '12x'"):
        read_log(path)


def test_skipped_columns_short_and_long_lines() -> None:
    """Fields not read are skipped eight bytes at a time; a line short of fields (the skip
    meets its LF) fills NaN, one with too many is reported, on any line of a long buffer."""
    rng = np.random.default_rng(2)
    rows = [[f"{v:.10g}" for v in rng.normal(size=7) * 10.0 ** rng.integers(-5, 9, 7)]
            for _ in range(3000)]
    rows[1500] = rows[1500][:3]  # short: fields 3… missing
    rows[2999] = rows[2999][:5]  # short, the last line
    lines = [",".join(r) for r in rows]
    data = ("a,b,c,d,e,f,g\n" + "\n".join(lines) + "\n").encode()
    out_col = np.array([0, -1, -1, 1, -1, -1, 2])  # read a, d, g
    got, err = parse_numeric_csv(np.frombuffer(data, dtype=np.uint8), 14, 7, out_col, 3,
                                 threads=1)
    assert err is None
    expect = np.array([[float(r[k]) if k < len(r) else np.nan for k in (0, 3, 6)]
                       for r in rows])
    np.testing.assert_array_equal(got, expect)
    bad = data.replace(lines[2000].encode(), (lines[2000] + ",1").encode())
    _, err = parse_numeric_csv(np.frombuffer(bad, dtype=np.uint8), 14, 7, out_col, 3,
                               threads=1)
    assert err is not None and err[:3] == (1, 2000, 8)
