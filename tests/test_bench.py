"""``frictionnet bench`` (docs/SPEC.md §8.7): stage registry, discovery, the target table
(seconds and ratios to the host calibration), ``--check``, the cold and calibration stages.

Not a timed test: the real stages run here on tiny sizes only, to show they work; the figures
themselves are measured by ``frictionnet bench`` on a quiet machine.
"""

from __future__ import annotations

import json
import sys
import textwrap
from pathlib import Path

import pytest

import frictionnet.bench as bench
from frictionnet.cli import main

KNOWN = ("calibration", "cold", "simulation", "controller", "estimator", "training", "prepare")


@pytest.fixture
def extra_stage(tmp_path, monkeypatch):
    """Drop a stage module ``_NAME.py`` into a folder searched as part of the bench package."""
    monkeypatch.setattr(bench, "__path__", [*bench.__path__, str(tmp_path)])

    def make(name: str, figures: dict[str, float]) -> str:
        (tmp_path / f"_{name}.py").write_text(textwrap.dedent(f"""
            def bench_{name}():
                return {figures!r}
        """))
        monkeypatch.delitem(sys.modules, f"frictionnet.bench._{name}", raising=False)
        return name

    return make


def test_registry_runs_the_known_stages_first_in_order():
    stages = bench.available_stages()
    assert stages[:len(KNOWN)] == KNOWN


def test_a_listed_stage_that_is_not_installed_is_skipped(monkeypatch):
    monkeypatch.setattr(bench, "_STAGES", (*bench._STAGES,
                                           ("ghost", "_ghost_stage", "bench_ghost_stage")))
    assert "ghost" not in bench.available_stages()
    with pytest.raises(bench.InputError, match="--only ghost: no such benchmark stage"):
        bench.run_benchmarks(only=("ghost",))


def test_a_dropped_stage_module_is_discovered_and_checked(extra_stage, tmp_path, capsys):
    name = extra_stage("fakecompare", {"compare_s": 75.0, "fake_extra": 1.5})
    assert name in bench.available_stages()
    out = tmp_path / "b.json"
    assert main(["bench", "--only", name, "--check", "--no-calibration",
                 "--json", str(out)]) == 3
    cap = capsys.readouterr()
    assert "compare_s" in cap.out and "NOT MET" in cap.out and "≤ 60 s" in cap.out
    assert cap.err.strip().splitlines()[-1] == \
        "frictionnet bench: 1 target(s) not met: compare_s"
    res = json.loads(out.read_text())          # the figures are written before the exit 3
    t = res["targets"]["compare_s"]
    assert set(res["targets"]) == {"compare_s"}
    assert (t["value"], t["target"], t["comparison"], t["met"]) == (75.0, 60.0, "le", False)
    assert t["checked"] == "value" and t["ratio"] is None        # no calibration in this run
    assert t["ratio_target"] == pytest.approx(60.0 / bench.REFERENCE_HOST["calib_torch_s"])
    assert res["fake_extra"] == 1.5 and "fake_extra" not in res["targets"]
    assert set(res["seconds"]) == {name}
    assert len(res["machine"]["load_average_before"]) == 3
    assert len(res["machine"]["load_average_after"]) == 3
    # without --check the same run is a success
    assert main(["bench", "--only", name, "--no-calibration"]) == 0


def test_a_stage_reads_back_what_it_wrote_through_the_cli(tmp_path, monkeypatch, capsys):
    """The command's staged outputs do not hold back a stage's scratch files: a stage that
    writes a log and reads it back (the fleet stage does) works from `frictionnet bench`."""
    monkeypatch.setattr(bench, "__path__", [*bench.__path__, str(tmp_path)])
    (tmp_path / "_readback.py").write_text(textwrap.dedent(f"""
        from pathlib import Path
        from frictionnet._io import write_json

        def bench_readback():
            p = Path({str(tmp_path / "scratch.json")!r})
            write_json(p, {{"x": 1.5}})
            return {{"readback_x": __import__("json").loads(p.read_text())["x"]}}
    """))
    monkeypatch.delitem(sys.modules, "frictionnet.bench._readback", raising=False)
    out = tmp_path / "b.json"
    assert main(["bench", "--only", "readback", "--no-calibration", "--json", str(out)]) == 0
    assert json.loads(out.read_text())["readback_x"] == 1.5


def test_check_passes_when_every_listed_target_is_met(extra_stage, capsys):
    name = extra_stage("fastident", {"identify_s": 12.0, "sim_realtime_factor": 800.0})
    assert main(["bench", "--only", name, "--check", "--no-calibration"]) == 0
    text = capsys.readouterr().out
    assert text.count(": met") == 2 and "NOT MET" not in text


