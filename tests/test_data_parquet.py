"""Parquet logs and patterns (pyarrow): read like CSV, the fast path for big records."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from _synthlog import make_log

from frictionnet.cli import main
from frictionnet.data import make_patterns, read_log, read_patterns


@pytest.fixture()
def logs(tmp_path: Path) -> tuple[Path, Path]:
    csv = tmp_path / "LOG.csv"
    make_log(csv, n=1500)
    pq = tmp_path / "pq" / "LOG.parquet"
    pq.parent.mkdir()
    pd.read_csv(csv).to_parquet(pq, index=False)
    pq.with_suffix(".json").write_bytes(csv.with_suffix(".json").read_bytes())
    return csv, pq


def test_parquet_log_reads_like_csv(logs: tuple[Path, Path]) -> None:
    csv, pq = logs
    a, b = read_log(csv), read_log(pq)
    np.testing.assert_array_equal(a.frame.to_numpy(), b.frame.to_numpy())
    assert b.metadata["rig"]["mass_kg"] == a.metadata["rig"]["mass_kg"]
    np.testing.assert_array_equal(make_patterns(a).frame.to_numpy(),
                                  make_patterns(b).frame.to_numpy())


@pytest.mark.parametrize("out_name", ["P.parquet", "P.csv"])
def test_prepare_parquet_in_and_out(logs: tuple[Path, Path], tmp_path: Path,
                                    out_name: str) -> None:
    _, pq = logs
    out = tmp_path / out_name
    assert main(["prepare", str(pq), "--out", str(out), "--no-plot"]) == 0
    p = read_patterns(out)
    assert list(p.frame.columns)[:6] == ["t", "force", "velocity", "acceleration", "friction",
                                         "position"]
    assert p.metadata["source_log"] == str(pq)
    fit = tmp_path / "fit.json"
    assert main(["fit-baseline", str(out), "--json", str(fit)]) == 0
    assert json.loads(fit.read_text())["relative_error"] < 0.1


def test_parquet_patterns_equal_csv_patterns(logs: tuple[Path, Path], tmp_path: Path) -> None:
    csv, _ = logs
    assert main(["prepare", str(csv), "--out", str(tmp_path / "a.parquet"), "--no-plot"]) == 0
    assert main(["prepare", str(csv), "--out", str(tmp_path / "b.csv"), "--no-plot"]) == 0
    a = read_patterns(tmp_path / "a.parquet").frame
    b = read_patterns(tmp_path / "b.csv").frame
    assert list(a.columns) == list(b.columns)
    np.testing.assert_array_equal(a.to_numpy(), b.to_numpy())  # both lossless


@pytest.mark.parametrize(("spoil", "needles"), [
    ("nan", ["LOG.parquet", "row 8", "column 'pa'", "finite"]),
    ("absurd", ["LOG.parquet", "row 8", "column 'pa'", "plausible pressure"]),
    ("text", ["LOG.parquet", "column 'y'", "not a numeric column"]),
    ("missing", ["LOG.parquet", "missing column 'pb'"]),
    ("corrupt", ["LOG.parquet", "not a readable Parquet file"]),
])
def test_bad_parquet_log(logs: tuple[Path, Path], tmp_path: Path,
                         capsys: pytest.CaptureFixture[str], spoil: str,
                         needles: list[str]) -> None:
    _, pq = logs
    df = pd.read_parquet(pq)
    if spoil == "nan":
        df.loc[7, "pa"] = np.nan
    elif spoil == "absurd":
        df.loc[7, "pa"] = 1e308
    elif spoil == "text":
        df["y"] = df["y"].astype(str)
    elif spoil == "missing":
        df = df.drop(columns=["pb"])
    df.to_parquet(pq, index=False)
    if spoil == "corrupt":
        pq.write_bytes(b"PAR1 this is not parquet")
    before = sorted(p.name for p in pq.parent.iterdir())
    assert main(["prepare", str(pq), "--out", str(pq.parent / "P.csv")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("frictionnet prepare: error: ")
    for needle in needles:
        assert needle in err, err
    assert sorted(p.name for p in pq.parent.iterdir()) == before
