"""Physical plausibility of a log before any fit (`frictionnet.bounds.AXIS_LIMITS`): unit
mistakes exit 2 naming the column and the likely unit; suspicious values warn; real and
simulated logs pass without a word.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from _robust import assert_refused, leftovers, run_main, tree
from _synthlog import A_M2, M_KG, make_log

from frictionnet.bounds import AXIS_LIMITS
from frictionnet.data import make_patterns, read_log
from frictionnet.datasets import emps
from frictionnet.errors import InputError

EMPS_MAP = {"t": "t_s", "y": "qm_m", "force": "force_N"}
EMPS_ARGS = ["--column", "t=t_s", "--column", "y=qm_m", "--column", "force=force_N",
             "--mass", "95.1089"]


@pytest.fixture(scope="module")
def emps_frame() -> pd.DataFrame:
    return pd.read_csv(emps())


@pytest.fixture(scope="module")
def sim_frame(tmp_path_factory: pytest.TempPathFactory) -> pd.DataFrame:
    """A simulated log of the paper's rig (SI), as `simulate` writes it."""
    from frictionnet.rig import paper_rig, simulate
    from frictionnet.trajectory import paper_trajectory

    return simulate(paper_rig(), paper_trajectory(), seed=0).frame[["t", "y", "pa", "pb",
                                                                    "true_v"]]


def _prepare(tmp_path: Path, frame: pd.DataFrame, args: list[str], capsys
             ) -> tuple[int, str, str]:
    frame.to_csv(tmp_path / "LOG.csv", index=False)
    return run_main(["prepare", str(tmp_path / "LOG.csv"), "--out", str(tmp_path / "P.csv"),
                     "--no-plot", *args], capsys)


# The unit mistakes of a user's first run: each exits 2, naming the column and the unit.
MISTAKES = [
    ("position in mm read as m (EMPS)", "emps", {"qm_m": 1e3}, EMPS_ARGS,
     ["column 'qm_m' (y)", "m stroke", "is it in mm", "--unit y=mm"]),
    ("time in ms read as s (EMPS)", "emps", {"t_s": 1e3}, EMPS_ARGS,
     ["column 't_s' (t)", "sample period of 1 s", "is it in ms", "--unit t=ms"]),
    ("force in kN read as N (EMPS)", "emps", {"force_N": 1e-3}, EMPS_ARGS,
     ["inertial force M·ÿ", "× the applied force", "--unit force=kN"]),
    ("pressures in bar read as Pa", "sim", {"pa": 1e-5, "pb": 1e-5},
     ["--mass", str(M_KG), "--area", str(A_M2)],
     ["column 'pa' and column 'pb'", "chamber pressures up to", "is it in bar",
      "--unit pa=bar --unit pb=bar"]),
    ("position in mm read as m (simulated)", "sim", {"y": 1e3},
     ["--mass", str(M_KG), "--area", str(A_M2)], ["column 'y'", "--unit y=mm"]),
    ("time in ms read as s (simulated)", "sim", {"t": 1e3},
     ["--mass", str(M_KG), "--area", str(A_M2)], ["column 't'", "--unit t=ms"]),
]


@pytest.mark.parametrize(("what", "source", "scale", "args", "needles"), MISTAKES,
                         ids=[m[0] for m in MISTAKES])
def test_unit_mistakes_exit_2_naming_the_column(tmp_path: Path, capsys, emps_frame,
                                                sim_frame, what, source, scale, args,
                                                needles) -> None:
    frame = (emps_frame if source == "emps" else sim_frame.drop(columns="true_v")).copy()
    for col, k in scale.items():
        frame[col] = frame[col] * k
    frame.to_csv(tmp_path / "LOG.csv", index=False)
    before = tree(tmp_path)
    status, _, err = run_main(["prepare", str(tmp_path / "LOG.csv"), "--out",
                               str(tmp_path / "P.csv"), "--no-plot", *args], capsys)
    assert_refused(status, err, "prepare", [str(tmp_path / "LOG.csv"), *needles])
    assert tree(tmp_path) == before and leftovers(tmp_path) == []


def test_the_hinted_unit_fixes_it(tmp_path: Path, capsys, emps_frame) -> None:
    frame = emps_frame.assign(qm_m=emps_frame["qm_m"] * 1e3, t_s=emps_frame["t_s"] * 1e3)
    status, _, err = _prepare(tmp_path, frame, [*EMPS_ARGS, "--unit", "y=mm", "--unit",
                                                "t=ms"], capsys)
    assert status == 0 and err == "", err


def test_identify_refuses_the_same_mistakes(tmp_path: Path, capsys) -> None:
    from frictionnet.rig import paper_rig, simulate
    from frictionnet.trajectory import excitation_trajectory

    log = simulate(paper_rig(), excitation_trajectory(4.0, seed=1), seed=1)
    frame = log.frame.copy()
    frame["pa"], frame["pb"] = frame["pa"] / 1e5, frame["pb"] / 1e5      # bar, read as Pa
    frame.to_csv(tmp_path / "L.csv", index=False)
    status, _, err = run_main(["identify", str(tmp_path / "L.csv"), "--out",
                               str(tmp_path / "T.toml")], capsys)
    assert_refused(status, err, "identify", ["L.csv", "column 'pa'", "--unit pa=bar"])


