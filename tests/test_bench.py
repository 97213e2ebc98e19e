"""``frictionnet bench`` (docs/SPEC.md §8): stage registry, discovery, targets, ``--check``.

Not a timed test: the real stages run here on tiny sizes only, to show they work; the figures
themselves are measured by ``frictionnet bench`` on a quiet machine.
"""

from __future__ import annotations

import json
import sys
import textwrap

import pytest

import frictionnet.bench as bench
from frictionnet.cli import main

KNOWN = ("simulation", "controller", "estimator", "training", "prepare")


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
    assert main(["bench", "--only", name, "--check", "--json", str(out)]) == 3
    cap = capsys.readouterr()
    assert "compare_s" in cap.out and "NOT MET" in cap.out and "≤ 60" in cap.out
    assert cap.err.strip().splitlines()[-1] == \
        "frictionnet bench: 1 target(s) not met: compare_s"
    res = json.loads(out.read_text())          # the figures are written before the exit 3
    assert res["targets"] == {"compare_s": {"value": 75.0, "target": 60.0,
                                            "comparison": "le", "met": False}}
    assert res["fake_extra"] == 1.5 and "fake_extra" not in res["targets"]
    assert set(res["seconds"]) == {name}
    # without --check the same run is a success
    assert main(["bench", "--only", name]) == 0


def test_check_passes_when_every_listed_target_is_met(extra_stage, capsys):
    name = extra_stage("fastident", {"identify_s": 12.0, "sim_realtime_factor": 500.0})
    assert main(["bench", "--only", name, "--check"]) == 0
    text = capsys.readouterr().out
    assert text.count(": met") == 2 and "NOT MET" not in text


@pytest.mark.parametrize(("figure", "value", "met"), [
    ("sim_realtime_factor", 499.0, False), ("sim_realtime_factor", 500.0, True),
    ("controller_step_us", 3.6, False), ("controller_step_us", 3.5, True),
    ("prepare_work_to_read_ratio", 1.01, False), ("prepare_work_to_read_ratio", 1.0, True),
    ("prepare_parquet_rows_per_s", 2.9e6, False), ("train_lm_s", 0.9, True),
])
def test_targets(extra_stage, figure, value, met):
    name = extra_stage(f"t_{figure}_{int(value * 10)}".replace(".", "_"), {figure: value})
    res = bench.run_benchmarks(only=(name,))
    assert res["targets"][figure]["met"] is met
    assert bench.unmet_targets(res) == ([] if met else [figure])


def test_train_ratio_is_derived_and_checked(extra_stage):
    name = extra_stage("ratio", {"train_paper_rule_s": 1.8, "train_plain_torch_s": 2.0})
    res = bench.run_benchmarks(only=(name,))
    assert res["train_ratio"] == pytest.approx(0.9)
    assert bench.unmet_targets(res) == ["train_ratio"]       # 1.8 s ≤ 2 s is met, 0.9 > 0.6


def test_unknown_stage_is_a_usage_error(capsys):
    assert main(["bench", "--only", "nope"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--only nope" in err[0] and "simulation" in err[0]


def test_estimator_stage_through_the_cli(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert main(["bench", "--only", "estimator", "--check", "--json", str(out)]) == 0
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
