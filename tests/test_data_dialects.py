"""CSV dialects: what valid comma-delimited CSV may look like is accepted and read exactly like
the plain file, by every command that reads a log (`prepare`, `identify`, the rig's
`read_log_file`); ambiguous files (other delimiters, decimal commas) are refused with exit 2
and one line naming the file, the line and the delimiter detected."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from _synthlog import make_log

from frictionnet.cli import main
from frictionnet.data import read_log


@pytest.fixture(scope="module")
def plain(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[str]]:
    path = tmp_path_factory.mktemp("plain") / "LOG.csv"
    make_log(path, n=600)
    return path, path.read_text().splitlines()


def _join(lines: list[str], nl: str = "\n") -> str:
    return nl.join(lines) + nl


def _fields(line: str) -> list[str]:
    return line.split(",")


# each transforms the plain file's lines into the text of an equivalent file
DIALECTS: dict[str, Callable[[list[str]], str | bytes]] = {
    "spaces-after-commas": lambda ls: _join([", ".join(_fields(x)) for x in ls]),
    "spaces-around-fields": lambda ls: _join([" , ".join(f"  {f} " for f in _fields(x))
                                              for x in ls]),
    "tabs-around-fields": lambda ls: _join([",".join(f"\t{f}\t" for f in _fields(x))
                                            for x in ls]),
    "quoted-header": lambda ls: _join([",".join(f'"{f}"' for f in _fields(ls[0])), *ls[1:]]),
    "quoted-everything": lambda ls: _join([",".join(f'"{f}"' for f in _fields(x)) for x in ls]),
    "quoted-with-spaces": lambda ls: _join([", ".join(f' "{f}" ' for f in _fields(x))
                                            for x in ls]),
    "utf8-bom": lambda ls: b"\xef\xbb\xbf" + _join(ls).encode(),
    "crlf": lambda ls: _join(ls, "\r\n"),
    "blank-trailing-lines": lambda ls: _join(ls) + "\n\n\n",
    "crlf-blank-trailing-lines": lambda ls: _join(ls, "\r\n") + "\r\n\r\n",
    "no-final-newline": lambda ls: "\n".join(ls),
    "bom-crlf-quoted-spaces": lambda ls: b"\xef\xbb\xbf" + _join(
        [", ".join(f'"{f}"' for f in _fields(x)) for x in ls], "\r\n").encode(),
    "explicit-plus-and-exponents": lambda ls: _join([ls[0], *[",".join(
        (f"+{float(f):.12e}" if float(f) >= 0 else f"{float(f):.12E}") for f in _fields(x))
        for x in ls[1:]]]),
    "cr-only": lambda ls: _join(ls, "\r"),
    "cr-only-blank-trailing-lines": lambda ls: _join(ls, "\r") + "\r\r",
    "header-over-128-KiB": lambda ls: _join([ls[0] + ",note_" + "x" * 200_000,
                                             *[x + ",0" for x in ls[1:]]]),
    "comment-lines": lambda ls: _join(["# logged by rig 7", "#", "# units: SI", *ls]),
    "bom-comment-lines-crlf": lambda ls: b"\xef\xbb\xbf" + _join(
        ["# a data logger's preamble", *ls], "\r\n").encode(),
    "numpy-savetxt-header": lambda ls: _join(["# " + ls[0], *ls[1:]]),
    "extra-text-columns": lambda ls: _join([ls[0] + ",note,operator", *[
        x + ',"ok, fine",  J. Doe ' for x in ls[1:]]]),
}


@pytest.mark.parametrize("name", list(DIALECTS))
def test_dialect_reads_like_the_plain_file(tmp_path: Path, plain, name: str,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    src, lines = plain
    text = DIALECTS[name](lines)
    path = tmp_path / "LOG.csv"
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    (tmp_path / "LOG.json").write_bytes(src.with_suffix(".json").read_bytes())
    ref = read_log(src).frame
    got = read_log(path).frame
    assert list(got.columns) == list(ref.columns)
    # the '%.12e' rewrite rounds; every other dialect carries the same digits
    tol = 1e-11 if name == "explicit-plus-and-exponents" else 1e-15
    np.testing.assert_allclose(got.to_numpy(), ref.to_numpy(), rtol=tol, atol=0)
    out = tmp_path / "P.csv"
    assert main(["prepare", str(path), "--out", str(out), "--no-plot"]) == 0
    assert out.is_file()


def _semicolon_decimal_comma(ls: list[str]) -> str:
    return _join([x.replace(",", ";").replace(".", ",") for x in ls])


def _tabs(ls: list[str]) -> str:
    return _join([x.replace(",", "\t") for x in ls])


def _pipes(ls: list[str]) -> str:
    return _join([x.replace(",", "|") for x in ls])


def _decimal_commas_in_comma_file(ls: list[str]) -> str:
    row = _fields(ls[3])
    row[1] = row[1].replace(".", ",")
    return _join([*ls[:3], ",".join(row), *ls[4:]])


def _quoted_decimal_comma(ls: list[str]) -> str:
    row = _fields(ls[5])
    row[2] = '"' + row[2].replace(".", ",") + '"'
    return _join([*ls[:5], ",".join(row), *ls[6:]])


def _semicolon_inside_row(ls: list[str]) -> str:
    row = _fields(ls[8])
    row[2] = row[2] + ";" + row[3]
    return _join([*ls[:8], ",".join(row[:3] + row[4:]) + ",0", *ls[9:]])


def _unbalanced_quote(ls: list[str]) -> str:
    row = _fields(ls[10])
    row[1] = '"' + row[1]
    return _join([*ls[:10], ",".join(row), *ls[11:]])


def _text_after_quote(ls: list[str]) -> str:
    row = _fields(ls[12])
    row[1] = '"' + row[1] + '"x'
    return _join([*ls[:12], ",".join(row), *ls[13:]])


def _latin1_header(ls: list[str]) -> bytes:
    return ("t,y,pa,pb,true_friction,true_v\u00e9\n".encode("latin-1")
            + _join(ls[1:]).encode())


REFUSED = [
    ("semicolons-decimal-commas", _semicolon_decimal_comma, ["line 1", "semicolon", "';'"]),
    ("tabs", _tabs, ["line 1", "tab-delimited", "'\\t'"]),
    ("pipes", _pipes, ["line 1", "vertical bar", "'|'"]),
    ("decimal-commas", _decimal_commas_in_comma_file, ["line 4", "7 fields", "decimal comma"]),
    ("quoted-decimal-comma", _quoted_decimal_comma, ["line 6", "column 'pa'", "decimal comma"]),
    ("semicolon-in-row", _semicolon_inside_row, ["line 9", "column 'pa'", "semicolon"]),
    ("unbalanced-quote", _unbalanced_quote, ["line 11", "column 'y'", "quote"]),
    ("text-after-quote", _text_after_quote, ["line 13", "column 'y'", "quote"]),
    ("not-utf8-header", _latin1_header, ["line 1", "UTF-8"]),
]


@pytest.mark.parametrize(("make", "needles"), [r[1:] for r in REFUSED],
                         ids=[r[0] for r in REFUSED])
def test_ambiguous_dialect_is_refused(tmp_path: Path, plain, capsys: pytest.CaptureFixture[str],
                                      make, needles: list[str]) -> None:
    src, lines = plain
    path = tmp_path / "LOG.csv"
    text = make(lines)
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    (tmp_path / "LOG.json").write_bytes(src.with_suffix(".json").read_bytes())
    before = sorted(p.name for p in tmp_path.iterdir())
    status = main(["prepare", str(path), "--out", str(tmp_path / "P.csv")])
    err = capsys.readouterr().err
    assert status == 2, err
    lines_err = err.strip().splitlines()
    assert len(lines_err) == 1 and lines_err[0].startswith("frictionnet prepare: error: ")
    assert "Traceback" not in err and str(path) in err
    for needle in needles:
        assert needle in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_unused_columns_may_hold_text(tmp_path: Path, plain) -> None:
    """Only the mapped columns are parsed: a text column elsewhere is no error."""
    src, lines = plain
    path = tmp_path / "LOG.csv"
    path.write_text(_join([lines[0] + ",note", *[x + ',"ok, fine"' for x in lines[1:]]]))
    (tmp_path / "LOG.json").write_bytes(src.with_suffix(".json").read_bytes())
    np.testing.assert_array_equal(read_log(path).frame.to_numpy(),
                                  read_log(src).frame.to_numpy())


def test_numbers_are_read_as_python_parses_them(tmp_path: Path) -> None:
    """Any spelling of a number (17 digits, 10 digits, repr) reads bit for bit as float()."""
    rng = np.random.default_rng(7)
    vals = rng.normal(size=(4000, 3)) * 10.0 ** rng.integers(-12, 12, size=(4000, 3))
    t = np.arange(4000) * 1e-3
    texts = [[f"{v:.17g}" if k % 3 == 0 else f"{v:.10g}" if k % 3 == 1 else repr(float(v))
              for k, v in enumerate(row)] for row in vals]
    path = tmp_path / "nums.csv"
    path.write_text("t,y,force,true_v\n" + "".join(
        f"{float(ti)!r},{a},{b},{c}\n" for ti, (a, b, c) in zip(t, texts, strict=True)))
    expect = np.array([[float(x) for x in row] for row in texts])
    from frictionnet._csv import read_csv_file

    got = read_csv_file(path).columns({"y": "y", "force": "force", "true_v": "true_v"})
    np.testing.assert_array_equal(np.column_stack([got["y"], got["force"], got["true_v"]]),
                                  expect)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_mixed_lines_take_fast_and_general_paths(tmp_path: Path, plain, seed: int) -> None:
    """Any mixture of dialects line by line reads like the plain file (random lines quoted,
    spaced, CR LF; no final newline)."""
    src, lines = plain
    rng = np.random.default_rng(seed)
    out = [lines[0]]
    for x in lines[1:]:
        kind = rng.integers(0, 5)
        if kind == 1:
            x = ",".join(f'"{f}"' for f in _fields(x))
        elif kind == 2:
            x = " , ".join(_fields(x)) + " "
        elif kind == 3:
            x = x + "\r"
        out.append(x)
    path = tmp_path / "LOG.csv"
    path.write_text("\n".join(out))
    (tmp_path / "LOG.json").write_bytes(src.with_suffix(".json").read_bytes())
    np.testing.assert_array_equal(read_log(path).frame.to_numpy(),
                                  read_log(src).frame.to_numpy())


# ------------------------------------------------------------------ every command, one reader
@pytest.fixture(scope="module")
def sim_log(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[str]]:
    """An 8 s closed-loop log of a rig unlike the paper's (what identify needs), as written."""
    from frictionnet.params import CylinderParams, ValveParams
    from frictionnet.rig import RigConfig, simulate
    from frictionnet.trajectory import excitation_trajectory

    traj = excitation_trajectory(8.0, seed=1)
    cyl = CylinderParams(mass_kg=CylinderParams().mass_kg * 1.3, bulk_modulus_Pa=6.3e8)
    rig = RigConfig(cylinder=cyl, valve=ValveParams(ce_V=-0.75, cd_V=0.45),
                    controller_cylinder=CylinderParams(), controller_valve=ValveParams())
    log = simulate(rig, traj, seed=1)
    path = log.write(tmp_path_factory.mktemp("sim") / "LOG.csv")
    return path, path.read_text().splitlines()


