"""The toolkit's one CSV reader and writer (pandas' C parser in, pyarrow out) against Python's
own float parsing: correctly rounded parsing, bit-exact round trips of patterns and logs, and
the messages of a bad file (the 1-based file line and the column)."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from frictionnet._csv import read_csv_file, write_csv
from frictionnet.data import Patterns, read_log, read_patterns
from frictionnet.errors import InputError
from frictionnet.rig import SimulationLog, read_log_file


def _parse_column(tmp_path: Path, texts: list[str]) -> np.ndarray:
    path = tmp_path / "x.csv"
    path.write_text("x\n" + "\n".join(texts) + "\n")
    return read_csv_file(path).columns({"x": "x"})["x"]


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


_HARD = [
    "0", "-0", "1", "9007199254740992", "9007199254740993", "9007199254740995",
    "18446744073709551615", "18446744073709551616", "123456789012345678901234567890",
    "0.1", "0.3", "2.2250738585072011e-308", "2.2250738585072014e-308", "4.9e-324",
    "2.4703282292062327e-324", "2.4703282292062328e-324", "1e-400", "1.7976931348623157e308",
    "1.7976931348623158e308", "1.7976931348623159e308", "1e309", "8.98846567431158e307",
    "1e23", "8.533e+68", "4.1006e-184", "9.998e+307", "9.9538452227e-280", "6.47660115e-260",
    "7.4e+47", "5.9e-323", "1.00000000000000011102230246251565404236316680908203125",
    "1.00000000000000011102230246251565404236316680908203124",
    "1.00000000000000011102230246251565404236316680908203126",
    "0.000000000000000000000000000000000000001", "1234567890123456789e-10",
    "7.0420557077594588669468784357561207962098443483187940792729600000e+59",
    "3.5e-5", "1.5e22", "1.5e23", "123456.789e3", ".5", "5.", "-.25e1", "+7.5",
    "1E5", "1e+05", "1e-05", "0.00000000000001953",
]


def test_hard_cases_are_correctly_rounded(tmp_path: Path) -> None:
    """Half-way cases, the 2^53 boundary, long mantissas, sub-normals, overflow, underflow
    and the literals of Lemire's and Paxson's test sets parse bit for bit as float() does."""
    got = _parse_column(tmp_path, _HARD)
    expect = np.array([float(t) for t in _HARD])
    np.testing.assert_array_equal(_bits(got), _bits(expect))


@pytest.mark.parametrize("fmt", ["%.17g", "%.16g", "%.15g", "%.10g", "%.19e", "%.3e", "%r",
                                 "%.30e"])
def test_random_numbers_are_correctly_rounded(tmp_path: Path, fmt: str) -> None:
    """Over 600 decades and any number of digits: bit-identical to Python's float()."""
    rng = np.random.default_rng(sum(map(ord, fmt)))
    vals = rng.normal(size=20_000) * 10.0 ** rng.integers(-300, 300, size=20_000)
    texts = [repr(float(v)) if fmt == "%r" else fmt % v for v in vals]
    got = _parse_column(tmp_path, texts)
    np.testing.assert_array_equal(_bits(got), _bits(np.array([float(t) for t in texts])))


def test_random_bit_patterns_round_trip(tmp_path: Path) -> None:
    """Every finite float64 (random bit patterns: all exponents, sub-normals, both zeros)
    written by the toolkit's writer comes back bit-exact."""
    rng = np.random.default_rng(4)
    bits = rng.integers(0, 2**64, size=60_000, dtype=np.uint64, endpoint=False)
    vals = bits.view(np.float64)
    vals = vals[np.isfinite(vals)].reshape(-1, 3)
    path = tmp_path / "bits.csv"
    write_csv(path, pd.DataFrame(vals, columns=["a", "b", "c"]))
    back = read_csv_file(path).columns({k: k for k in "abc"})
    np.testing.assert_array_equal(_bits(np.column_stack([back[k] for k in "abc"])),
                                  _bits(vals))


