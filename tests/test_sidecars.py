"""JSON sidecars (LOG.json, PATTERNS.json): validated key by key before any value is used (one
error line naming the file and the key, exit 2, nothing written), and a JSON that is not the
toolkit's (no ``format`` key: a data logger's own file) ignored with a warning.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from _robust import assert_refused, leftovers, run_main, tree
from _synthlog import A_M2, M_KG, make_log

from frictionnet._sidecar import LOG_FORMAT, PATTERNS_FORMAT, check_sidecar
from frictionnet.errors import InputError


@pytest.fixture(scope="module")
def base(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("sidecars")
    make_log(d / "LOG.csv", n=3000)
    from frictionnet.cli import main

    assert main(["-q", "prepare", str(d / "LOG.csv"), "--out", str(d / "P.csv"),
                 "--no-plot"]) == 0
    return d


@pytest.fixture()
def d(base: Path, tmp_path: Path) -> Path:
    for f in base.iterdir():
        (tmp_path / f.name).write_bytes(f.read_bytes())
    return tmp_path


def _edit(path: Path, **change: object) -> None:
    meta = json.loads(path.read_text())
    for key, value in change.items():
        node = meta
        *parents, last = key.split("__")
        for k in parents:
            node = node[k]
        node[last] = value
    path.write_text(json.dumps(meta))


BAD_PATTERNS = [
    ("mass_kg", "heavy", "key 'mass_kg': expected a number, got str 'heavy'"),
    ("mass_kg", 1e30, "key 'mass_kg': 1e+30 kg is not a plausible mass"),
    ("params", [1, 2], "key 'params': expected an object, got list"),
    ("params__cutoff_hz", "80", "key 'params.cutoff_hz': expected a number"),
    ("params__cutoff_hz", -5.0, "key 'params.cutoff_hz': must be > 0"),
    ("sample_period_s", 0.0, "key 'sample_period_s': 0 s is not a plausible time step"),
    ("decimate", 2.5, "key 'decimate': expected an integer"),
    ("units", {"y": 3}, "key 'units.y': expected a string"),
]


@pytest.mark.parametrize("command", ["fit-baseline", "compare", "train"])
@pytest.mark.parametrize(("key", "value", "needle"), BAD_PATTERNS,
                         ids=[f"{k}={v!r}" for k, v, _ in BAD_PATTERNS])
def test_bad_patterns_sidecar_is_one_error_line(d: Path, capsys, command: str, key: str,
                                                value: object, needle: str) -> None:
    _edit(d / "P.json", **{key: value})
    before = tree(d)
    argv = {"fit-baseline": ["fit-baseline", str(d / "P.csv"), "--json", str(d / "F.json")],
            "compare": ["compare", str(d / "P.csv"), "--json", str(d / "C.json"),
                        "--models", "coulomb-viscous"],
            "train": ["train", str(d / "P.csv"), "--out", str(d / "run"),
                      "--optimizer", "lm", "--max-iterations", "2"]}[command]
    status, _, err = run_main(argv, capsys)
    assert_refused(status, err, command, [str(d / "P.json"), needle])
    assert tree(d) == before and leftovers(d) == []


def test_bad_patterns_sidecar_as_validation_file(d: Path, capsys) -> None:
    (d / "Q.csv").write_bytes((d / "P.csv").read_bytes())
    (d / "Q.json").write_bytes((d / "P.json").read_bytes())
    _edit(d / "Q.json", mass_kg=[95])
    status, _, err = run_main(["fit-baseline", str(d / "P.csv"), "--validate",
                               str(d / "Q.csv")], capsys)
    assert_refused(status, err, "fit-baseline", [str(d / "Q.json"), "key 'mass_kg'"])


BAD_LOGS = [
    ("rig", "paper", "key 'rig': expected an object, got str 'paper'"),
    ("rig__mass_kg", "20", "key 'rig.mass_kg': expected a number"),
    ("rig__mass_kg", -1.0, "key 'rig.mass_kg': -1 kg is not a plausible mass"),
    ("rig__area_m2", 10**401, "key 'rig.area_m2': an integer of 402 digits is not a finite"),
    ("columns", ["t", "y"], "key 'columns': expected an object"),
    ("sample_period_s", "1 ms", "key 'sample_period_s': expected a number"),
]


@pytest.mark.parametrize(("key", "value", "needle"), BAD_LOGS,
                         ids=[f"{k}={str(v)[:12]}" for k, v, _ in BAD_LOGS])
def test_bad_log_sidecar_is_one_error_line(d: Path, capsys, key: str, value: object,
                                           needle: str) -> None:
    _edit(d / "LOG.json", **{key: value})
    before = tree(d)
    status, _, err = run_main(["prepare", str(d / "LOG.csv"), "--out", str(d / "Q.csv")],
                              capsys)
    assert_refused(status, err, "prepare", [str(d / "LOG.json"), needle])
    assert tree(d) == before and leftovers(d) == []


@pytest.fixture(scope="module")
def sim_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A short simulated log that `identify` accepts (with uc, yd)."""
    from frictionnet.rig import paper_rig, simulate
    from frictionnet.trajectory import excitation_trajectory

    d = tmp_path_factory.mktemp("simlog")
    simulate(paper_rig(), excitation_trajectory(4.0, seed=1), seed=1).write(d / "LOG.csv")
    return d


