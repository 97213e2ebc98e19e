"""``frictionnet simulate`` end to end (docs/SPEC.md §8)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from frictionnet.cli import main
from frictionnet.rig import LOG_COLUMNS, read_log_file


def test_simulate_writes_log_and_metadata(tmp_path, capsys):
    out = tmp_path / "LOG.csv"
    assert main(["simulate", "--out", str(out), "--seed", "3"]) == 0
    line = capsys.readouterr().out.strip()
    assert "rms tracking error" in line and len(line.splitlines()) == 1
    frame = pd.read_csv(out)
    assert list(frame.columns) == list(LOG_COLUMNS)
    assert len(frame) == 8001 and frame["t"].iloc[-1] == pytest.approx(8.0)
    meta = json.loads((tmp_path / "LOG.json").read_text())
    assert meta["format"] == "frictionnet-log" and meta["seed"] == 3
    assert meta["n_samples"] == 8001 and meta["columns"] == LOG_COLUMNS
    rms = float(np.sqrt(np.mean((frame["true_y"] - frame["yd"]) ** 2)))
    assert f"{rms * 1e3:.4g} mm" in line  # the summary reports the log's own figure
    assert 1e-3 < rms < 2e-3  # plain CC on the paper run: ≈ 1.5 mm
    assert (tmp_path / "LOG.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_simulate_no_plot_and_plot_path(tmp_path):
    assert main(["simulate", "--out", str(tmp_path / "a.csv"), "--no-plot"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv", "a.json"]
    fig = tmp_path / "figs" / "run.png"
    assert main(["simulate", "--out", str(tmp_path / "b.csv"), "--plot", str(fig)]) == 0
    assert fig.stat().st_size > 10_000 and not (tmp_path / "b.png").exists()


def test_simulate_oracle_excitation_stribeck(tmp_path):
    out = tmp_path / "ex.csv"
    args = ["simulate", "--out", str(out), "--controller", "oracle", "--trajectory",
            "excitation", "--duration", "5", "--friction", "stribeck", "--ts", "0.0005",
            "--lambda", "30", "--substeps", "10"]
    assert main(args) == 0
    log = read_log_file(out)
    assert log.metadata["n_samples"] == 10001
    assert log.metadata["friction"]["model"] == "stribeck"
    assert log.metadata["rig"]["substeps"] == 10
    assert log.metadata["controller"]["gains"]["lambda_per_s"] == 30.0
    assert log.tracking_error_rms_m() < 5e-4


def test_simulate_ccnn_with_weights(tmp_path):
    from frictionnet.estimators import NetworkEstimator

    weights = NetworkEstimator.table1().save(tmp_path / "w.npz")
    out = tmp_path / "nn.csv"
    assert main(["simulate", "--out", str(out), "--controller", "ccnn",
                 "--weights", str(weights), "--amplitude", "0.1"]) == 0
    meta = read_log_file(out).metadata
    assert meta["controller"]["variant"] == "ccnn"
    assert meta["trajectory"]["y_knots_m"][1] == 0.1


@pytest.mark.parametrize("bad", [
    ["--ts", "0"],
    ["--ts", "-0.001"],
    ["--lambda", "-1"],
    ["--substeps", "0"],
    ["--seed", "-2"],
    ["--controller", "ccnn"],                      # no weights
    ["--weights", "w.npz"],                        # weights without ccnn
    ["--controller", "ccnn", "--weights", "missing.npz"],
    ["--amplitude", "0.7"],                        # beyond the stroke
    ["--controller", "pid"],                       # argparse choice
    ["--trajectory", "excitation", "--amplitude", "5e-5"],   # no move can be drawn
    ["--trajectory", "excitation", "--duration", "0.1"],
    ["--plot", "fig.jpg"],                         # the figure is a PNG
])
def test_simulate_bad_option_exit_2_nothing_written(tmp_path, bad, capsys):
    out = tmp_path / "LOG.csv"
    with pytest.raises(SystemExit) as exc:
        sys.exit(main(["simulate", "--out", str(out), *bad]))
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(("frictionnet simulate: error:", "usage:"))
    assert len(err.splitlines()) == 1 or err.startswith("usage:")
    if bad[-1] in ("5e-5", "0.1"):
        assert ("--amplitude" if bad[-1] == "5e-5" else "--duration") in err
    assert list(tmp_path.iterdir()) == []


def test_simulate_out_must_be_csv(tmp_path):
    assert main(["simulate", "--out", str(tmp_path / "log.txt")]) == 2
    assert list(tmp_path.iterdir()) == []


def test_console_script_subprocess(tmp_path):
    out = tmp_path / "sub" / "LOG.csv"
    res = subprocess.run([sys.executable, "-m", "frictionnet", "simulate", "--out", str(out),
                          "--trajectory", "excitation", "--duration", "2"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert out.exists() and out.with_suffix(".json").exists()
