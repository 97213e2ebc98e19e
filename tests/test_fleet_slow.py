"""``frictionnet fleet`` acceptance (slow tier): the demo fleet's drift and error rows, the same
rows from every engine (synchronous, embedded LocalCluster, external scheduler + 2 workers on
127.0.0.1), a worker killed mid-task, Ctrl-C, appending and changed logs, and the chain against
the single commands."""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from _fleetdata import FAST, demo_script, make_fleet, run_main, write_log

from frictionnet._dask import SYNCHRONOUS, Engine
from frictionnet.fleet import FleetSettings, compare_rows, read_table, run_fleet

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}
#: the settings docs/SPEC.md §10 asks of an external scheduler (the embedded one has them)
SCHEDULER_ENV = {**ENV, "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "1",
                 "DASK_DISTRIBUTED__SCHEDULER__WORKER_SATURATION": "1.0"}
FAST_SETTINGS = FleetSettings(models=("coulomb-viscous",), validate=False, refine=False,
                              second=False)


def test_demo_fleet_flags_the_drifting_axis_only_and_the_corrupt_log_is_an_error_row(
        tmp_path):
    demo = demo_script()
    assert demo.main([str(tmp_path / "fleet"), "--actuators", "8", "--duration", "15"]) == 0
    res = run_fleet(tmp_path / "fleet", tmp_path / "out", workers=2,
                    settings=FleetSettings(models=("stribeck", "paper-net-lm")))
    t = res.table
    assert len(t) == 16
    assert res.drift["drifting_actuators"] == ["axis-03"]
    assert {f["parameter"] for f in res.drift["flags"]} >= {"coulomb_N"}
    for f in res.drift["flags"]:
        assert f["relative_change"] == pytest.approx(0.4, abs=0.08)
    bad = t[t["status"] != "ok"]
    assert list(zip(bad["actuator"], bad["date"], bad["stage"], strict=True)) == [
        ("axis-06", "2026-04-15", "read")]
    assert "2026-04-15.csv: line " in bad.iloc[0]["error"]
    good = t[t["status"] == "ok"]
    for col in ("mass_kg", "mass_kg_std", "coulomb_N", "bulk_modulus_Pa", "valve_gain",
                "ce_V", "cd_V", "selected_holdout_rms_N", "cc_rms_error_m",
                "ccnn_rms_error_m", "ccnn_cc_ratio", "wall_s", "cpu_s"):
        assert np.isfinite(good[col].to_numpy(float)).all(), col
    assert (good["ccnn_cc_ratio"] < 1.0).all()
    # the identified friction follows the truth of each log within 10 %
    truth = json.loads((tmp_path / "fleet" / "truth.json").read_text())
    for _, r in good.iterrows():
        fc = truth[r["actuator"]][r["date"]]["rig"]["friction"]["coulomb_N"]
        assert r["coulomb_N"] == pytest.approx(fc, rel=0.10), (r["actuator"], r["date"])
    assert "**Drift** on 1 actuator(s): axis-03." in (res.out / "report.md").read_text()
    assert (res.out / "figures" / "trend_axis-03.png").is_file()


# ----------------------------------------------------------------------------- engines
@pytest.fixture()
def small_fleet(tmp_path):
    return make_fleet(tmp_path / "in", {"b1": ["2026-01-01", "2026-02-01"],
                                        "b2": ["2026-01-01", "2026-02-01"]})


@pytest.fixture()
def external_cluster(tmp_path):
    """``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1 (stopped after)."""
    dask = Path(sys.executable).with_name("dask")
    sched_file = tmp_path / "scheduler.json"
    procs = [subprocess.Popen([str(dask), "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", str(sched_file)],
                              env=SCHEDULER_ENV, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, start_new_session=True)]
    try:
        for _ in range(600):
            if sched_file.exists() and sched_file.stat().st_size:
                break
            time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        for _ in range(2):
            procs.append(subprocess.Popen(
                [str(dask), "worker", address, "--nthreads", "1", "--host", "127.0.0.1",
                 "--no-dashboard"], env=ENV, stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL, start_new_session=True))
        yield address
    finally:
        for p in reversed(procs):
            with _suppress():
                os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=30)


class _suppress:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return exc[0] is not None and issubclass(exc[0], ProcessLookupError)