SUSPICIOUS = [
    ("50 Hz sampling", lambda f: f.iloc[::20].reset_index(drop=True),
     ["column 't'", "sample period of 0.02 s"]),
    ("a 0.5 bar chamber", lambda f: f.assign(pa=f["pa"] / 1e7 * 5e4, pb=f["pb"] / 1e7 * 5e4),
     ["column 'pa'", "chamber pressures up to"]),
    ("a 30 m stroke", lambda f: f.assign(y=f["y"] * 100.0), ["column 'y'", "m stroke"]),
]


@pytest.mark.parametrize(("what", "change", "needles"), SUSPICIOUS,
                         ids=[s[0] for s in SUSPICIOUS])
def test_suspicious_values_warn_once(sim_frame: pd.DataFrame, what, change, needles) -> None:
    frame = change(sim_frame.drop(columns="true_v"))
    log = read_log(frame)
    assert len(log.info["warnings"]) == 1, log.info["warnings"]
    for needle in needles:
        assert needle in log.info["warnings"][0]


def test_a_logged_velocity_is_checked_against_the_position(sim_frame: pd.DataFrame) -> None:
    sim_frame = sim_frame.rename(columns={"true_v": "vel"})
    good = read_log(sim_frame, columns={"v": "vel"})
    assert good.info["warnings"] == []
    with pytest.raises(InputError, match=r"column 'vel' \(v\): the logged velocity is "
                                         r"1e\+03× the position's derivative.*--unit v=mm/s"):
        read_log(sim_frame.assign(vel=sim_frame["vel"] * 1e3), columns={"v": "vel"})
    flipped = read_log(sim_frame.assign(vel=-sim_frame["vel"]), columns={"v": "vel"})
    assert flipped.info["warnings"] == [
        "column 'vel' (v): the logged velocity has the opposite sign of the position's "
        "derivative"]
    twice = read_log(sim_frame.assign(vel=3 * sim_frame["vel"]), columns={"v": "vel"})
    assert "is 3× the position's derivative" in twice.info["warnings"][0]


def test_real_and_simulated_logs_pass_without_a_word(tmp_path: Path, capsys) -> None:
    # EMPS, the test-suite's synthetic log and the demo's simulated log: no warning at all
    status, _, err = run_main(["prepare", str(emps()), "--out", str(tmp_path / "e.csv"),
                               *EMPS_ARGS, "--no-plot"], capsys)
    assert status == 0 and err == "", err
    make_log(tmp_path / "s.csv")
    assert read_log(tmp_path / "s.csv").info["warnings"] == []
    status, _, err = run_main(["simulate", "--trajectory", "excitation", "--duration", "10",
                               "--seed", "1", "--out", str(tmp_path / "x.csv"), "--no-plot"],
                              capsys)
    assert status == 0
    assert read_log(tmp_path / "x.csv").info["warnings"] == []
    md = json.loads((tmp_path / "e.json").read_text())
    assert md["warnings"] == []


def test_inertia_check_needs_the_mass(tmp_path: Path) -> None:
    make_log(tmp_path / "s.csv")
    log = read_log(tmp_path / "s.csv")
    # a mass in grams (20 660 "kg"): M·ÿ dwarfs the force; 100× the mass is only suspicious
    # (here inertia is 9 % of the force: M·ÿ's RMS is 0.086× the force's)
    with pytest.raises(InputError, match=r"s\.csv: the inertial force M·ÿ .* is [\d.]+× the "
                                         r"applied force \(A·\(pa − pb\)"):
        make_patterns(log, mass_kg=M_KG * 1000)
    md = make_patterns(log, mass_kg=M_KG * 100).metadata
    assert len(md["warnings"]) == 1 and "inertial force" in md["warnings"][0]
    assert make_patterns(log).metadata["warnings"] == []


def test_limits_table_is_consistent() -> None:
    for name, lim in AXIS_LIMITS.items():
        assert lim.why and lim.unit, name
        if lim.minimum:
            assert lim.error < lim.warn, name
            assert lim.level(lim.error / 2) == "error" and lim.level(lim.warn * 2) is None
        else:
            assert lim.warn < lim.error, name
            assert lim.level(lim.error * 2) == "error" and lim.level(lim.warn / 2) is None
        assert lim.level((lim.warn * lim.error) ** 0.5) == "warn"
    # the simulated rig's peak speed (0.66 m/s) and EMPS's stroke sit far inside
    assert AXIS_LIMITS["speed_m_per_s"].warn > 10 * 0.66
    assert np.isfinite(AXIS_LIMITS["stroke_m"].error)