@pytest.mark.parametrize(("key", "value", "needle"), [
    ("rig", [1], "key 'rig': expected an object"),
    ("rig__delay_samples", 1.5, "key 'rig.delay_samples': expected an integer"),
    ("controller__law_params", {"mass_kg": "x"}, "key 'controller.law_params.mass_kg'"),
    ("trajectory__t_knots_s", [0, "1"], "key 'trajectory.t_knots_s': item 1"),
])
def test_identify_refuses_a_bad_log_sidecar(sim_log: Path, tmp_path: Path, capsys, key: str,
                                            value: object, needle: str) -> None:
    for f in sim_log.iterdir():
        (tmp_path / f.name).write_bytes(f.read_bytes())
    _edit(tmp_path / "LOG.json", **{key: value})
    before = tree(tmp_path)
    status, _, err = run_main(["identify", str(tmp_path / "LOG.csv"), "--out",
                               str(tmp_path / "T.toml")], capsys)
    assert_refused(status, err, "identify", [str(tmp_path / "LOG.json"), needle])
    assert tree(tmp_path) == before and leftovers(tmp_path) == []


def test_foreign_log_json_is_ignored_with_a_warning(tmp_path: Path, capsys) -> None:
    make_log(tmp_path / "LOG.csv", n=3000, sidecar=False)
    # a data logger's own JSON beside the log: its keys mean nothing to the toolkit
    (tmp_path / "LOG.json").write_text(json.dumps({"logger": "DAQ-9", "rig": "bench 3",
                                                   "columns": ["t", "y", "pa", "pb"]}))
    status, out, err = run_main(["prepare", str(tmp_path / "LOG.csv"), "--out",
                                 str(tmp_path / "P.csv"), "--mass", str(M_KG), "--area",
                                 str(A_M2), "--no-plot"], capsys)
    assert status == 0, err
    lines = [ln for ln in err.splitlines() if ln.startswith("warning: ")]
    assert len(lines) == 1 and "Traceback" not in err
    assert str(tmp_path / "LOG.json") in lines[0] and "no 'format' key" in lines[0]
    assert "ignored" in lines[0]
    md = json.loads((tmp_path / "P.json").read_text())
    assert md["mass_source"] == "option" and md["log_format"] is None


def test_foreign_patterns_json_is_ignored_with_a_warning(d: Path, capsys) -> None:
    (d / "P.json").write_text(json.dumps({"exported_by": "spreadsheet", "mass_kg": "n/a"}))
    status, out, err = run_main(["fit-baseline", str(d / "P.csv"), "--decimate", "1"], capsys)
    assert status == 0, err
    warn = [ln for ln in err.splitlines() if "not frictionnet metadata" in ln]
    assert len(warn) == 1 and warn[0].startswith("warning: ") and str(d / "P.json") in warn[0]


def test_check_sidecar_api() -> None:
    good = {"format": PATTERNS_FORMAT, "mass_kg": 20.0, "params": {"cutoff_hz": 15.0},
            "rig": None, "anything_else": {"x": [1, "a"]}}
    assert check_sidecar(good, source="P.json", expected=PATTERNS_FORMAT, what="w") is good
    with pytest.raises(InputError, match=r"^L.json: key 'rig.volume_m3': 1e-12 m³ is not a "
                                         r"plausible volume"):
        check_sidecar({"format": LOG_FORMAT, "rig": {"volume_m3": 1e-12}}, source="L.json",
                      expected=LOG_FORMAT, what="w")
    # another of the toolkit's formats beside a log: not its metadata, ignored
    assert check_sidecar({"format": PATTERNS_FORMAT}, source="L.json", expected=LOG_FORMAT,
                         what="w") == {}
