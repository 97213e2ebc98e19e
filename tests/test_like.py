"""``prepare --like PATTERNS.json`` (a second record prepared as the first was) and the warning
of fit-baseline / compare / train when ``--validate`` patterns were prepared differently.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from _robust import assert_refused, leftovers, run_main, tree
from _synthlog import A_M2, M_KG, make_log

from frictionnet.data import like_settings, prepared_differently


@pytest.fixture(scope="module")
def two(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A.csv (training) and B.csv (another record of the same rig), A prepared by default."""
    d = tmp_path_factory.mktemp("like")
    make_log(d / "A.csv", n=3000, seed=0)
    make_log(d / "B.csv", n=2500, seed=5)
    from frictionnet.cli import main

    assert main(["-q", "prepare", str(d / "A.csv"), "--out", str(d / "PA.csv"),
                 "--no-plot"]) == 0
    return d


@pytest.fixture()
def d(two: Path, tmp_path: Path) -> Path:
    for f in two.iterdir():
        (tmp_path / f.name).write_bytes(f.read_bytes())
    return tmp_path


def _md(path: Path) -> dict:
    return json.loads(path.with_suffix(".json").read_text())


def test_like_copies_filter_mass_area_and_never_rechooses(d: Path, capsys) -> None:
    # B's own choice differs (another noise draw): --like keeps A's cut-off
    status, out, err = run_main(["prepare", str(d / "B.csv"), "--out", str(d / "PB0.csv"),
                                 "--no-plot"], capsys)
    assert status == 0, err
    status, out, err = run_main(["prepare", str(d / "B.csv"), "--out", str(d / "PB.csv"),
                                 "--like", str(d / "PA.json"), "--no-plot"], capsys)
    assert status == 0, err
    a, b0, b = _md(d / "PA.csv"), _md(d / "PB0.csv"), _md(d / "PB.csv")
    assert b0["params"]["cutoff_hz"] != a["params"]["cutoff_hz"]
    assert b["params"] == a["params"] and b["method"] == a["method"]
    assert b["mass_kg"] == a["mass_kg"] == M_KG and b["area_m2"] == a["area_m2"] == A_M2
    assert b["cutoff_source"] == f"--like {d / 'PA.json'}" and b["cutoff_choice"] is None
    assert b["mass_source"].startswith(f"--like {d / 'PA.json'}") and b["like"]
    assert f"(--like {d / 'PA.json'})" in out
    assert prepared_differently(d / "PA.csv", d / "PB.csv") is None
    text = prepared_differently(d / "PA.csv", d / "PB0.csv")
    assert text.startswith(f"--validate {d / 'PB0.csv'} was prepared differently from "
                           f"{d / 'PA.csv'}: cut-off ")
    assert f"(prepare it with --like {d / 'PA.json'})" in text


