"""``frictionnet train``: outputs, bad input, and CPU data-parallel (DDP, gloo) training."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("lightning")

from _helpers import synthetic_patterns  # noqa: E402

from frictionnet.cli import main  # noqa: E402
from frictionnet.estimators import NetworkEstimator  # noqa: E402
from frictionnet.network import (  # noqa: E402
    LoggingConfig,
    StoppingConfig,
    TrainConfig,
    train_network,
)


@pytest.fixture()
def patterns_csv(tmp_path) -> Path:
    p = tmp_path / "patterns.csv"
    synthetic_patterns(2000).to_csv(p, index=False)
    (tmp_path / "patterns.json").write_text('{"format": "frictionnet-patterns", '
                                            '"mass_kg": 20.66, "area_m2": 7.6576e-4}')
    return p


def test_cli_train_writes_run(tmp_path, patterns_csv, capsys):
    run = tmp_path / "run"
    rc = main(["train", str(patterns_csv), "--out", str(run), "--max-iterations", "150",
               "--target-error", "0", "--lr", "0.4", "--momentum", "0.85", "--seed", "3",
               "--no-progress"])
    assert rc == 0
    assert "stopped: max_iterations after 150 iterations" in capsys.readouterr().out
    est = NetworkEstimator.load(run / "weights.npz")
    m = est.metadata
    assert m["training_data"] == str(patterns_csv)
    assert m["rig"] == {"mass_kg": 20.66, "area_m2": 7.6576e-4}
    assert (m["lr"], m["momentum"], m["seed"], m["iterations"]) == (0.4, 0.85, 3, 150)
    assert m["final_validation_error"] > 0 and m["final_train_error"] > 0
    assert (run / "training_curve.png").is_file() and (run / "friction_validation.png").is_file()
    assert list((run / "tensorboard").glob("version_0/events.out.tfevents.*"))
    assert (run / "checkpoints" / "last.ckpt").is_file()


def test_cli_train_batch_size_option(tmp_path, patterns_csv):
    rc = main(["train", str(patterns_csv), "--out", str(tmp_path / "r"), "--batch-size", "500",
               "--max-iterations", "5", "--target-error", "0", "--no-progress"])
    assert rc == 0
    assert NetworkEstimator.load(tmp_path / "r" / "weights.npz").metadata["batch_size"] == 500


@pytest.mark.parametrize("edit, fragment", [
    (lambda df: df.drop(columns="friction"), "missing column 'friction'"),
    (lambda df: df.assign(velocity=df["velocity"].where(df.index != 6, np.nan)),
     "line 8: column 'velocity'"),
])
def test_cli_train_bad_patterns(tmp_path, capsys, edit, fragment):
    p = tmp_path / "bad.csv"
    edit(synthetic_patterns(300)).to_csv(p, index=False)
    run = tmp_path / "run"
    assert main(["train", str(p), "--out", str(run), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert f"frictionnet train: error: {p}: " in err and fragment in err
    assert not (run / "weights.npz").exists()


def test_cli_train_missing_file(tmp_path, capsys):
    assert main(["train", str(tmp_path / "nope.csv"), "--out", str(tmp_path / "r")]) == 2
    assert "file not found" in capsys.readouterr().err


@pytest.mark.slow  # 13–14 s: two processes; CI's slow tier runs it
def test_ddp_two_cpu_processes_match_single_process(tmp_path, patterns_csv):
    """strategy=ddp, 2 CPU processes (gloo): data-parallel full-batch training gives the same
    network as one process, because the all-reduced gradient is the exact full-batch one."""
    run = tmp_path / "ddp"
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    proc = subprocess.run([sys.executable, "-m", "frictionnet", "train", str(patterns_csv),
                           "--out", str(run), "--devices", "2", "--strategy", "ddp",
                           "--max-iterations", "200", "--target-error", "0", "--no-progress"],
                          capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "data-parallel: 2 processes" in proc.stdout
    ddp = NetworkEstimator.load(run / "weights.npz")
    assert ddp.metadata["devices"] == 2 and ddp.metadata["strategy"] == "ddp"
    assert ddp.metadata["world_size"] == 2
    assert ddp.metadata["iterations"] == 200 and ddp.metadata["stop_reason"] == "max_iterations"
    single = train_network(patterns_csv, TrainConfig(
        stopping=StoppingConfig(max_iterations=200, target_error=0.0),
        logging=LoggingConfig(progress_bar=False, log_figures=False)),
        out_dir=tmp_path / "one").estimator
    np.testing.assert_allclose(ddp.flat_weights, single.flat_weights, atol=1e-4)
    assert ddp.metadata["final_train_error"] == pytest.approx(
        single.metadata["final_train_error"], rel=1e-3)
    assert ddp.metadata["final_train_error"] < 0.1       # a trained network, not noise


@pytest.mark.parametrize("options, spec", [
    (["--hidden", "8"], {"inputs": ["force", "velocity"], "hidden": [8]}),
    (["--hidden", "8,8"], {"inputs": ["force", "velocity"], "hidden": [8, 8]}),
    (["--inputs", "velocity", "--hidden", "6"], {"inputs": ["velocity"], "hidden": [6]}),
])
def test_cli_train_other_specs(tmp_path, patterns_csv, capsys, options, spec):
    run = tmp_path / "run"
    rc = main(["train", str(patterns_csv), "--out", str(run), "--max-iterations", "40",
               "--target-error", "0", "--no-progress", *options])
    assert rc == 0
    out = capsys.readouterr().out
    assert "held-out last 20%: RMS friction error" in out and "relative error" in out
    est = NetworkEstimator.load(run / "weights.npz")
    assert est.spec.to_dict() == {**spec, "activation": "tanh", "output_activation": "tanh"}
    assert est.metadata["iterations"] == 40
    frame = synthetic_patterns(2000)
    assert np.all(np.isfinite(est.estimate_array(frame)))      # reads the spec's columns


@pytest.mark.parametrize("optimizer", ["lm", "lbfgs"])
def test_cli_train_optimizers_and_restarts(tmp_path, patterns_csv, capsys, optimizer):
    run = tmp_path / "run"
    rc = main(["train", str(patterns_csv), "--out", str(run), "--optimizer", optimizer,
               "--max-iterations", "15", "--restarts", "2", "--no-progress"])
    assert rc == 0
    out = capsys.readouterr().out
    assert f"optimizer {optimizer}" in out and "inner validation rows" in out
    m = NetworkEstimator.load(run / "weights.npz").metadata
    assert m["optimizer"] == optimizer and len(m["restarts"]) == 2


def test_cli_train_missing_input_column(tmp_path, patterns_csv, capsys):
    rc = main(["train", str(patterns_csv), "--out", str(tmp_path / "r"),
               "--inputs", "velocity,position"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "missing column 'position'" in err and not (tmp_path / "r").exists()


def test_cli_train_bad_spec_option(tmp_path, patterns_csv, capsys):
    assert main(["train", str(patterns_csv), "--out", str(tmp_path / "r"),
                 "--hidden", "4,x"]) == 2
    assert "--hidden" in capsys.readouterr().err
    assert main(["train", str(patterns_csv), "--out", str(tmp_path / "r"),
                 "--inputs", "speed"]) == 2
    assert "--inputs" in capsys.readouterr().err
