"""Bad inputs to ``prepare`` / ``fit-baseline``: exit 2, a one-line message naming the file and
the line (1-based file line, header = line 1) or column, and no output left behind."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from _synthlog import make_log

from frictionnet.cli import main


def _good(path: Path, n: int = 400) -> None:
    make_log(path, n=n)  # with its LOG.json: the mass and area come from the metadata


def _edit_cell(row: int, col: int, value: str) -> Callable[[Path], None]:
    """Write a good log, then replace data row ``row`` (0-based) column ``col``."""

    def make(path: Path) -> None:
        _good(path)
        lines = path.read_text().splitlines()
        parts = lines[row + 1].split(",")
        parts[col] = value
        lines[row + 1] = ",".join(parts)
        path.write_text("\n".join(lines) + "\n")

    return make


def _set_time(row: int, value_from: int) -> Callable[[Path], None]:
    def make(path: Path) -> None:
        _good(path)
        lines = path.read_text().splitlines()
        parts = lines[row + 1].split(",")
        parts[0] = lines[value_from + 1].split(",")[0]
        lines[row + 1] = ",".join(parts)
        path.write_text("\n".join(lines) + "\n")

    return make


def _irregular(path: Path) -> None:
    _good(path)
    lines = path.read_text().splitlines()
    parts = lines[101].split(",")
    parts[0] = repr(float(parts[0]) + 0.0004)
    lines[101] = ",".join(parts)
    path.write_text("\n".join(lines) + "\n")


def _text(content: str) -> Callable[[Path], None]:
    return lambda path: path.write_text(content)


def _drop_column(name: str) -> Callable[[Path], None]:
    def make(path: Path) -> None:
        import pandas as pd

        _good(path)
        pd.read_csv(path).drop(columns=[name]).to_csv(path, index=False)

    return make


def _with_sidecar(meta: str) -> Callable[[Path], None]:
    def make(path: Path) -> None:
        _good(path)
        path.with_suffix(".json").write_text(meta)

    return make


def _short_row(path: Path) -> None:
    _good(path)
    lines = path.read_text().splitlines()
    lines[7] = ",".join(lines[7].split(",")[:3])  # file line 8 lacks pb and the truth
    path.write_text("\n".join(lines) + "\n")


# (id, log maker, extra CLI args, substrings the message must contain)
CASES = [
    ("missing-column", _drop_column("pb"), [], ["missing column 'pb'"]),
    ("missing-mapped-column", _good, ["--column", "y=position"],
     ["missing column 'position'", "mapped from 'y'"]),
    ("unknown-canonical-name", _good, ["--column", "speed=y"], ["unknown column name 'speed'"]),
    ("bad-column-syntax", _good, ["--column", "y"], ["--column 'y'", "NAME=VALUE"]),
    ("non-numeric", _edit_cell(2, 1, "abc"), [], ["line 4", "column 'y'", "'abc'"]),
    ("nan", _edit_cell(5, 2, "nan"), [], ["line 7", "column 'pa'", "finite"]),
    ("empty-cell", _edit_cell(9, 3, ""), [], ["line 11", "column 'pb'", "finite"]),
    ("inf", _edit_cell(6, 1, "inf"), [], ["line 8", "column 'y'", "finite"]),
    ("time-backwards", _set_time(50, 40), [], ["line 52", "column 't'", "backwards"]),
    ("duplicate-stamp", _set_time(60, 59), [], ["line 62", "column 't'", "duplicate"]),
    ("irregular-sampling", _irregular, [], ["line 102", "column 't'", "irregular sampling"]),
    ("too-few-samples", lambda p: _good(p, n=30), [], ["30 samples", "too few"]),
    ("too-few-for-decimation", lambda p: _good(p, n=300), ["--decimate", "20"], ["too few"]),
    ("empty-file", _text(""), [], ["empty file"]),
    ("header-only", _text("t,y,pa,pb\n"), [], ["header only"]),
    ("short-row", _short_row, [], ["line 8", "column 'pb'"]),
    ("unknown-unit", _good, ["--unit", "y=furlong"], ["unknown unit 'furlong'", "column 'y'"]),
    ("wrong-dimension-unit", _good, ["--unit", "pa=mm"], ["unit 'mm'", "column 'pa'"]),
    ("unknown-unit-in-sidecar",
     _with_sidecar(json.dumps({"format": "frictionnet-log", "columns": {"y": "furlong"}})), [],
     ["LOG.json", "unknown unit 'furlong'", "column 'y'"]),
    ("invalid-sidecar", _with_sidecar("{not json"), [], ["LOG.json", "invalid JSON", "line 1"]),
    ("bad-window", _good, ["--method", "savgol", "--window", "40"], ["window", "odd"]),
    ("option-of-other-method", _good, ["--window", "41"], ["--window", "savgol"]),
    ("cutoff-above-nyquist", _good, ["--method", "butter-central", "--cutoff-hz", "600"],
     ["cutoff_hz", "Nyquist"]),
    ("unknown-method", _good, ["--method", "magic"], ["--method 'magic'"]),
    ("bad-mass", _good, ["--mass", "-1"], ["--mass", "plausible mass", "> 0"]),
    ("bad-output-extension", _good, ["OUT=PATTERNS.txt"], ["PATTERNS.txt", ".csv"]),
]


@pytest.mark.parametrize(("maker", "extra", "needles"), [c[1:] for c in CASES],
                         ids=[c[0] for c in CASES])
def test_prepare_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                           maker, extra, needles) -> None:
    log = tmp_path / "LOG.csv"
    maker(log)
    before = sorted(p.name for p in tmp_path.iterdir())
    out = tmp_path / "PATTERNS.csv"
    args = [a for a in extra if not a.startswith("OUT=")]
    if any(a.startswith("OUT=") for a in extra):
        out = tmp_path / next(a for a in extra if a.startswith("OUT="))[4:]
    status = main(["prepare", str(log), "--out", str(out), *args])
    err = capsys.readouterr().err.strip()
    assert status == 2, err
    assert err.count("\n") == 0 and err.startswith("frictionnet prepare: error: ")
    if "--column 'y'" not in needles and "--method 'magic'" not in needles \
            and "--window" not in needles and "--mass" not in needles \
            and "window" not in needles and "cutoff_hz" not in needles:
        assert any(name in err for name in ("LOG.csv", "LOG.json", "PATTERNS.")), err
    for needle in needles:
        assert needle in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written, no temp files


def test_drop_invalid_option_recovers(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = tmp_path / "LOG.csv"
    _edit_cell(5, 2, "nan")(log)
    out = tmp_path / "P.csv"
    assert main(["prepare", str(log), "--out", str(out), "--drop-invalid", "--resample",
                 "--no-plot"]) == 0
    md = json.loads(out.with_suffix(".json").read_text())
    assert md["rows_dropped_invalid"] == 1 and md["resampled"]["rows_after"] == 400


def _patterns(tmp_path: Path) -> Path:
    log = tmp_path / "LOG.csv"
    _good(log, n=600)
    out = tmp_path / "P.csv"
    assert main(["prepare", str(log), "--out", str(out), "--no-plot"]) == 0
    return out


def _spoil_patterns(kind: str, path: Path) -> None:
    import pandas as pd

    df = pd.read_csv(path)
    if kind == "missing":
        df = df.drop(columns=["friction"])
    elif kind == "nan":
        df.loc[12, "velocity"] = np.nan
    elif kind == "one-sign":
        df["velocity"] = np.abs(df["velocity"]) + 0.01
    elif kind == "text":
        df = df.astype({"force": object})
        df.loc[3, "force"] = "x"
    df.to_csv(path, index=False)


@pytest.mark.parametrize(("kind", "needles"), [
    ("missing", ["P.csv", "missing column 'friction'"]),
    ("nan", ["P.csv", "line 14", "column 'velocity'"]),
    ("text", ["P.csv", "line 5", "column 'force'"]),
    ("one-sign", ["P.csv", "column 'velocity'", "singular"]),
    ("no-file", ["nothere.csv", "not found"]),
])
def test_fit_baseline_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str], kind: str,
                                needles: list[str]) -> None:
    pat = _patterns(tmp_path)
    if kind == "no-file":
        pat = tmp_path / "nothere.csv"
    else:
        _spoil_patterns(kind, pat)
    before = sorted(p.name for p in tmp_path.iterdir())
    status = main(["fit-baseline", str(pat), "--json", str(tmp_path / "fit.json")])
    err = capsys.readouterr().err.strip()
    assert status == 2 and err.count("\n") == 0
    for needle in needles:
        assert needle in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == before