@pytest.mark.parametrize(("figure", "value", "met"), [
    ("sim_realtime_factor", 799.0, False), ("sim_realtime_factor", 800.0, True),
    ("controller_step_us", 2.1, False), ("controller_step_us", 2.0, True),
    ("train_ratio", 0.41, False), ("train_ratio", 0.4, True),
    ("cold_version_s", 1.01, False), ("cold_help_s", 1.0, True),
    ("cold_prepare_s", 2.1, False), ("cold_simulate_s", 3.0, True),
    ("cold_identify_s", 15.5, False), ("cold_compare_s", 30.0, True),
    ("prepare_work_to_read_ratio", 1.01, False), ("prepare_work_to_read_ratio", 1.0, True),
    ("prepare_parquet_rows_per_s", 2.9e6, False), ("train_lm_s", 0.9, True),
])
def test_targets(extra_stage, figure, value, met):
    name = extra_stage(f"t_{figure}_{int(value * 10)}".replace(".", "_"), {figure: value})
    res = bench.run_benchmarks(only=(name,), calibrate=False)
    assert res["targets"][figure]["met"] is met
    assert bench.unmet_targets(res) == ([] if met else [figure])


def test_train_ratio_is_derived_and_checked(extra_stage):
    name = extra_stage("ratio", {"train_paper_rule_s": 1.8, "train_plain_torch_s": 2.0})
    res = bench.run_benchmarks(only=(name,), calibrate=False)
    assert res["train_ratio"] == pytest.approx(0.9)
    assert bench.unmet_targets(res) == ["train_ratio"]       # 1.8 s ≤ 2 s is met, 0.9 > 0.4


def test_every_target_is_stated_in_its_unit_and_as_a_ratio():
    for name, t in bench.TARGETS.items():
        assert t.comparison in ("le", "ge"), name
        if name in ("train_ratio", "prepare_work_to_read_ratio", "fleet_speedup_2w",
                    "fleet_rerun_fraction"):
            assert t.calibration is None and t.ratio_target() is None
            continue
        assert t.calibration in bench.REFERENCE_HOST, name
        ref = bench.REFERENCE_HOST[t.calibration]
        expected = t.value / ref if t.comparison == "le" else t.value * ref
        assert t.ratio_target() == pytest.approx(expected), name
        assert t.on_host(ref) == pytest.approx(t.value), name       # the reference host


def test_check_uses_the_ratio_to_the_host_calibration(extra_stage, capsys):
    """On a host twice as slow as the reference (by its calibration), 1.5 s of ``-V`` meets
    the 1.0 s target as a ratio; 2.5 s does not. A rate target scales the other way."""
    ref = bench.REFERENCE_HOST
    name = extra_stage("slowhost", {"calib_python_s": 2 * ref["calib_python_s"],
                                    "calib_numpy_s": 2 * ref["calib_numpy_s"],
                                    "cold_version_s": 1.5, "cold_help_s": 2.5,
                                    "sim_realtime_factor": 450.0})
    res = bench.run_benchmarks(only=(name,), calibrate=False)
    v, h, sim = (res["targets"][k] for k in ("cold_version_s", "cold_help_s",
                                             "sim_realtime_factor"))
    assert v["checked"] == "ratio" and v["met"] and not v["met_value"]
    assert v["ratio"] == pytest.approx(1.5 / (2 * ref["calib_python_s"]))
    assert v["target_on_host"] == pytest.approx(2.0)
    assert not h["met"]
    assert sim["target_on_host"] == pytest.approx(400.0) and sim["met"]
    assert bench.unmet_targets(res) == ["cold_help_s"]
    assert main(["bench", "--only", name, "--no-calibration", "--check"]) == 3
    out = capsys.readouterr().out
    line = next(ln for ln in out.splitlines() if ln.startswith("cold_version_s"))
    assert "target ≤ 1 s" in line and "/ calib_python_s ≤" in line and ": met" in line


def test_a_failed_cold_command_is_named_and_not_met(monkeypatch):
    from frictionnet.bench import _cold

    monkeypatch.setitem(_cold.COLD_COMMANDS, "rig_show", (("rig", "show", "missing.toml"), 1))
    res = _cold.bench_cold(commands=("rig_show",))
    assert "cold_rig_show_s" not in res
    assert res["cold_failures"]["rig_show"].startswith("exit 2: ")
    assert "missing.toml" in res["cold_failures"]["rig_show"]
    targets = bench.check_targets(res)
    assert targets["cold_rig_show_s"]["met"] is False
    assert "failed" in bench.format_table({**res, "targets": targets})