def test_same_rows_from_synchronous_local_cluster_and_external_scheduler(
        tmp_path, small_fleet, external_cluster):
    one = run_fleet(small_fleet, tmp_path / "sync", settings=FAST_SETTINGS,
                    scheduler=SYNCHRONOUS)
    local = run_fleet(small_fleet, tmp_path / "local", settings=FAST_SETTINGS, workers=2)
    ext = run_fleet(small_fleet, tmp_path / "ext", settings=FAST_SETTINGS,
                    scheduler=external_cluster)
    assert "2 workers" in local.engine and external_cluster in ext.engine
    assert (one.table["status"] == "ok").all() and len(one.table) == 4
    assert compare_rows(one.table, local.table) == []
    assert compare_rows(one.table, ext.table) == []
    # the work was spread: more than one worker process ran the logs
    assert local.table["worker"].nunique() == 2 and ext.table["worker"].nunique() == 2
    for name in ("twin.toml", "patterns.csv", "model/estimator.json"):
        a = (one.out / "logs/b1/2026-02-01" / name).read_bytes()
        assert a == (ext.out / "logs/b1/2026-02-01" / name).read_bytes(), name


def _kill_when_running(engine, key_prefix, times, killed):
    """SIGKILL the worker process running a task with ``key_prefix``, ``times`` times."""
    deadline = time.time() + 600
    while len(killed) < times and time.time() < deadline:
        pids = engine.client.run(os.getpid, on_error="ignore")
        for addr, keys in engine.client.processing().items():
            pid = pids.get(addr)
            if pid and pid not in killed and any(str(k).startswith(key_prefix)
                                                 for k in keys):
                time.sleep(0.3)                 # mid-task
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
                break
        time.sleep(0.1)


def _run_killing(fleet, out, key_prefix, times):
    """(result, killed pids) of `run_fleet` on a 2-worker engine while a thread SIGKILLs the
    worker running ``key_prefix`` ``times`` times."""
    killed: list[int] = []
    with Engine(None, 2) as engine:
        t = threading.Thread(target=_kill_when_running,
                             args=(engine, key_prefix, times, killed))
        t.start()
        res = run_fleet(fleet, out, settings=FAST_SETTINGS, engine=engine)
        t.join()
    return res, killed


def test_a_worker_killed_mid_task_is_retried_once_and_the_fleet_completes(tmp_path,
                                                                          small_fleet):
    res, killed = _run_killing(small_fleet, tmp_path / "out", "fleet-b1-2026-02-01", 1)
    assert len(killed) == 1
    assert (res.table["status"] == "ok").all() and len(res.table) == 4


def test_a_log_whose_worker_dies_twice_is_a_failed_row(tmp_path, small_fleet):
    res, killed = _run_killing(small_fleet, tmp_path / "out", "fleet-b2-2026-01-01", 2)
    assert len(killed) == 2
    row = res.table.set_index(["actuator", "date"]).loc[("b2", "2026-01-01")]
    assert row["status"] == "failed" and "died twice" in row["error"]
    assert (res.table["status"] == "ok").sum() == 3
    # a failed log is not cached: the next run computes it
    again = run_fleet(small_fleet, tmp_path / "out", settings=FAST_SETTINGS,
                      scheduler=SYNCHRONOUS)
    assert again.computed == 1 and (again.table["status"] == "ok").all()


def _group_alive(pgid: int) -> list[int]:
    out = []
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                fields = (p / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[2]) == pgid and fields[0] != "Z":
                out.append(int(p.name))
    return out