#: the hard cases of a round trip, all of them plausible patterns values: sub-normals, 1/3,
#: 0.1 + 0.2, the smallest sub-normal 2^-1074, 17-significant-digit values, negative zero
HARD_VALUES = np.array([
    1 / 3, 0.1 + 0.2, 2.0**-1074, -(2.0**-1074), 2.2250738585072014e-308,
    2.225073858507201e-308, 1.5e-310, -0.0, 0.0, 0.12345678901234568, 1.0000000000000002,
    9.999999999999998, 123.45678901234568, -987.65432109876547,
    struct.unpack("<d", struct.pack("<Q", 0x3FEFFFFFFFFFFFFF))[0], 1e-7, 2.0 / 3.0,
])
#: and the ends of the float64 range (in log columns no bound applies to)
HUGE_VALUES = np.array([1.7976931348623157e308, -1.7976931348623157e308, 2.0**53 + 2,
                        123456789.12345679, 1e23, -6.02214076e23, 299792458.0])


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_patterns_round_trip_is_bit_exact(tmp_path: Path, suffix: str) -> None:
    """`Patterns.write` → `read_patterns`, CSV and Parquet: every value, the hard ones
    included, bit-exact."""
    rng = np.random.default_rng(8)
    n = 400
    frame = pd.DataFrame({
        "t": np.arange(n) * 1e-3,
        "force": rng.normal(0, 300.0, n), "velocity": rng.normal(0, 0.1, n),
        "acceleration": rng.normal(0, 3.0, n), "friction": rng.normal(0, 200.0, n),
        "position": rng.normal(0, 0.1, n) / 3.0,
    })
    k = len(HARD_VALUES)
    for j, col in enumerate(["force", "velocity", "acceleration", "friction", "position"]):
        frame.loc[j: j + k - 1, col] = np.roll(HARD_VALUES, j)
    path = tmp_path / f"P{suffix}"
    Patterns(frame=frame, metadata={"format": "frictionnet-patterns"}).write(path)
    back = read_patterns(path).frame
    assert list(back.columns) == list(frame.columns)
    np.testing.assert_array_equal(_bits(back.to_numpy()), _bits(frame.to_numpy()))
    assert np.signbit(back["force"].to_numpy()[7])  # −0.0 stays negative
    # the patterns of a real prepare run too
    from _synthlog import make_log

    from frictionnet.data import prepare

    make_log(tmp_path / "LOG.csv", n=1200)
    made = prepare(tmp_path / "LOG.csv", tmp_path / f"Q{suffix}")
    np.testing.assert_array_equal(_bits(read_patterns(tmp_path / f"Q{suffix}").frame.to_numpy()),
                                  _bits(made.frame.to_numpy()))


def test_log_round_trip_is_bit_exact(tmp_path: Path) -> None:
    """`SimulationLog.write` → `read_log_file` and → `read_log`: bit-exact, the integer
    fault flag kept an integer."""
    from frictionnet.rig import paper_rig, simulate
    from frictionnet.trajectory import paper_trajectory

    traj = paper_trajectory()
    log = simulate(paper_rig(), traj, duration_s=0.5, seed=3)
    frame = log.frame.copy()
    for j, (col, values) in enumerate([("friction_estimate", [*HARD_VALUES, *HUGE_VALUES]),
                                       ("true_a", [*HUGE_VALUES, *HARD_VALUES]),
                                       ("u", HARD_VALUES)]):
        frame.loc[10 + j: 10 + j + len(values) - 1, col] = np.roll(values, j)
    hard = SimulationLog(frame=frame, metadata=log.metadata)
    path = hard.write(tmp_path / "LOG.csv")
    back = read_log_file(path)
    assert list(back.frame.columns) == list(frame.columns)
    assert back.frame["fault"].dtype == np.int64
    floats = [c for c in frame.columns if c != "fault"]
    np.testing.assert_array_equal(_bits(back.frame[floats].to_numpy()),
                                  _bits(frame[floats].to_numpy()))
    assert back.frame.equals(frame)
    data = read_log(path, extra=("u", "uc", "yd", "fault"))
    for col in ("t", "y", "pa", "pb", "uc", "yd", "true_friction"):
        np.testing.assert_array_equal(_bits(data.frame[col].to_numpy()),
                                      _bits(frame[col].to_numpy()))


