"""``frictionnet fleet``: input checking, the per-log chain's folder and row, the error row of a
corrupt log, reuse of unchanged logs, the table, drift rules and the report (fast tier: one
actuator, the cheapest chain, in this process)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from _fleetdata import FAST, make_fleet, run_main, write_log

from frictionnet._dask import SYNCHRONOUS, Engine, check_scheduler
from frictionnet.errors import InputError
from frictionnet.fleet import (
    DriftSettings,
    FleetSettings,
    Threshold,
    analyse_drift,
    compare_rows,
    read_folder,
    read_manifest,
    read_table,
    robust_z,
)
from frictionnet.fleet._cache import cache_key, content_seed, file_digest
from frictionnet.fleet._table import merge_rows, write_table
from frictionnet.rig import RigConfig, save_rig

ROOT = Path(__file__).resolve().parents[1]


# ----------------------------------------------------------------------------- one small fleet
@pytest.fixture(scope="module")
def fleet(tmp_path_factory):
    """A1: a good 8 s log on 2026-01-01 and a corrupt one on 2026-02-01, run once."""
    root = tmp_path_factory.mktemp("fleet")
    src = make_fleet(root / "in", {"A1": ["2026-01-01", "2026-02-01"]}, seconds=8.0,
                     corrupt_logs=[("A1", "2026-02-01")])
    out = root / "out"
    from frictionnet.cli import main

    status = main(["-q", "fleet", str(src), "--out", str(out), *FAST,
                   "--scheduler", SYNCHRONOUS])
    return {"src": src, "out": out, "status": status}


def test_fleet_folder_holds_what_the_single_commands_write(fleet):
    assert fleet["status"] == 0
    d = fleet["out"] / "logs" / "A1" / "2026-01-01"
    for f in ("result.json", "twin.toml", "identify.json", "patterns.csv", "patterns.json",
              "patterns.png", "compare.json", "compare.png", "compare.md",
              "model/estimator.json", "evaluation/metrics.json", "evaluation/report.md",
              "evaluation/fig18_cc_vs_ccnn_tracking_error.png", "export/estimator.json",
              "export/friction.h"):
        assert (d / f).is_file(), f
    row = read_table(fleet["out"] / "fleet.parquet").set_index("date").loc["2026-01-01"]
    ident = json.loads((d / "identify.json").read_text())
    assert row["mass_kg"] == ident["estimates"]["mass_kg"]["value"]
    assert row["coulomb_N_std"] == ident["estimates"]["coulomb_N"]["std"]
    # prepare used the twin's mass and area and says so
    pat = json.loads((d / "patterns.json").read_text())
    assert pat["mass_kg"] == ident["twin"]["cylinder"]["mass_kg"]
    assert pat["mass_source"] == f"rig file {fleet['out'] / 'logs/A1/2026-01-01/twin.toml'}"
    comp = json.loads((d / "compare.json").read_text())
    assert row["selected_model"] == comp["selected"] == "coulomb-viscous"
    metrics = json.loads((d / "evaluation" / "metrics.json").read_text())
    assert row["cc_rms_error_m"] == metrics["cc"]["rms_error_m"]
    assert row["ccnn_cc_ratio"] == pytest.approx(
        metrics["ccnn"]["rms_error_m"] / metrics["cc"]["rms_error_m"], rel=1e-15)
    assert metrics["settings"]["seed"] == row["seed"]
    # the export is the selected model
    assert json.loads((d / "export/estimator.json").read_text())["viscous_Ns_per_m"] == \
        json.loads((d / "model/estimator.json").read_text())["viscous_Ns_per_m"]
    assert "frictionnet_estimate(double force_N" in (d / "export/friction.h").read_text()
    # the seed comes from the log's bytes
    log = fleet["src"] / "A1" / "2026-01-01.csv"
    assert row["seed"] == content_seed(file_digest(log))


def test_corrupt_log_is_an_error_row_and_the_rest_completes(fleet):
    table = read_table(fleet["out"] / "fleet.parquet")
    assert list(table["status"]) == ["ok", "error"]
    bad = table.iloc[1]
    assert bad["stage"] == "read"
    assert str(fleet["src"] / "A1" / "2026-02-01.csv") in bad["error"]
    assert "line " in bad["error"] and "\n" not in bad["error"]
    folder = fleet["out"] / "logs" / "A1" / "2026-02-01"
    assert sorted(p.name for p in folder.iterdir()) == ["result.json"]
    assert math.isnan(bad["mass_kg"])


def test_table_drift_and_report(fleet):
    out = fleet["out"]
    drift = json.loads((out / "drift.json").read_text())
    assert drift["drifting_actuators"] == [] and drift["flags"] == []
    assert "one complete log" in drift["not_analysed"]["A1"]
    assert drift["actuators"]["A1"]["errors"][0]["date"] == "2026-02-01"
    report = (out / "report.md").read_text()
    assert "did not complete" in report and "![gain](figures/gain.png)" in report
    for f in ("gain.png", "distribution.png", "trend_A1.png"):
        assert (out / "figures" / f).stat().st_size > 5000
    leftover = [p for p in out.rglob("*") if "frictionnet-tmp" in p.name
                or "frictionnet-lock" in p.name]
    assert leftover == []


def test_rerun_with_nothing_changed_reuses_every_log(fleet, capsys):
    out = fleet["out"]
    before = {p: p.stat().st_mtime_ns for p in out.rglob("result.json")}
    table = read_table(out / "fleet.parquet")
    status, stdout, _ = run_main(["fleet", fleet["src"], "--out", out, *FAST, "--scheduler",
                                  SYNCHRONOUS], capsys)
    assert status == 0
    assert "computed 0, reused 2 unchanged" in stdout
    # the refused log is counted as what its row says (an error in its input)
    assert "2 logs of 1 actuator, 1 complete, 1 error; " in stdout
    assert {p: p.stat().st_mtime_ns for p in out.rglob("result.json")} == before
    again = read_table(out / "fleet.parquet")
    assert compare_rows(table, again) == []
    pd.testing.assert_frame_equal(table, again)


# ----------------------------------------------------------------------------- input checks
def _manifest(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "m.csv"
    p.write_text(text)
    return p


@pytest.fixture(scope="module")
def one_log(tmp_path_factory):
    d = tmp_path_factory.mktemp("log")
    return write_log(d / "run.csv", seconds=2.0)


@pytest.mark.parametrize("body,expected", [
    ("actuator,date,log,extra\nA,2026-01-01,{log},x\n", "line 1: unknown column 'extra'"),
    ("actuator,log\nA,{log}\n", "line 1: missing column 'date'"),
    ("actuator,date,log\nA,2026-13-01,{log}\n", "line 2: date"),
    ("actuator,date,log\nA,yesterday,{log}\n", "line 2: date"),
    ("actuator,date,log\nA B,2026-01-01,{log}\n", "line 2: actuator 'A B'"),
    ("actuator,date,log\n\nA,2026-01-01,missing.csv\n", "line 3: log"),
    ("actuator,date,log\nA,2026-01-01,{log}\nA,2026-01-01,{log}\n", "line 3: actuator A date"),
    ("actuator,date,log,column\nA,2026-01-01,{log},q=pos\n", "line 2: column 'q=pos'"),
    ("actuator,date,log,unit\nA,2026-01-01,{log},y=bar\n", "line 2: unit 'y=bar'"),
    ("actuator,date,log,column\nA,2026-01-01,{log},y\n", "expected NAME=VALUE"),
    ("actuator,date,log\nA,2026-01-01\n", "line 2: 2 fields"),
    ("actuator,date,log,rig\nA,2026-01-01,{log},bad.toml\n", "line 2: rig"),
    ("actuator,date,log\n", "no rows"),
])
def test_bad_manifest_rows_are_refused_naming_the_line(tmp_path, one_log, body, expected):
    (tmp_path / "bad.toml").write_text("[cylinder]\nmass_kg = -1\n")
    p = _manifest(tmp_path, body.format(log=one_log))
    with pytest.raises(InputError) as err:
        read_manifest(p)
    assert expected in str(err.value) and str(p) in str(err.value)


def test_manifest_mapping_paths_and_rig(tmp_path, one_log):
    rig = save_rig(RigConfig(), tmp_path / "r.toml")
    sub = tmp_path / "sub"
    sub.mkdir()
    (sub / "run.csv").write_bytes(one_log.read_bytes())
    p = _manifest(tmp_path, "actuator,date,log,rig,column,unit\n"
                            "A,2026-01-01T08:30,sub/run.csv,r.toml,t=time;y=pos,y=mm t=ms\n"
                            "B,2026-01-02,sub/run.csv,,,\n")
    a, b = read_manifest(p, columns={"pa": "p_A", "y": "ignored"}, units={"pa": "bar"})
    assert a.date == "2026-01-01T08:30:00" and str(a.folder) == "A/2026-01-01T08-30-00"
    assert a.log == (sub / "run.csv").absolute() and a.rig == rig.absolute()
    assert a.columns == {"pa": "p_A", "y": "pos", "t": "time"}
    assert a.units == {"pa": "bar", "y": "mm", "t": "ms"}
    assert b.rig is None and b.columns == {"pa": "p_A", "y": "ignored"}


def test_fleet_folder_layout(tmp_path, one_log):
    for a in ("x1", "x2"):
        (tmp_path / a).mkdir()
        (tmp_path / a / "2026-01-05.csv").write_bytes(one_log.read_bytes())
    save_rig(RigConfig(), tmp_path / "x2" / "rig.toml")
    (tmp_path / "x1" / "notes.txt").write_text("ignored")
    entries = read_folder(tmp_path)
    assert [(e.actuator, e.date, e.rig is not None) for e in entries] == [
        ("x1", "2026-01-05", False), ("x2", "2026-01-05", True)]
    (tmp_path / "x1" / "march.csv").write_bytes(one_log.read_bytes())
    with pytest.raises(InputError, match=r"x1/march.csv: expected ACTUATOR/DATE.csv"):
        read_folder(tmp_path)


def test_cli_refuses_bad_input_with_one_line_and_writes_nothing(tmp_path, one_log, capsys):
    p = _manifest(tmp_path, f"actuator,date,log\nA,2026-01-01,{one_log}\nA,2026-02-30,"
                            f"{one_log}\n")
    out = tmp_path / "out"
    status, _, err = run_main(["fleet", p, "--out", out, "--scheduler", SYNCHRONOUS], capsys)
    assert status == 2 and not out.exists()
    assert err.count("\n") == 1 and f"{p}: line 3: date" in err
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x.txt").write_text("not a fleet")
    status, _, err = run_main(["fleet", tmp_path / "m.csv", "--out", tmp_path / "full"],
                              capsys)
    assert status == 2 and "not a fleet output folder" in err
    good = _manifest(tmp_path, f"actuator,date,log\nA,2026-01-01,{one_log}\n")
    for argv, what in ((["--scheduler", "nowhere"], "--scheduler"),
                       (["--workers", "0"], "--workers"),
                       (["--models", "nope"], "--models: unknown model 'nope'"),
                       (["--drift-threshold", "coulomb_N=-3%"], "--drift-threshold"),
                       (["--workers", "2", "--scheduler", SYNCHRONOUS], "--workers applies")):
        status, _, err = run_main(["fleet", good, "--out", out, *argv], capsys)
        assert status == 2 and what in err, (argv, err)
    assert not out.exists()


# ----------------------------------------------------------------------------- cache key
def test_cache_key_follows_content_settings_and_version(tmp_path, one_log, monkeypatch):
    log = tmp_path / "a.csv"
    log.write_bytes(one_log.read_bytes())
    job = {"log": str(log), "rig": None, "columns": {}, "units": {}}
    s = FleetSettings().task_dict()
    key, digest = cache_key(job, s)
    moved = tmp_path / "b.csv"
    moved.write_bytes(log.read_bytes())
    assert cache_key({**job, "log": str(moved)}, s)[0] == key          # content, not path
    assert cache_key(job, FleetSettings(models=("stribeck",)).task_dict())[0] != key
    assert cache_key({**job, "units": {"y": "mm"}}, s)[0] != key
    rig = save_rig(RigConfig(), tmp_path / "r.toml")
    assert cache_key({**job, "rig": str(rig)}, s)[0] != key
    monkeypatch.setattr("frictionnet.fleet._cache.__version__", "99.0")
    assert cache_key(job, s)[0] != key
    monkeypatch.undo()
    with open(log, "ab") as fh:
        fh.write(b"\n")
    assert cache_key(job, s)[0] != key
    assert 0 <= content_seed(digest) < 2**31


# ----------------------------------------------------------------------------- drift rules
def _row(actuator, date, **params):
    r = {"actuator": actuator, "date": date, "status": "ok", "stage": "", "error": "",
         "key": "k", "ccnn_cc_ratio": 0.1}
    for name, (v, s) in params.items():
        r[name], r[f"{name}_std"] = v, s
    return r


def test_drift_needs_both_k_sigma_and_the_practical_threshold():
    rows = [
        # Δ = 100 N, σc = 14.1 → 7.1σ, above 10 % of 250 N: flagged
        _row("a", "2026-01-01", coulomb_N=(250.0, 10.0), mass_kg=(20.0, 0.1)),
        _row("a", "2026-03-01", coulomb_N=(350.0, 10.0), mass_kg=(20.3, 0.1)),
        # Δ = 20 N is 14σ but below the 25 N threshold; mass +10 % is 2.4σ only
        _row("b", "2026-01-01", coulomb_N=(250.0, 1.0), mass_kg=(20.0, 0.6)),
        _row("b", "2026-03-01", coulomb_N=(270.0, 1.0), mass_kg=(22.0, 0.6)),
        # an undetermined σ is never flagged
        _row("c", "2026-01-01", coulomb_N=(250.0, math.inf), mass_kg=(20.0, 0.1)),
        _row("c", "2026-03-01", coulomb_N=(500.0, 10.0), mass_kg=(20.0, 0.1)),
    ]
    doc = analyse_drift(pd.DataFrame(rows))
    assert doc["drifting_actuators"] == ["a"]
    (f,) = doc["flags"]
    assert (f["parameter"], f["from"], f["to"]) == ("coulomb_N", "2026-01-01", "2026-03-01")
    assert f["z"] == pytest.approx(100.0 / math.hypot(10.0, 10.0))
    assert f["threshold"] == pytest.approx(25.0)
    assert f["relative_change"] == pytest.approx(0.4)
    ch = doc["actuators"]["c"]["trends"]["coulomb_N"]["changes"][0]
    assert ch["undetermined"] and not ch["flagged"]
    # mass: the 3 % change on a is 2.1σ: not flagged; on b 2.4σ: not flagged either
    assert doc["actuators"]["b"]["flagged"] == []
    # k and thresholds are settings
    loose = DriftSettings(k_sigma=2.0, thresholds={"mass_kg": Threshold(0.05)})
    assert {(f["actuator"], f["parameter"]) for f in analyse_drift(
        pd.DataFrame(rows), loose)["flags"]} == {("a", "coulomb_N"), ("b", "mass_kg")}


def test_trend_slope_per_day_and_first_to_last_comparison():
    rows = [_row("a", d, coulomb_N=(v, 2.0)) for d, v in
            (("2026-01-01", 250.0), ("2026-01-11", 260.0), ("2026-01-21", 270.0))]
    tr = analyse_drift(pd.DataFrame(rows))["actuators"]["a"]["trends"]["coulomb_N"]
    assert tr["slope_per_day"] == pytest.approx(1.0)
    # equal weights: σ_slope = σ/√Σ(t − t̄)² = 2/√200
    assert tr["slope_std_per_day"] == pytest.approx(2.0 / math.sqrt(200.0))
    pairs = [(c["from"], c["to"]) for c in tr["changes"]]
    assert pairs == [("2026-01-01", "2026-01-11"), ("2026-01-11", "2026-01-21"),
                     ("2026-01-01", "2026-01-21")]
    # each step is 10 N < 25 N; the first-to-last 20 N too: nothing flagged
    assert not any(c["flagged"] for c in tr["changes"])


def test_robust_z_and_fleet_outliers():
    z, med, scale = robust_z(np.array([1.0, 2.0, 3.0, 4.0, 100.0]))
    assert med == 3.0 and scale == pytest.approx(1.4826)
    assert z[-1] == pytest.approx(97.0 / 1.4826)
    z, _, scale = robust_z(np.array([5.0, 5.0, 5.0, 5.0, 9.0]))   # MAD 0: mean abs dev
    assert scale == pytest.approx(1.2533 * 0.8) and z[-1] == pytest.approx(4.0 / scale)
    masses = [20.0, 20.5, 19.8, 20.2, 19.9, 26.0]
    rows = [_row(f"x{i}", "2026-01-01", mass_kg=(m, 0.2)) for i, m in enumerate(masses)]
    rows.append(_row("x9", "2026-01-01", mass_kg=(26.0, 5.0)))    # far, but its σ is large
    doc = analyse_drift(pd.DataFrame(rows))
    assert [(o["actuator"], o["parameter"]) for o in doc["outliers"]] == [("x5", "mass_kg")]
    few = analyse_drift(pd.DataFrame(rows[:4]))
    assert few["outliers"] == [] and "skipped" in few["fleet"]["mass_kg"]


# ----------------------------------------------------------------------------- table
def test_table_merge_replaces_the_same_log_and_adds_new_ones(tmp_path):
    a = [_row("a", "2026-01-01", mass_kg=(20.0, 0.1)), _row("b", "2026-01-01",
                                                             mass_kg=(21.0, 0.1))]
    t1 = merge_rows(None, a)
    t2 = merge_rows(t1, [_row("a", "2026-01-01", mass_kg=(22.0, 0.1)),
                         _row("a", "2026-02-01", coulomb_N=(250.0, 1.0))])
    assert list(zip(t2["actuator"], t2["date"], strict=True)) == [
        ("a", "2026-01-01"), ("a", "2026-02-01"), ("b", "2026-01-01")]
    assert list(t2["mass_kg"].fillna(-1)) == [22.0, -1, 21.0]
    write_table(t2, tmp_path / "fleet.parquet")
    pd.testing.assert_frame_equal(read_table(tmp_path / "fleet.parquet"), t2)
    (tmp_path / "bad.parquet").write_bytes(b"PAR1 not really")
    with pytest.raises(InputError, match="bad.parquet: not a readable Parquet table"):
        read_table(tmp_path / "bad.parquet")


# ----------------------------------------------------------------------------- engine
def test_importing_frictionnet_and_building_the_cli_does_not_import_dask():
    code = ("import sys, frictionnet, frictionnet.fleet; "
            "from frictionnet.cli import build_parser; build_parser(); "
            "bad = [m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed')]; "
            "assert not bad, bad")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    subprocess.run([sys.executable, "-c", code], check=True, env=env, timeout=120)


def test_scheduler_values():
    assert check_scheduler(None) is None and check_scheduler("synchronous") == "synchronous"
    assert check_scheduler("127.0.0.1:8786") == "tcp://127.0.0.1:8786"
    assert check_scheduler("tcp://host-1:1") == "tcp://host-1:1"
    for bad in ("8786", "tcp://x", "http://a:1", "a:99999", "sync"):
        with pytest.raises(InputError, match="--scheduler"):
            check_scheduler(bad)


def _listening_sockets(pids):
    """(pid, local address) of every listening TCP socket of ``pids`` (from /proc)."""
    inodes = {}
    for pid in pids:
        for fd in Path(f"/proc/{pid}/fd").iterdir():
            try:
                target = os.readlink(fd)
            except OSError:
                continue
            if target.startswith("socket:["):
                inodes[target[8:-1]] = pid
    found = []
    for table, width in (("/proc/net/tcp", 8), ("/proc/net/tcp6", 32)):
        for line in Path(table).read_text().splitlines()[1:]:
            parts = line.split()
            if parts[3] == "0A" and parts[9] in inodes:         # LISTEN
                found.append((inodes[parts[9]], parts[1].split(":")[0][:width]))
    return found


def _fails(x):
    raise ValueError(f"bad {x}")


def test_local_cluster_listens_on_127_0_0_1_only_and_reports_task_errors():
    with Engine(None, 2) as engine:
        assert engine.kind == "local" and engine.n_workers == 2
        pids = set(engine.client.run(os.getpid).values()) | {os.getpid()}
        found = _listening_sockets(pids)
        assert found, "no listening socket found"
        assert {addr for _, addr in found} == {"0100007F"}         # 127.0.0.1
        outcomes = sorted(engine.run(abs, [-3, 2, -1]), key=lambda o: o.index)
        assert [o.value for o in outcomes] == [3, 2, 1]
        (bad,) = list(engine.run(_fails, [7]))
        assert isinstance(bad.error, ValueError) and "bad 7" in str(bad.error)
    assert engine.client is None