@pytest.mark.parametrize("engine", [["--scheduler", SYNCHRONOUS], ["--workers", "2"]])
def test_ctrl_c_exits_130_keeping_every_finished_log(tmp_path, engine):
    src = make_fleet(tmp_path / "in", {f"c{k}": ["2026-01-01"] for k in range(5)})
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "frictionnet", "fleet", str(src), "--out", str(out), *FAST,
           *engine]
    p = subprocess.Popen(cmd, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, start_new_session=True)
    deadline = time.time() + 600
    while time.time() < deadline and not list((out / "logs").glob("*/*/result.json")):
        time.sleep(0.2)
    os.killpg(p.pid, signal.SIGINT)                  # Ctrl-C reaches the whole group
    _, err = p.communicate(timeout=300)
    assert p.returncode == 130, err
    assert "interrupted; kept the" in err and "Traceback" not in err
    assert _group_alive(p.pid) == []                 # no worker left behind
    kept = len(list((out / "logs").glob("*/*/result.json")))
    assert 1 <= kept < 5, err
    table = read_table(out / "fleet.parquet")       # the logs the client had received
    assert table is None or (len(table) <= kept and (table["status"] == "ok").all()), (
        err, None if table is None else table[["actuator", "status", "error"]].to_dict())
    assert not [q for q in out.rglob("*") if "frictionnet-tmp" in q.name]
    done = subprocess.run(cmd, env=ENV, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    assert f"computed {5 - kept}, reused {kept} unchanged" in done.stdout, (err, done.stdout)
    assert len(read_table(out / "fleet.parquet")) == 5


# ----------------------------------------------------------------------------- resumable
def test_appended_changed_and_forced_logs(tmp_path, capsys):
    src = make_fleet(tmp_path / "in", {"d1": ["2026-01-01"]})
    out = tmp_path / "out"
    argv = ["fleet", src, "--out", out, *FAST, "--scheduler", SYNCHRONOUS]
    assert run_main(argv, capsys)[0] == 0
    write_log(src / "d1" / "2026-02-01.csv", seed=7)                 # a new log
    status, stdout, _ = run_main(argv, capsys)
    assert status == 0 and "computed 1, reused 1" in stdout
    assert len(read_table(out / "fleet.parquet")) == 2
    write_log(src / "d1" / "2026-01-01.csv", seed=9)                 # a changed log
    status, stdout, _ = run_main(argv, capsys)
    assert "computed 1, reused 1" in stdout
    status, stdout, _ = run_main([*argv, "--force"], capsys)
    assert "computed 2, reused 0" in stdout
    # another manifest into the same table adds its rows
    other = make_fleet(tmp_path / "in2", {"d2": ["2026-01-01"]})
    status, stdout, _ = run_main(["fleet", other, "--out", out, *FAST, "--scheduler",
                                  SYNCHRONOUS], capsys)
    t = read_table(out / "fleet.parquet")
    assert sorted(zip(t["actuator"], t["date"], strict=True)) == [
        ("d1", "2026-01-01"), ("d1", "2026-02-01"), ("d2", "2026-01-01")]


def test_the_chain_is_the_single_commands(tmp_path, capsys):
    src = make_fleet(tmp_path / "in", {"e1": ["2026-01-01"]})
    out = tmp_path / "out"
    assert run_main(["fleet", src, "--out", out, *FAST, "--scheduler", SYNCHRONOUS],
                    capsys)[0] == 0
    d = out / "logs" / "e1" / "2026-01-01"
    row = read_table(out / "fleet.parquet").iloc[0]
    log, rig, seed = src / "e1" / "2026-01-01.csv", src / "e1" / "rig.toml", str(row["seed"])
    h = tmp_path / "hand"
    h.mkdir()
    steps = [
        ["identify", log, "--rig", rig, "--out", h / "twin.toml", "--json",
         h / "identify.json", "--no-validate", "--no-refine", "--seed", seed],
        ["prepare", log, "--rig", h / "twin.toml", "--out", h / "patterns.csv"],
        ["compare", h / "patterns.csv", "--models", "coulomb-viscous", "--seed", seed,
         "--json", h / "compare.json", "--save-selected", h / "model"],
        ["evaluate", "--weights", h / "model" / "estimator.json", "--rig", h / "twin.toml",
         "--seed", seed, "--no-second", "--json", h / "metrics.json"],
    ]
    for argv in steps:
        assert run_main(argv, capsys)[0] == 0, argv
    assert (h / "twin.toml").read_text() == (d / "twin.toml").read_text()
    assert (h / "patterns.csv").read_bytes() == (d / "patterns.csv").read_bytes()
    a, b = (json.loads((x / "model" / "estimator.json").read_text()) for x in (h, d))
    assert {k: v for k, v in a.items() if k != "software_version"} == \
        {k: v for k, v in b.items() if k != "software_version"}
    ma = json.loads((h / "metrics.json").read_text())
    mb = json.loads((d / "evaluation" / "metrics.json").read_text())
    for kind in ("cc", "ccnn", "oracle"):
        assert ma[kind] == mb[kind]
    assert math.isclose(row["ccnn_cc_ratio"],
                        ma["ccnn"]["rms_error_m"] / ma["cc"]["rms_error_m"], rel_tol=1e-15)
    shutil.rmtree(h)


def test_bench_stage_runs_on_a_tiny_fleet():
    from frictionnet.bench._fleet import bench_fleet

    out = bench_fleet(actuators=1, duration_s=12.0, pairs=1)
    assert out["fleet_logs"] == 2.0 and out["fleet_speedup_2w"] > 0
    assert 0 < out["fleet_rerun_fraction"] < 1
