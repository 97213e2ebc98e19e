"""Patterns from the real simulated rig log (excitation trajectory, cascade controller, default
rig with LuGre friction): the friction target and velocity against the simulator's truth."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from frictionnet.cli import main
from frictionnet.data import read_patterns

rig = pytest.importorskip("frictionnet.rig")
control = pytest.importorskip("frictionnet.control")


@pytest.fixture(scope="module")
def rig_patterns(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from frictionnet.trajectory import excitation_trajectory

    d = tmp_path_factory.mktemp("rig")
    traj = excitation_trajectory(duration_s=20, seed=1)
    log = rig.simulate(rig.paper_rig(), traj, seed=1)
    log.write(d / "LOG.csv")
    out = d / "PATTERNS.csv"
    assert main(["prepare", str(d / "LOG.csv"), "--out", str(out), "--no-plot"]) == 0
    return out


def _rel_rms(est: np.ndarray, true: np.ndarray) -> float:
    return float(np.sqrt(np.mean((est - true) ** 2)) / np.ptp(true))


def test_friction_target_within_2_5_percent_of_truth(rig_patterns: Path) -> None:
    p = read_patterns(rig_patterns)
    f = p.frame
    # default butter-central, cut-off from the noise floor (~18 Hz here): 1.3 % of the true
    # friction's range (savgol 41/3, the former default: 1.5 % on this log), including the LuGre
    # stiction/presliding transients the filter rounds off
    assert _rel_rms(f["friction"].to_numpy(), f["true_friction"].to_numpy()) < 0.025
    assert _rel_rms(f["velocity"].to_numpy(), f["true_v"].to_numpy()) < 0.02
    assert p.metadata["method"] == "butter-central"
    assert 10 < p.metadata["params"]["cutoff_hz"] < 40


def test_savgol_still_selectable(rig_patterns: Path, tmp_path: Path) -> None:
    out = tmp_path / "P.csv"
    assert main(["prepare", str(rig_patterns.parent / "LOG.csv"), "--out", str(out),
                 "--no-plot", "--method", "savgol"]) == 0
    p = read_patterns(out)
    assert p.metadata["params"] == {"window": 41, "polyorder": 3}
    f = p.frame
    assert _rel_rms(f["friction"].to_numpy(), f["true_friction"].to_numpy()) < 0.03  # 1.5 %


def test_butter_central_also_within_5_percent(rig_patterns: Path, tmp_path: Path) -> None:
    log = rig_patterns.parent / "LOG.csv"
    out = tmp_path / "P.csv"
    assert main(["prepare", str(log), "--out", str(out), "--no-plot", "--method",
                 "butter-central", "--cutoff-hz", "50"]) == 0
    f = read_patterns(out).frame
    assert _rel_rms(f["friction"].to_numpy(), f["true_friction"].to_numpy()) < 0.03  # 2.1 %
    assert _rel_rms(f["velocity"].to_numpy(), f["true_v"].to_numpy()) < 0.02


def test_mass_and_area_come_from_log_metadata(rig_patterns: Path) -> None:
    md = json.loads(rig_patterns.with_suffix(".json").read_text())
    meta = json.loads((rig_patterns.parent / "LOG.json").read_text())
    assert md["mass_kg"] == meta["rig"]["mass_kg"] and md["area_m2"] == meta["rig"]["area_m2"]
    assert md["mass_source"].startswith("log metadata")


def test_baseline_recovers_rig_friction_parameters(rig_patterns: Path, tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "fit.json"
    assert main(["fit-baseline", str(rig_patterns), "--min-speed", "0.02", "--json",
                 str(out)]) == 0
    d = json.loads(out.read_text())
    # the rig's LuGre: Fc = 250 N, σ2 = 1000 N·s/m (sliding regime, |ẏ| ≥ 2 cm/s)
    assert d["coulomb_N"] == pytest.approx(250.0, rel=0.01)
    assert d["viscous_Ns_per_m"] == pytest.approx(1000.0, rel=0.01)
    assert abs(d["offset_N"]) < 2.0
    assert d["relative_error"] < 0.05
    assert "Fc" in capsys.readouterr().out