def test_like_gives_mapping_and_units_to_a_record_of_the_same_logger(tmp_path: Path,
                                                                      capsys) -> None:
    make_log(tmp_path / "si.csv", n=3000, sidecar=False)
    si = pd.read_csv(tmp_path / "si.csv")
    raw = pd.DataFrame({"time": si["t"] * 1e3, "pos": si["y"] * 1e3, "p_A": si["pa"] / 1e5,
                        "p_B": si["pb"] / 1e5})
    raw.to_csv(tmp_path / "first.csv", index=False)
    raw.to_csv(tmp_path / "second.csv", index=False)
    mapping = ["--column", "t=time", "--column", "y=pos", "--column", "pa=p_A", "--column",
               "pb=p_B", "--unit", "t=ms", "--unit", "y=mm", "--unit", "pa=bar", "--unit",
               "pb=bar"]
    assert run_main(["prepare", str(tmp_path / "first.csv"), "--out", str(tmp_path / "P1.csv"),
                     "--mass", str(M_KG), "--area", str(A_M2), *mapping, "--no-plot"],
                    capsys)[0] == 0
    status, _, err = run_main(["prepare", str(tmp_path / "second.csv"), "--out",
                               str(tmp_path / "P2.csv"), "--like", str(tmp_path / "P1.json"),
                               "--no-plot"], capsys)
    assert status == 0, err
    # the same data under the same settings: the same patterns, bit for bit
    assert (tmp_path / "P2.csv").read_bytes() == (tmp_path / "P1.csv").read_bytes()
    md = _md(tmp_path / "P2.csv")
    assert md["units"] == {"t": "ms", "y": "mm", "pa": "bar", "pb": "bar"}
    assert md["columns_mapping"] == {"t": "time", "y": "pos", "pa": "p_A", "pb": "p_B"}
    # a --unit given with --like overrides its unit (and the difference is then named)
    raw.assign(pos=raw["pos"] / 1e3).to_csv(tmp_path / "metres.csv", index=False)
    assert run_main(["prepare", str(tmp_path / "metres.csv"), "--out", str(tmp_path / "P3.csv"),
                     "--like", str(tmp_path / "P1.json"), "--unit", "y=m", "--no-plot"],
                    capsys)[0] == 0
    np.testing.assert_allclose(pd.read_csv(tmp_path / "P3.csv")["position"],
                               pd.read_csv(tmp_path / "P1.csv")["position"], rtol=1e-12)
    assert "unit of 'y' m, not mm" in prepared_differently(tmp_path / "P1.csv",
                                                           tmp_path / "P3.csv")


@pytest.mark.parametrize(("extra", "needle"), [
    (["--mass", "20"], "--mass conflicts"),
    (["--estimate-mass"], "--estimate-mass conflicts"),
    (["--cutoff-hz", "30"], "--cutoff-hz conflicts"),
    (["--area", "1e-3"], "--area conflicts"),
    (["--decimate", "2"], "--decimate conflicts"),
    (["--method", "savgol"], "--method conflicts"),
])
def test_like_conflicting_options_are_refused(d: Path, capsys, extra: list[str],
                                              needle: str) -> None:
    before = tree(d)
    status, _, err = run_main(["prepare", str(d / "B.csv"), "--out", str(d / "PB.csv"),
                               "--like", str(d / "PA.json"), *extra], capsys)
    assert_refused(status, err, "prepare", [str(d / "PA.json"), needle])
    assert tree(d) == before and leftovers(d) == []


def test_like_refusals(d: Path, capsys) -> None:
    before = tree(d)
    cases = [
        (["--like", str(d / "nope.json")], [str(d / "nope.json"), "not found"]),
        (["--like", str(d / "A.json")], [str(d / "A.json"), "not a frictionnet PATTERNS.json"]),
        (["--like", str(d / "PA.json"), "--rig", str(d / "r.toml")], ["--rig", "--like"]),
    ]
    for extra, needles in cases:
        status, _, err = run_main(["prepare", str(d / "B.csv"), "--out", str(d / "PB.csv"),
                                   *extra], capsys)
        if "A.json" in extra[1]:   # LOG.json is a log's sidecar: warned about, then refused
            err = "\n".join(ln for ln in err.splitlines() if not ln.startswith("warning:"))
        assert_refused(status, err, "prepare", needles)
    # a force log prepared like a pressure log's patterns
    frame = pd.read_csv(d / "B.csv")
    frame["force"] = A_M2 * (frame["pa"] - frame["pb"])
    frame[["t", "y", "force"]].to_csv(d / "F.csv", index=False)
    status, _, err = run_main(["prepare", str(d / "F.csv"), "--out", str(d / "PF.csv"),
                               "--like", str(d / "PA.json")], capsys)
    assert_refused(status, err, "prepare", ["F.csv", "chamber pressures", "a force column"])
    assert set(tree(d)) == set(before) | {"F.csv"} and leftovers(d) == []


def _differently_prepared(d: Path, capsys) -> None:
    """PB.csv: B prepared with another cut-off and its mass estimated on itself."""
    assert run_main(["prepare", str(d / "B.csv"), "--out", str(d / "PB.csv"), "--cutoff-hz",
                     "30", "--area", str(A_M2), "--no-plot"], capsys)[0] == 0
    md = _md(d / "PB.csv")
    md.update(mass_kg=21.5, mass_std_kg=0.1, mass_source="estimated: inverse-dynamics")
    (d / "PB.json").write_text(json.dumps(md))


