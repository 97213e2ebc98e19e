"""No silent mass or area, single-rod cylinders, measured velocity, the position column,
logs in memory, --drop-invalid alone."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from _synthlog import A_M2, FC_N, FV_NS_PER_M, M_KG, make_log, truth

from frictionnet.cli import main
from frictionnet.data import make_patterns, prepare, read_log
from frictionnet.errors import InputError


def _rms(x) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def _force_log(path: Path, n: int = 6000, *, seed: int = 0, velocity: bool = False) -> None:
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-3
    tr = truth(t)
    cols = {"time": t, "pos": tr["y"] + rng.normal(0, 2e-6, n),
            "F": tr["force"] + rng.normal(0, 1.0, n), "true_friction": tr["friction"]}
    if velocity:
        cols["vel"] = tr["v"] + rng.normal(0, 1e-3, n)
    pd.DataFrame(cols).to_csv(path, index=False, float_format="%.12g")


FORCE_MAP = ["--column", "t=time", "--column", "y=pos", "--column", "force=F"]


def _err(capsys: pytest.CaptureFixture[str], command: str = "prepare") -> str:
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"frictionnet {command}: error: "), lines
    return lines[0]


def test_force_log_without_mass_is_refused(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    log = tmp_path / "axis.csv"
    _force_log(log)
    assert main(["prepare", str(log), "--out", str(tmp_path / "P.csv"), *FORCE_MAP]) == 2
    line = _err(capsys)
    assert str(log) in line and "no moving mass" in line
    assert "--mass" in line and "--estimate-mass" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["axis.csv"]


def test_estimate_mass_recovers_the_mass(tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    log = tmp_path / "axis.csv"
    _force_log(log)
    out = tmp_path / "P.csv"
    assert main(["prepare", str(log), "--out", str(out), *FORCE_MAP, "--estimate-mass",
                 "--no-plot"]) == 0
    printed = capsys.readouterr().out
    md = json.loads(out.with_suffix(".json").read_text())
    # tanh friction (ε = 5 mm/s) against the sign model: the estimate stays within 1 %
    assert md["mass_kg"] == pytest.approx(M_KG, rel=0.01)
    assert 0 < md["mass_std_kg"] < 0.01 * M_KG
    assert md["mass_source"].startswith("estimated: inverse-dynamics least squares")
    assert "estimated" in printed and "A =" not in printed
    assert "area_m2" not in md and "area_source" not in md  # a force log uses no area
    f = pd.read_csv(out)
    np.testing.assert_allclose(f["friction"], f["force"] - md["mass_kg"] * f["acceleration"],
                               atol=1e-6)


@pytest.mark.parametrize(("args", "needles"), [
    (["--mass", "20", "--estimate-mass"], ["--mass and --estimate-mass"]),
    (["--mass", "20", "--area", "1e-3"], ["--area", "force column", "not used"]),
    (["--mass", "20", "--area-a", "1e-3", "--area-b", "5e-4"], ["--area-a", "force column"]),
])
def test_force_log_option_conflicts(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                    args: list[str], needles: list[str]) -> None:
    log = tmp_path / "axis.csv"
    _force_log(log, n=800)
    assert main(["prepare", str(log), "--out", str(tmp_path / "P.csv"), *FORCE_MAP,
                 *args]) == 2
    line = _err(capsys)
    for needle in needles:
        assert needle in line, line


@pytest.mark.parametrize(("args", "needles"), [
    (["--mass", "20.66"], ["no piston area", "--area", "--area-a"]),
    (["--area", "7e-4"], ["no moving mass"]),
    (["--mass", "20.66", "--area-a", "1e-3"], ["--area-a and --area-b go together"]),
    (["--mass", "20.66", "--area", "1e-3", "--area-a", "1e-3", "--area-b", "5e-4"],
     ["--area", "--area-a/--area-b", "one or the other"]),
])
def test_pressure_log_needs_its_area(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                     args: list[str], needles: list[str]) -> None:
    log = tmp_path / "LOG.csv"
    make_log(log, n=800, sidecar=False)
    assert main(["prepare", str(log), "--out", str(tmp_path / "P.csv"), *args]) == 2
    line = _err(capsys)
    assert str(log) in line
    for needle in needles:
        assert needle in line, line


AA_M2, AB_M2 = 1.2e-3, 0.7e-3  # piston side, rod side (annulus)


@pytest.mark.parametrize("pb_mean_Pa", [2e6, 6e6])
def test_single_rod_cylinder_force(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                   pb_mean_Pa: float) -> None:
    n = 4000
    t = np.arange(n) * 1e-3
    tr = truth(t)
    rng = np.random.default_rng(2)
    pb = pb_mean_Pa + 1e5 * np.sin(3 * t) + rng.normal(0, 1e4, n)
    pa = (tr["force"] + pb * AB_M2) / AA_M2 + rng.normal(0, 1e4, n)
    log = tmp_path / "diff.csv"
    pd.DataFrame({"t": t, "y": tr["y"] + rng.normal(0, 2e-6, n), "pa": pa, "pb": pb,
                  "true_friction": tr["friction"]}).to_csv(log, index=False,
                                                           float_format="%.12g")
    out = tmp_path / "P.csv"
    assert main(["prepare", str(log), "--out", str(out), "--no-plot", "--mass", str(M_KG),
                 "--area-a", str(AA_M2), "--area-b", str(AB_M2)]) == 0
    assert f"Aa = {AA_M2:g} m², Ab = {AB_M2:g} m²" in capsys.readouterr().out
    md = json.loads(out.with_suffix(".json").read_text())
    assert md["area_a_m2"] == AA_M2 and md["area_b_m2"] == AB_M2
    assert md["force_source"] == "pa·Aa − pb·Ab" and "area_m2" not in md
    f = pd.read_csv(out)
    tr_f = truth(f["t"].to_numpy())
    # the hydraulic force is the actuator force, whatever the rod-side pressure level
    assert _rms(f["force"] - tr_f["force"]) / np.ptp(tr_f["force"]) < 0.01
    assert _rms(f["friction"] - f["true_friction"]) / np.ptp(f["true_friction"]) < 0.02
    # a double-rod area on the same log would be wrong by the pb·(Aa − Ab) term
    log_data = read_log(log)
    wrong = make_patterns(log_data, mass_kg=M_KG, area_m2=AA_M2).frame
    assert _rms(wrong["force"] - truth(wrong["t"].to_numpy())["force"]) > 100.0


def test_measured_velocity_column(tmp_path: Path) -> None:
    log = tmp_path / "axis.csv"
    _force_log(log, velocity=True)
    out = tmp_path / "P.csv"
    assert main(["prepare", str(log), "--out", str(out), *FORCE_MAP, "--column", "v=vel",
                 "--mass", str(M_KG), "--no-plot"]) == 0
    md = json.loads(out.with_suffix(".json").read_text())
    assert md["velocity_source"].startswith("measured column 'vel'")
    assert md["columns_mapping"]["v"] == "vel"
    f = pd.read_csv(out)
    tr = truth(f["t"].to_numpy())
    assert _rms(f["velocity"] - tr["v"]) / np.ptp(tr["v"]) < 0.002
    # the measured column is used, not the position's derivative: spoil position, keep v
    other = make_patterns(read_log(log, columns={"t": "time", "y": "pos", "force": "F",
                                                 "v": "vel"}), mass_kg=M_KG)
    np.testing.assert_allclose(other.frame["velocity"], f["velocity"], rtol=1e-9, atol=1e-12)
    df = pd.read_csv(log)
    df["pos"] = 0.0
    df.to_csv(log, index=False)
    flat = make_patterns(read_log(log, columns={"t": "time", "y": "pos", "force": "F",
                                                "v": "vel"}), mass_kg=M_KG,
                         params={"cutoff_hz": other.metadata["params"]["cutoff_hz"]})
    np.testing.assert_allclose(flat.frame["velocity"], other.frame["velocity"], atol=1e-12)


def test_position_column(tmp_path: Path) -> None:
    log = tmp_path / "LOG.csv"
    make_log(log, n=3000)
    p = make_patterns(read_log(log))
    tr = truth(p.frame["t"].to_numpy())
    assert p.metadata["columns"]["position"] == "m"
    assert _rms(p.frame["position"] - tr["y"]) < 5e-6  # within the position noise
    p5 = make_patterns(read_log(log), decimate=5)
    np.testing.assert_allclose(p5.frame["position"],
                               p.frame["position"].to_numpy()[::5][10:-10], rtol=0, atol=0)


def test_in_memory_pipeline_equals_files(tmp_path: Path) -> None:
    from frictionnet.rig import SimulationLog

    log = tmp_path / "LOG.csv"
    make_log(log, n=2000)
    meta = json.loads(log.with_suffix(".json").read_text())
    frame = pd.read_csv(log)
    from_file = prepare(log)
    for src in (SimulationLog(frame=frame, metadata=meta), frame):
        kw = {} if not isinstance(src, pd.DataFrame) else {"mass_kg": M_KG, "area_m2": A_M2}
        mem = prepare(src, **kw)
        np.testing.assert_allclose(mem.frame.to_numpy(), from_file.frame.to_numpy(),
                                   rtol=1e-12, atol=1e-12)
        assert mem.metadata["mass_kg"] == M_KG
    sim = prepare(SimulationLog(frame=frame, metadata=meta))
    assert sim.metadata["mass_source"].startswith("log metadata")
    with pytest.raises(InputError, match="DataFrame: no moving mass"):
        prepare(frame)
    out = tmp_path / "mem" / "P.csv"
    prepare(frame, out, mass_kg=M_KG, area_m2=A_M2)
    assert sorted(x.name for x in out.parent.iterdir()) == ["P.csv", "P.json"]


@pytest.mark.parametrize(("rows", "value"), [([5], "nan"), ([5, 6, 7], "nan"),
                                             ([100, 250], "inf"), ([3], "")])
def test_drop_invalid_alone_fixes_bad_rows(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                           rows: list[int], value: str) -> None:
    log = tmp_path / "LOG.csv"
    make_log(log, n=400)
    lines = log.read_text().splitlines()
    for r in rows:
        parts = lines[r + 1].split(",")
        parts[2] = value
        lines[r + 1] = ",".join(parts)
    log.write_text("\n".join(lines) + "\n")
    out = tmp_path / "P.csv"
    assert main(["prepare", str(log), "--out", str(out), "--no-plot"]) == 2
    capsys.readouterr()
    assert main(["prepare", str(log), "--out", str(out), "--no-plot", "--drop-invalid"]) == 0
    md = json.loads(out.with_suffix(".json").read_text())
    assert md["rows_dropped_invalid"] == len(rows)
    assert md["resampled"]["rows_after"] == 400
    assert md["resampled"]["reason"] == "gaps left by dropped rows"


def test_drop_invalid_does_not_hide_irregular_sampling(tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]
                                                       ) -> None:
    log = tmp_path / "LOG.csv"
    make_log(log, n=400)
    lines = log.read_text().splitlines()
    parts = lines[101].split(",")
    parts[0] = repr(float(parts[0]) + 0.0004)  # a jittered stamp, not a dropped row
    lines[101] = ",".join(parts)
    log.write_text("\n".join(lines) + "\n")
    assert main(["prepare", str(log), "--out", str(tmp_path / "P.csv"),
                 "--drop-invalid"]) == 2
    assert "irregular sampling" in _err(capsys)


def test_friction_parameters_from_estimated_mass(tmp_path: Path) -> None:
    """The estimated mass gives a friction target the baseline fits to the true law."""
    from frictionnet.estimators import CoulombViscousBaseline

    log = tmp_path / "axis.csv"
    _force_log(log, n=8000)
    p = prepare(log, columns={"t": "time", "y": "pos", "force": "F"}, estimate_mass=True)
    b = CoulombViscousBaseline(min_speed_m_per_s=0.05).fit(p, p.frame["friction"])
    assert b.params_["viscous_Ns_per_m"] == pytest.approx(FV_NS_PER_M, rel=0.03)
    assert b.params_["coulomb_N"] == pytest.approx(FC_N, rel=0.03)