READ_BY_ALL = ["spaces-after-commas", "spaces-around-fields", "quoted-with-spaces", "utf8-bom",
               "crlf", "cr-only", "cr-only-blank-trailing-lines", "header-over-128-KiB",
               "comment-lines", "bom-comment-lines-crlf", "numpy-savetxt-header",
               "extra-text-columns", "no-final-newline"]


@pytest.mark.parametrize("name", READ_BY_ALL)
def test_identify_and_the_rig_read_the_dialect(tmp_path: Path, sim_log, name: str) -> None:
    """`identify`'s read (`read_log` with the command, reference and fault columns) and the
    rig's `read_log_file` take every dialect `prepare` takes, and read it bit for bit like the
    plain file."""
    from frictionnet.data import EXTRA_COLUMNS, read_log
    from frictionnet.rig import LOG_COLUMNS, read_log_file

    src, lines = sim_log
    text = DIALECTS[name](lines)
    path = tmp_path / "LOG.csv"
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    (tmp_path / "LOG.json").write_bytes(src.with_suffix(".json").read_bytes())
    ref = read_log(src, extra=EXTRA_COLUMNS).frame
    got = read_log(path, extra=EXTRA_COLUMNS).frame
    assert {"uc", "u", "yd", "fault"} <= set(got.columns)
    assert got.equals(ref)
    back, plain = read_log_file(path).frame, read_log_file(src).frame
    assert back[list(LOG_COLUMNS)].equals(plain[list(LOG_COLUMNS)])


def test_identify_command_on_a_hostile_dialect(tmp_path: Path, sim_log) -> None:
    """The whole `identify` command on the log rewritten with a BOM, a comment preamble, a
    header line over 128 KiB, spaces after commas and CR-only line ends: the same twin, to
    the byte, as from the plain file."""
    src, lines = sim_log
    hostile = ["# exported by a data logger", lines[0] + ",note_" + "x" * 150_000,
               *[", ".join(x.split(",")) + ", 0" for x in lines[1:]]]
    path = tmp_path / "LOG.csv"
    path.write_bytes(b"\xef\xbb\xbf" + _join(hostile, "\r").encode())
    (tmp_path / "LOG.json").write_bytes(src.with_suffix(".json").read_bytes())
    args = ["--no-validate", "--no-refine", "-q"]
    assert main(["identify", str(src), "--out", str(tmp_path / "plain.toml"), *args]) == 0
    assert main(["identify", str(path), "--out", str(tmp_path / "hostile.toml"), *args]) == 0
    plain = (tmp_path / "plain.toml").read_text().replace(str(src), "LOG")
    assert (tmp_path / "hostile.toml").read_text().replace(str(path), "LOG") == plain