def _one_mismatch_warning(err: str, d: Path) -> str:
    lines = [ln for ln in err.splitlines() if "prepared differently" in ln]
    assert len(lines) == 1 and lines[0].startswith("warning: ") and "Traceback" not in err
    line = lines[0]
    a = _md(d / "PA.csv")["params"]["cutoff_hz"]
    assert f"cut-off 30 Hz, not {a:.6g} Hz" in line
    assert "mass 21.5 kg, not 20.66 kg" in line
    assert "fitted on the validation record itself" in line
    assert f"--like {d / 'PA.json'}" in line
    return line


def test_fit_baseline_warns_when_validate_was_prepared_differently(d: Path, capsys) -> None:
    _differently_prepared(d, capsys)
    status, out, err = run_main(["fit-baseline", str(d / "PA.csv"), "--validate",
                                 str(d / "PB.csv"), "--json", str(d / "fit.json")], capsys)
    assert status == 0, err
    line = _one_mismatch_warning(err, d)
    assert line.split(": ", 2)[-1] in json.loads((d / "fit.json").read_text())["warnings"][-1]
    # prepared --like: no such warning
    assert run_main(["prepare", str(d / "B.csv"), "--out", str(d / "PL.csv"), "--like",
                     str(d / "PA.json"), "--no-plot"], capsys)[0] == 0
    status, _, err = run_main(["fit-baseline", str(d / "PA.csv"), "--validate",
                               str(d / "PL.csv")], capsys)
    assert status == 0 and "prepared differently" not in err


def test_compare_warns_when_validate_was_prepared_differently(d: Path, capsys) -> None:
    _differently_prepared(d, capsys)
    status, _, err = run_main(["compare", str(d / "PA.csv"), "--validate", str(d / "PB.csv"),
                               "--models", "coulomb-viscous", "--json", str(d / "c.json")],
                              capsys)
    assert status == 0, err
    line = _one_mismatch_warning(err, d)
    assert line.removeprefix("warning: ") in json.loads((d / "c.json").read_text())["warnings"]


def test_train_validate_scores_and_warns(d: Path, capsys) -> None:
    _differently_prepared(d, capsys)
    status, out, err = run_main(["train", str(d / "PA.csv"), "--out", str(d / "run"),
                                 "--optimizer", "lm", "--max-iterations", "5", "--validate",
                                 str(d / "PB.csv")], capsys)
    assert status == 0, err
    _one_mismatch_warning(err, d)
    summary = json.loads((d / "run" / "train_summary.json").read_text())
    v = summary["validate"]
    assert v["patterns"] == str(d / "PB.csv") and v["rms_friction_N"] > 0
    assert f"validation on {d / 'PB.csv'} (every sample): RMS friction error " \
           f"{v['rms_friction_N']:.2f} N" in out
    assert any("prepared differently" in w for w in summary["warnings"])


def test_like_settings_and_differences_api(d: Path) -> None:
    s = like_settings(d / "PA.csv")             # the patterns file or its JSON
    assert s == like_settings(d / "PA.json")
    assert s.mass_kg == M_KG and s.areas == {"area_m2": A_M2} and s.input == "pressures"
    assert s.method == "butter-central" and s.params["cutoff_hz"] > 0 and s.decimate == 1
    base = _md(d / "PA.csv")
    assert prepared_differently(base, dict(base)) is None
    other = {**base, "params": {**base["params"], "order": 2}, "area_m2": 2 * A_M2,
             "decimate": 4, "filter_force": False}
    text = prepared_differently(base, other, names=("P", "Q"))
    assert text == ("--validate Q was prepared differently from P: filter order 2, not 4; "
                    "force filtering False, not True; area 0.00153152 m², not 0.00076576 m²; "
                    "decimation 4, not 1")
    assert prepared_differently(base, {}, names=("P", "Q")).startswith(
        "--validate Q has no PATTERNS.json")
    assert prepared_differently({}, base) is None