def _big_log(tmp_path: Path, n: int = 40_000) -> tuple[Path, np.ndarray]:
    rng = np.random.default_rng(11)
    t = np.arange(n) * 1e-3
    cols = np.column_stack([t, 0.1 * np.sin(t), rng.normal(5e6, 1e5, n),
                            rng.normal(4e6, 1e5, n), rng.normal(size=n), rng.normal(size=n)])
    path = tmp_path / "LOG.csv"
    write_csv(path, pd.DataFrame(cols, columns=["t", "y", "pa", "pb", "u", "uc"]))
    return path, cols


def test_large_log_is_read_like_python(tmp_path: Path) -> None:
    """A 40 001-line log reads, up to its last line, as Python parses its text."""
    path, cols = _big_log(tmp_path)
    text = path.read_text().splitlines()
    assert text[0] == "t,y,pa,pb,u,uc"  # a plain header line
    expect = np.array([[float(x) for x in line.split(",")[:4]] for line in text[1:]])
    frame = read_log(path).frame
    np.testing.assert_array_equal(frame[["t", "y", "pa", "pb"]].to_numpy(), expect)
    np.testing.assert_array_equal(expect, cols[:, :4])


@pytest.mark.parametrize("where", ["first", "middle", "last"])
def test_large_log_bad_value_names_its_line(tmp_path: Path, where: str) -> None:
    path, _ = _big_log(tmp_path)
    lines = path.read_text().splitlines()
    k = {"first": 1, "middle": len(lines) // 2, "last": len(lines) - 1}[where]
    fields = lines[k].split(",")
    fields[3] = "12x"
    lines[k] = ",".join(fields)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match=rf"LOG.csv: line {k + 1}: column 'pb': non-numeric "
                       r"value '12x'$"):
        read_log(path)


@pytest.mark.parametrize("where", ["first", "middle", "last"])
def test_line_with_too_many_fields_is_named(tmp_path: Path, where: str) -> None:
    """pandas drops the extra field of the first line silently: the reader does not."""
    path, _ = _big_log(tmp_path, n=3000)
    lines = path.read_text().splitlines()
    k = {"first": 1, "middle": 1500, "last": len(lines) - 1}[where]
    lines[k] += ",1"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match=rf"LOG.csv: line {k + 1}: 7 fields, the header "
                       r"\(line 1\) has 6"):
        read_log(path)


def test_unread_columns_short_and_long_lines(tmp_path: Path) -> None:
    """Columns not asked for are not converted (text is fine there); a line short of fields
    gives NaN in the missing ones."""
    rng = np.random.default_rng(2)
    rows = [[f"{v:.10g}" for v in rng.normal(size=7) * 10.0 ** rng.integers(-5, 9, 7)]
            for _ in range(3000)]
    for r in rows[::3]:
        r[1] = "text, with a comma" if r is rows[0] else "note"
    rows[0][1] = '"text, with a comma"'
    rows[1500] = rows[1500][:3]  # short: fields 3… missing
    rows[2999] = rows[2999][:5]  # short, the last line
    path = tmp_path / "x.csv"
    path.write_text("a,b,c,d,e,f,g\n" + "\n".join(",".join(r) for r in rows) + "\n")
    got = read_csv_file(path).columns({"a": "a", "d": "d", "g": "g"})
    expect = np.array([[float(r[k]) if k < len(r) else np.nan for k in (0, 3, 6)]
                       for r in rows])
    np.testing.assert_array_equal(np.column_stack([got["a"], got["d"], got["g"]]), expect)


def test_writer_header_and_special_values(tmp_path: Path) -> None:
    """Plain header line (quoted only where a name needs it), nan/inf written and read back."""
    path = tmp_path / "w.csv"
    frame = pd.DataFrame({"a": [np.nan, np.inf, -np.inf, 1.0], "b,c": [1, 2, 3, 4]})
    write_csv(path, frame)
    lines = path.read_text().splitlines()
    assert lines[0] == 'a,"b,c"' and lines[1:] == ["nan,1", "inf,2", "-inf,3", "1,4"]
    back = read_csv_file(path).frame(["a", "b,c"])
    np.testing.assert_array_equal(back["a"].to_numpy(), frame["a"].to_numpy())