def test_the_first_simulate_runs_on_an_empty_kernel_cache_each_time(monkeypatch):
    """``simulate_first`` gets a new, empty ``NUMBA_CACHE_DIR`` for every run (so it times the
    compile a fresh installation pays); the other commands keep the installation's cache."""
    from frictionnet.bench import _cold

    calls = []

    def fake(argv, *, cwd=None, pythonpath=None, timeout_s=None, env=None):
        folder = (env or {}).get("NUMBA_CACHE_DIR")
        calls.append((argv[0], folder, folder is not None and not any(Path(folder).iterdir())))
        if folder is not None:
            (Path(folder) / "index.nbi").write_text("")   # as numba would fill it
        return _cold.ColdTime(1.0, 1.0, 0, "", "")

    monkeypatch.setattr(_cold, "time_cold", fake)
    res = _cold.bench_cold(commands=("simulate", "simulate_first"), repeats=2)
    assert [c[0] for c in calls] == ["simulate"] * 4
    assert [c[1] is None for c in calls] == [True, True, False, False]
    assert calls[2][2] and calls[3][2] and calls[2][1] != calls[3][1]   # new and empty each
    assert res["cold_simulate_first_s"] == 1.0 and "cold_simulate_first_s" in bench.TARGETS


def test_cold_stage_times_a_fresh_process():
    from frictionnet.bench._cold import bench_cold

    res = bench_cold(commands=("version",), repeats=2)
    assert res["cold_failures"] == {}
    runs = res["cold_runs"]
    assert [r["command"] for r in runs] == ["version", "version"]
    assert res["cold_version_s"] == min(r["wall_s"] for r in runs)
    # a fresh interpreter at least starts up and imports the package: CPU time was spent
    assert 0 < res["cold_version_cpu_s"] and res["cold_version_s"] > 0.01


def test_only_cold_parts_run_those_commands_alone(capsys, tmp_path):
    out = tmp_path / "b.json"
    assert main(["bench", "--only", "cold:version,help", "--no-calibration",
                 "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    assert [r["command"] for r in res["cold_runs"]] == ["version"] * 3 + ["help"] * 3
    assert {"cold_version_s", "cold_help_s"} <= set(res) and "cold_prepare_s" not in res
    assert list(res["seconds"]) == ["cold"]


@pytest.mark.parametrize(("only", "needle"), [
    (["cold:nope"], "--only cold:nope: no cold command 'nope'"),
    (["simulation:x"], "--only simulation:x: only the cold stage has parts"),
    (["cold", "cold:version"], "not both"),
])
def test_bad_cold_parts_are_usage_errors(capsys, only, needle):
    assert main(["bench", "--only", *only, "--no-calibration"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err


def test_calibration_stage_small():
    from frictionnet.bench._calibration import bench_calibration, numpy_kernel, python_kernel

    assert python_kernel(1000) == python_kernel(1000)            # fixed work
    assert numpy_kernel(1000, 1) == numpy_kernel(1000, 1)
    res = bench_calibration(repeats=1, torch_iterations=20)
    assert set(res) == {"calib_python_s", "calib_numpy_s", "calib_torch_s",
                        "calib_interpreter_s"}
    assert all(v > 0 for v in res.values())


def test_unknown_stage_is_a_usage_error(capsys):
    assert main(["bench", "--only", "nope"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--only nope" in err[0] and "simulation" in err[0]


def test_estimator_stage_through_the_cli(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert main(["bench", "--only", "estimator", "--check", "--no-calibration",
                 "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    assert 0 < res["estimator_eval_us"] < 1000
    assert res["targets"] == {}                               # no target for this figure
    assert res["machine"]["cpus"] >= 1


def test_controller_stage_small():
    from frictionnet.bench._controller import bench_controller

    res = bench_controller(n_steps=2000, repeats=1)
    assert 0 < res["controller_step_us"] <= res["controller_step_p99_us"] < 10_000


def test_prepare_stage_small():
    from frictionnet.bench._prepare import bench_prepare

    out = bench_prepare(n_rows=20_000, repeats=1)
    assert out["prepare_rows_per_s"] == pytest.approx(20_000 / out["prepare_s"])
    assert out["prepare_parquet_rows_per_s"] == pytest.approx(20_000 / out["prepare_parquet_s"])
    assert out["prepare_work_to_read_ratio"] == pytest.approx(
        out["prepare_work_s"] / out["prepare_pandas_read_s"])
    assert all(out[k] > 0 for k in ("prepare_pandas_read_s", "prepare_read_s",
                                    "prepare_work_s", "prepare_write_s"))
