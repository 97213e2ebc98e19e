"""Signals and staged runs, each in a real ``python -m frictionnet`` process:
Ctrl-C (SIGINT) during training exits 130 and SIGTERM 143 with nothing half-written (no
weights after the interrupt, no RUN_DIR, no stage folder); an interrupted ``--overwrite`` run
leaves the previous folder byte for byte; a killed run's stage folder is removed by the next
run; a second run on the same RUN_DIR is refused while the first runs."""

from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from _helpers import synthetic_patterns
from _robust import leftovers, popen_cli, run_cli, tree

LONG_TRAIN = ["--max-iterations", "100000000", "--target-error", "0"]


@pytest.fixture(scope="module")
def patterns(tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp("pat") / "P.csv"
    synthetic_patterns(1000).to_csv(p, index=False)
    return p


def _wait_for(pattern: str, d: Path, proc: subprocess.Popen[bytes], timeout: float = 120
              ) -> None:
    """Until ``d.glob(pattern)`` finds something (training has started)."""
    t0 = time.monotonic()
    while not list(d.glob(pattern)):
        assert proc.poll() is None, proc.communicate()[1].decode()
        if time.monotonic() - t0 > timeout:
            proc.kill()
            raise AssertionError(f"the run did not start: {proc.communicate()[1].decode()}")
        time.sleep(0.05)
    time.sleep(0.3)


def _one_error_line(err: str, command: str, word: str) -> None:
    assert "Traceback" not in err, err
    assert err.strip().splitlines()[-1].startswith(f"frictionnet {command}: {word}"), err


@pytest.mark.parametrize("sig, status, word", [
    (signal.SIGINT, 130, "interrupted"),
    pytest.param(signal.SIGTERM, 143, "terminated", marks=pytest.mark.slow)],
    ids=["SIGINT", "SIGTERM"])
def test_signal_during_training_writes_nothing(sig: int, status: int, word: str,
                                               patterns: Path, tmp_path: Path) -> None:
    run = tmp_path / "new" / "RUN"
    proc = popen_cli(["train", str(patterns), "--out", str(run), *LONG_TRAIN])
    _wait_for("new/.RUN.*stage*/tensorboard/*/events*", tmp_path, proc)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == status, err.decode()
    _one_error_line(err.decode(), "train", word)
    assert b"wrote" not in out                             # no weights after the interrupt
    assert not run.exists() and not (tmp_path / "new").exists()
    assert not leftovers(tmp_path)


@pytest.mark.slow
def test_interrupted_overwrite_keeps_the_previous_run(patterns: Path, tmp_path: Path) -> None:
    run = tmp_path / "RUN"
    done = run_cli(["train", str(patterns), "--out", str(run), "--max-iterations", "20"])
    assert done.returncode == 0, done.stderr.decode()
    before = tree(run)
    proc = popen_cli(["train", str(patterns), "--out", str(run), "--overwrite", *LONG_TRAIN])
    _wait_for(".RUN.*stage*/tensorboard/*/events*", tmp_path, proc)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err.decode()
    assert tree(run) == before and not leftovers(tmp_path)


@pytest.mark.slow
def test_killed_run_leaves_old_folder_and_next_run_cleans_up(patterns: Path,
                                                             tmp_path: Path) -> None:
    """SIGKILL cannot be handled: the previous RUN_DIR stays intact (the run was staged);
    the hidden stage folder it leaves is removed by the next run on RUN_DIR."""
    run = tmp_path / "RUN"
    assert run_cli(["train", str(patterns), "--out", str(run),
                    "--max-iterations", "20"]).returncode == 0
    before = tree(run)
    proc = popen_cli(["train", str(patterns), "--out", str(run), "--overwrite", *LONG_TRAIN])
    _wait_for(".RUN.*stage*/tensorboard/*/events*", tmp_path, proc)
    proc.kill()
    proc.communicate(timeout=60)
    assert tree(run) == before
    assert leftovers(tmp_path)                              # the killed run's stage folder
    again = run_cli(["train", str(patterns), "--out", str(run), "--overwrite",
                     "--max-iterations", "20", "--seed", "1"])
    assert again.returncode == 0, again.stderr.decode()
    assert not leftovers(tmp_path)
    assert tree(run) != before                              # the new run replaced the old


@pytest.mark.slow
def test_second_run_on_the_same_folder_is_refused(patterns: Path, tmp_path: Path) -> None:
    run = tmp_path / "RUN"
    first = popen_cli(["train", str(patterns), "--out", str(run), *LONG_TRAIN])
    try:
        _wait_for(".RUN.*stage*/tensorboard/*/events*", tmp_path, first)
        second = run_cli(["train", str(patterns), "--out", str(run), "--overwrite",
                          "--max-iterations", "5"], timeout=120)
        err = second.stderr.decode()
        assert second.returncode == 2, err
        _one_error_line(err, "train", "error:")
        assert str(run) in err and "another frictionnet run" in err
        assert len(err.strip().splitlines()) == 1
    finally:
        first.send_signal(signal.SIGINT)
        first.communicate(timeout=120)
    assert first.returncode == 130
    assert not run.exists() and not leftovers(tmp_path)


@pytest.mark.slow
def test_interrupted_demo_keeps_the_previous_folder(tmp_path: Path) -> None:
    out = tmp_path / "D"
    out.mkdir()
    (out / "report.md").write_text("old report")
    proc = popen_cli(["demo", "--out", str(out), "--overwrite", "--duration", "10",
                      "--restarts", "1", "--max-iterations", "100000000", "--target-error", "0",
                      "--no-sweep"])
    _wait_for(".D.*stage*/training_log.csv", tmp_path, proc, timeout=240)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err.decode()
    _one_error_line(err.decode(), "demo", "interrupted")
    assert tree(out) == {"report.md": b"old report"} and not leftovers(tmp_path)


@pytest.mark.slow
def test_weights_file_never_half_written_on_interrupt(patterns: Path, tmp_path: Path) -> None:
    """An interrupted run writes no weights anywhere (not even in the stage folder it drops)."""
    proc = popen_cli(["train", str(patterns), "--out", str(tmp_path / "RUN"), *LONG_TRAIN])
    _wait_for(".RUN.*stage*/tensorboard/*/events*", tmp_path, proc)
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=120)
    assert proc.returncode == 130
    assert not list(tmp_path.rglob("*.npz")) and not list(tmp_path.rglob("*.png"))
    assert np.isfinite(proc.returncode)
