"""Finite but absurd values: one table of physical bounds (frictionnet.bounds),
checked where data enters — the CSV and Parquet readers, logs in memory, options, patterns
files — so that every stage refuses them with exit 2 and one line naming file, row and
column, never an overflow traceback."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from _synthlog import A_M2, M_KG, make_log

from frictionnet.bounds import BOUNDS, Bound, bound_of, check_bounds
from frictionnet.cli import main
from frictionnet.data import prepare, read_log, read_patterns
from frictionnet.errors import InputError


def _one_line_error(err: str, command: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"frictionnet {command}: error: "), err
    assert "Traceback" not in err and "overflow" not in err.lower()
    return lines[0]


def test_table_covers_the_quantities_and_is_read_only() -> None:
    for q in ("pressure_Pa", "position_m", "force_N", "velocity_m_per_s",
              "acceleration_m_per_s2", "mass_kg", "area_m2", "time_step_s", "time_s",
              "voltage_V"):
        b = bound_of(q)
        assert isinstance(b, Bound) and b.low < b.high and b.why
    with pytest.raises(TypeError):
        BOUNDS["pressure_Pa"] = Bound(0, 1, "Pa", "x")  # type: ignore[index]
    with pytest.raises(KeyError, match="unknown quantity 'speed'"):
        bound_of("speed")


@pytest.mark.parametrize(("quantity", "good", "bad"), [
    ("pressure_Pa", [0.0, 2.1e7, -1e5, 6e8], [1e308, 2e9, -5e9]),
    ("position_m", [0.0, -0.3, 25.0], [1e4, -2e3]),
    ("force_N", [0.0, 1e5, -8e8], [1e12, -1e10]),
    ("velocity_m_per_s", [0.0, 3.0, -50.0], [1e4, -2e3]),
    ("acceleration_m_per_s2", [0.0, 1e3, -2e5], [1e9]),
    ("mass_kg", [1e-3, 20.66, 95.1089, 5e6], [0.0, -1.0, 1e8]),
    ("area_m2", [7.6576e-4, 1e-6, 2.0], [0.0, -1e-4, 50.0]),
    ("time_step_s", [1e-3, 1e-6, 1.0], [0.0, 1e-12, 1e5]),
    ("time_s", [0.0, 1.7e9, -10.0], [1e20]),
    ("voltage_V", [10.0, -10.0, 600.0], [1e6]),
])
def test_bounds_accept_real_and_refuse_absurd(quantity: str, good: list[float],
                                              bad: list[float]) -> None:
    check_bounds(quantity, np.array(good), source="x.csv", column="c", first_row=2)
    for k, value in enumerate(bad):
        arr = np.array([*good, value])
        with pytest.raises(InputError) as exc:
            check_bounds(quantity, arr, source="x.csv", column="c", first_row=2)
        msg = str(exc.value)
        assert msg.startswith(f"x.csv: line {len(good) + 2}: column 'c': "), msg
        assert "plausible" in msg and bound_of(quantity).unit in msg, msg
        assert "\n" not in msg, k


def test_check_bounds_non_finite_and_row_numbers() -> None:
    with pytest.raises(InputError, match=r"^DataFrame: row 7: column 'pa': nan is not a finite"):
        check_bounds("pressure_Pa", [1.0, np.nan], source="DataFrame", column="pa",
                     rows=np.array([3, 7]), row_word="row")
    with pytest.raises(InputError, match=r"^--mass: 0 kg is not a plausible mass"):
        check_bounds("mass_kg", 0.0, source="--mass")


@pytest.fixture(scope="module")
def good_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("good") / "LOG.csv"
    make_log(path, n=600)
    return path


def _with_cell(good: Path, row: int, column: str, value: str) -> Callable[[Path], None]:
    def make(path: Path) -> None:
        lines = good.read_text().splitlines()
        header = lines[0].split(",")
        parts = lines[row + 1].split(",")
        parts[header.index(column)] = value
        lines[row + 1] = ",".join(parts)
        path.write_text("\n".join(lines) + "\n")
        path.with_suffix(".json").write_bytes(good.with_suffix(".json").read_bytes())

    return make


# (id, row (0-based data row), column, value written, extra args, needles)
LOG_CASES = [
    ("pressure-1e308", 17, "pa", "1e308", [], ["line 19", "column 'pa'", "1e+308 Pa",
                                               "plausible pressure"]),
    ("pressure-negative-huge", 3, "pb", "-7e12", [], ["line 5", "column 'pb'", "pressure"]),
    ("position-1e6", 40, "y", "1e6", [], ["line 42", "column 'y'", "plausible position"]),
    ("true-friction-1e15", 99, "true_friction", "1e15", [],
     ["line 101", "column 'true_friction'", "plausible force"]),
    ("true-v-absurd", 8, "true_v", "3e5", [], ["line 10", "column 'true_v'",
                                               "plausible velocity"]),
    ("time-1e20", 599, "t", "1e20", [], ["line 601", "column 't'", "time stamp"]),
    ("pressure-bar-unit-overflow", 2, "pa", "1e5", ["--unit", "pa=MPa"],
     ["line 3", "column 'pa'", "plausible pressure"]),
]


@pytest.mark.parametrize(("row", "column", "value", "extra", "needles"),
                         [c[1:] for c in LOG_CASES], ids=[c[0] for c in LOG_CASES])
def test_prepare_refuses_absurd_log_values(tmp_path: Path, good_log: Path,
                                           capsys: pytest.CaptureFixture[str], row: int,
                                           column: str, value: str, extra: list[str],
                                           needles: list[str]) -> None:
    log = tmp_path / "LOG.csv"
    _with_cell(good_log, row, column, value)(log)  # with --unit pa=MPa: every pa is 1e6 × off
    before = sorted(p.name for p in tmp_path.iterdir())
    status = main(["prepare", str(log), "--out", str(tmp_path / "P.csv"), *extra])
    line = _one_line_error(capsys.readouterr().err, "prepare")
    assert status == 2
    assert str(log) in line
    if extra:
        assert "plausible pressure" in line and "column 'pa'" in line
    else:
        for needle in needles:
            assert needle in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_time_step_bound(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    t = np.arange(400) * 1e-13  # 0.1 ps sampling: a unit mistake
    pd.DataFrame({"t": t, "y": np.sin(t * 1e10), "force": np.cos(t * 1e10)}).to_csv(
        tmp_path / "L.csv", index=False)
    assert main(["prepare", str(tmp_path / "L.csv"), "--out", str(tmp_path / "P.csv"),
                 "--mass", "2"]) == 2
    line = _one_line_error(capsys.readouterr().err, "prepare")
    assert "column 't'" in line and "plausible time step" in line


@pytest.mark.parametrize(("args", "needles"), [
    (["--mass", "0"], ["--mass", "plausible mass"]),
    (["--mass", "1e9"], ["--mass", "1e+09 kg"]),
    (["--mass", "nan"], ["--mass", "finite"]),
    (["--mass", "inf"], ["--mass", "finite"]),
    (["--area", "100"], ["--area", "plausible area"]),
    (["--area=-1e-4"], ["--area", "plausible area"]),
    (["--area-a", "1e-3", "--area-b", "0"], ["--area-b", "plausible area"]),
    (["--area-a", "1e3", "--area-b", "1e-3"], ["--area-a", "plausible area"]),
])
def test_prepare_refuses_absurd_options(tmp_path: Path, good_log: Path,
                                        capsys: pytest.CaptureFixture[str], args: list[str],
                                        needles: list[str]) -> None:
    status = main(["prepare", str(good_log), "--out", str(tmp_path / "P.csv"), *args])
    line = _one_line_error(capsys.readouterr().err, "prepare")
    assert status == 2
    for needle in needles:
        assert needle in line, line
    assert list(tmp_path.iterdir()) == []


def test_absurd_metadata_mass_is_refused(tmp_path: Path, good_log: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    log = tmp_path / "LOG.csv"
    log.write_bytes(good_log.read_bytes())
    meta = json.loads(good_log.with_suffix(".json").read_text())
    meta["rig"]["mass_kg"] = 1e300
    log.with_suffix(".json").write_text(json.dumps(meta))
    assert main(["prepare", str(log), "--out", str(tmp_path / "P.csv")]) == 2
    line = _one_line_error(capsys.readouterr().err, "prepare")
    assert "LOG.json" in line and "rig.mass_kg" in line and "plausible mass" in line


def test_drop_invalid_drops_absurd_rows(tmp_path: Path, good_log: Path) -> None:
    log = tmp_path / "LOG.csv"
    _with_cell(good_log, 17, "pa", "1e308")(log)
    out = tmp_path / "P.csv"
    assert main(["prepare", str(log), "--out", str(out), "--no-plot", "--drop-invalid"]) == 0
    md = json.loads(out.with_suffix(".json").read_text())
    assert md["rows_dropped_invalid"] == 1 and md["resampled"]["rows_after"] == 600


@pytest.mark.parametrize("kind", ["frame", "simulation-log"])
def test_in_memory_logs_are_checked(good_log: Path, kind: str) -> None:
    from frictionnet.rig import SimulationLog

    frame = pd.read_csv(good_log)
    frame.loc[5, "pa"] = 1e308
    meta = json.loads(good_log.with_suffix(".json").read_text())
    src = frame if kind == "frame" else SimulationLog(frame=frame, metadata=meta)
    label = "DataFrame" if kind == "frame" else "SimulationLog"
    with pytest.raises(InputError, match=rf"^{label}: row 5: column 'pa': 1e\+308 Pa"):
        prepare(src, mass_kg=M_KG, area_m2=A_M2)
    frame.loc[5, "pa"] = np.nan
    with pytest.raises(InputError, match=rf"^{label}: row 5: column 'pa': nan is not a finite"):
        read_log(src)


def _patterns(tmp_path: Path, good_log: Path, name: str = "P.csv") -> Path:
    out = tmp_path / name
    assert main(["prepare", str(good_log), "--out", str(out), "--no-plot"]) == 0
    return out


@pytest.mark.parametrize(("command", "column"), [
    ("fit-baseline", "force"), ("fit-baseline", "velocity"), ("fit-baseline", "friction"),
    ("fit-baseline", "acceleration"), ("train", "force"), ("train", "velocity"),
    ("train", "friction")])
def test_later_stages_refuse_absurd_patterns(tmp_path: Path, good_log: Path,
                                             capsys: pytest.CaptureFixture[str], column: str,
                                             command: str) -> None:
    pat = _patterns(tmp_path, good_log)
    df = pd.read_csv(pat)
    df.loc[30, column] = 1e308
    df.to_csv(pat, index=False)
    capsys.readouterr()
    before = sorted(p.name for p in tmp_path.iterdir())
    argv = [command, str(pat)]
    if command == "train":
        argv += ["--out", str(tmp_path / "run"), "--max-iterations", "5"]
    status = main(argv)
    line = _one_line_error(capsys.readouterr().err, command)
    assert status == 2
    assert str(pat) in line and "line 32" in line and f"column {column!r}" in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_parquet_patterns_name_the_row(tmp_path: Path, good_log: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    pat = _patterns(tmp_path, good_log, "P.parquet")
    df = pd.read_parquet(pat)
    df.loc[9, "force"] = -1e300
    df.to_parquet(pat, index=False)
    with pytest.raises(InputError, match=r"P.parquet: row 10: column 'force': -1e\+300 N"):
        read_patterns(pat)
    capsys.readouterr()
    assert main(["fit-baseline", str(pat)]) == 2
    assert "row 10" in _one_line_error(capsys.readouterr().err, "fit-baseline")


def test_bounds_module_imports_numpy_only() -> None:
    """The rig file and NumPy-only tools use the table: it must not pull pandas or scipy."""
    import subprocess
    import sys

    code = ("import sys, frictionnet.bounds; "
            "bad = [m for m in ('pandas', 'scipy', 'torch', 'numba', 'matplotlib') "
            "if m in sys.modules]; print(bad)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]"
