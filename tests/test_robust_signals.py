"""Signals and staged runs, each in a real ``python -m frictionnet`` process (except the
start-up cases, simulated in this one): Ctrl-C (SIGINT) exits 130 and SIGTERM 143, one line,
with nothing half-written, at any moment — during start-up, training, numba's compiled
simulation and identification, an evaluation; an interrupted ``--overwrite`` run leaves the
previous folder byte for byte; a killed run's stage folder is removed by the next run; a
second run on the same RUN_DIR is refused while the first runs."""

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


def _training(patterns: Path, run: Path, tmp_path: Path, *options: str
              ) -> subprocess.Popen[bytes]:
    """``frictionnet train PATTERNS --out RUN [OPTIONS]`` for long (`LONG_TRAIN`), once it
    trains: its stage folder below ``tmp_path`` has a TensorBoard event file."""
    proc = popen_cli(["train", str(patterns), "--out", str(run), *options, *LONG_TRAIN])
    stage = run.parent.relative_to(tmp_path) / f".{run.name}.*stage*/tensorboard/*/events*"
    _wait_for(str(stage), tmp_path, proc)
    return proc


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
    proc = _training(patterns, run, tmp_path)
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
    proc = _training(patterns, run, tmp_path, "--overwrite")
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
    proc = _training(patterns, run, tmp_path, "--overwrite")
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
    proc = _training(patterns, tmp_path / "RUN", tmp_path)
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=120)
    assert proc.returncode == 130
    assert not list(tmp_path.rglob("*.npz")) and not list(tmp_path.rglob("*.png"))
    assert np.isfinite(proc.returncode)


# ----------------------------------------------------------------------------- any moment
def _stopped_line(err: str, command: str, word: str) -> None:
    """The last stderr line is the one line of a stopped run; no traceback."""
    assert "Traceback" not in err, err
    assert err.strip().splitlines()[-1].startswith(f"{command}: {word}"), err


@pytest.mark.parametrize("module, prog", [("frictionnet.cli._train", "frictionnet"),
                                          ("frictionnet.cli._rig", "frictionnet"),
                                          ("frictionnet._io", "frictionnet stability")])
def test_interrupt_during_start_up_is_one_line(module: str, prog: str,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    """Ctrl-C while the command modules are imported or the parser is built (start-up):
    exit 130, one line, no traceback (it used to print one)."""
    import importlib.abc
    import sys

    from frictionnet.cli import main

    class Interrupt(importlib.abc.MetaPathFinder):
        def find_spec(self, name: str, path: object = None, target: object = None) -> None:
            if name == module:
                raise KeyboardInterrupt

    saved = {k: v for k, v in sys.modules.items() if k == module}
    sys.modules.pop(module, None)
    finder = Interrupt()
    sys.meta_path.insert(0, finder)
    try:
        status = main(["stability"])
    finally:
        sys.meta_path.remove(finder)
        sys.modules.update(saved)
    err = capsys.readouterr().err
    assert status == 130
    assert err == f"{prog}: interrupted; no output written\n"


def test_interrupt_while_python_m_imports_the_cli(tmp_path: Path) -> None:
    """``python -m frictionnet``: Ctrl-C while ``frictionnet.cli`` itself is imported."""
    import os
    import sys

    code = ("import importlib.abc, runpy, sys\n"
            "class I(importlib.abc.MetaPathFinder):\n"
            "    def find_spec(self, name, path=None, target=None):\n"
            "        if name == 'frictionnet.cli':\n"
            "            raise KeyboardInterrupt\n"
            "sys.meta_path.insert(0, I())\n"
            "sys.argv = ['frictionnet', 'stability']\n"
            "runpy.run_module('frictionnet', run_name='__main__')\n")
    root = Path(__file__).resolve().parents[1]
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": str(root)})
    assert proc.returncode == 130, proc.stderr.decode()
    assert proc.stderr.decode() == "frictionnet: interrupted\n"


@pytest.mark.parametrize("sig, status, word", [(signal.SIGINT, 130, "interrupted"),
                                               (signal.SIGTERM, 143, "terminated")],
                         ids=["SIGINT", "SIGTERM"])
def test_signal_right_after_start(sig: int, status: int, word: str, tmp_path: Path) -> None:
    """A signal while the process is still starting (imports, parser): one line — or,
    before the interpreter itself has started (Python's own ``site`` import, the first
    tenths of a second, before any line of frictionnet runs), Python's own handling; never
    output."""
    for delay in (0.1, 0.3, 0.6, 1.0):
        proc = popen_cli(["simulate", "--out", str(tmp_path / "S.csv")], cwd=tmp_path)
        time.sleep(delay)
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=120)
        text = err.decode()
        if "Fatal Python error: init_import_site" in text or proc.returncode == -sig:
            assert not (tmp_path / "S.csv").exists()       # the interpreter was starting
            continue
        assert "Traceback" not in text, text
        assert proc.returncode == status, text
        if proc.returncode == status:
            _stopped_line(text, "frictionnet" if "simulate:" not in text
                          else "frictionnet simulate", word)
        assert not (tmp_path / "S.csv").exists() and not leftovers(tmp_path)


@pytest.mark.parametrize("sig, status, word", [
    pytest.param(signal.SIGINT, 130, "interrupted", marks=pytest.mark.slow),
    (signal.SIGTERM, 143, "terminated")], ids=["SIGINT", "SIGTERM"])
def test_signal_during_the_compiled_simulation_keeps_the_previous_log(
        sig: int, status: int, word: str, tmp_path: Path) -> None:
    """SIGTERM (or Ctrl-C) while numba's kernel runs: delivered when the kernel returns,
    exit 143 (130), one line; the previous log, its JSON and figure are byte for byte."""
    out = tmp_path / "S.csv"
    done = run_cli(["simulate", "--out", str(out)], cwd=tmp_path)
    assert done.returncode == 0, done.stderr.decode()
    before = tree(tmp_path)
    # a 600 s excitation at 100 sub-steps per period: seconds inside the kernel (a 200 s one
    # took 4.2 s in all with the faster plant: it could end before the signal, which then
    # met the default handler of a process on its way out)
    proc = popen_cli(["simulate", "--out", str(out), "--trajectory", "excitation",
                      "--duration", "600", "--substeps", "100"], cwd=tmp_path)
    time.sleep(5.0)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == status, err.decode()
    _stopped_line(err.decode(), "frictionnet simulate", word)
    assert tree(tmp_path) == before and not leftovers(tmp_path)


@pytest.mark.slow  # 13–14 s: two processes; CI's slow tier runs it
def test_sigterm_during_identify_is_one_line(tmp_path: Path) -> None:
    """SIGTERM while identify's compiled kernels run: exit 143, one line (it used to end
    in a traceback and exit 1); the twin and report of an earlier run stay."""
    log = tmp_path / "LOG.csv"
    assert run_cli(["simulate", "--out", str(log), "--no-plot", "--trajectory",
                    "excitation", "--duration", "20"], cwd=tmp_path).returncode == 0
    (tmp_path / "twin.toml").write_text("earlier twin\n")
    (tmp_path / "rep.json").write_text("{}\n")
    before = tree(tmp_path)
    for delay in (3.0, 8.0):
        proc = popen_cli(["identify", str(log), "--out", str(tmp_path / "twin.toml"),
                          "--json", str(tmp_path / "rep.json")], cwd=tmp_path)
        time.sleep(delay)
        if proc.poll() is not None:       # finished already on a fast machine
            break
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=300)
        assert proc.returncode == 143, err.decode()
        _stopped_line(err.decode(), "frictionnet identify", "terminated")
        assert tree(tmp_path) == before and not leftovers(tmp_path)


def test_interrupted_evaluate_keeps_the_previous_figures_and_report(tmp_path: Path) -> None:
    from frictionnet.estimators import TABLE1

    TABLE1.save(tmp_path / "W.npz")
    # a 60 s reference: the run takes about 15 s warm (the paper's 8 s one, 5 s, can end
    # before the signal arrives)
    t = np.arange(0.0, 60.0, 1e-3)
    np.savetxt(tmp_path / "REF.csv", np.c_[t, 0.2 * np.sin(2 * np.pi * 0.25 * t)],
               delimiter=",", header="t,yd", comments="")
    figs = tmp_path / "figs"
    figs.mkdir()
    (figs / "fig13_tracking_error.png").write_bytes(b"earlier figure")
    (tmp_path / "E.md").write_text("earlier report")
    before = tree(tmp_path)
    proc = popen_cli(["evaluate", "--weights", str(tmp_path / "W.npz"), "--plots", str(figs),
                      "--report", str(tmp_path / "E.md"), "--sweep", "--trajectory",
                      str(tmp_path / "REF.csv")], cwd=tmp_path)
    time.sleep(6.0)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 130, err.decode()
    _stopped_line(err.decode(), "frictionnet evaluate", "interrupted")
    assert tree(tmp_path) == before and not leftovers(tmp_path)


@pytest.mark.slow
def test_no_lock_file_after_an_interrupted_train(patterns: Path, tmp_path: Path) -> None:
    proc = _training(patterns, tmp_path / "RUN", tmp_path)
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=120)
    assert proc.returncode == 143
    assert not list(tmp_path.glob(".*frictionnet-lock")) and not leftovers(tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("sig, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)],
                         ids=["SIGINT", "SIGTERM"])
def test_signal_at_every_moment_of_a_simulation(sig: int, status: int, tmp_path: Path) -> None:
    """A sweep of delays over start-up, imports, the kernel and the writing: always the
    status and one line (a KeyboardInterrupt through an extension's C code used to end the
    process with the signal itself, one inside a finalizer to be printed and lost)."""
    out = tmp_path / "S.csv"
    for k in range(16):
        proc = popen_cli(["simulate", "--out", str(out), "--trajectory", "excitation",
                          "--duration", "60", "--substeps", "50"], cwd=tmp_path)
        time.sleep(0.3 * k)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=300)
        text = err.decode()
        assert "Traceback" not in text and "Exception ignored" not in text, text
        done = proc.returncode == 0 or (proc.returncode == -sig and not text and out.exists())
        if proc.returncode == -sig and not text and not done:   # before frictionnet ran
            assert not out.exists() and not leftovers(tmp_path)
            continue
        if done:      # finished before the signal (or it hit the interpreter's shut-down)
            assert out.with_suffix(".json").exists() and out.with_suffix(".png").exists()
            assert not leftovers(tmp_path)
            out.unlink()
            out.with_suffix(".json").unlink()
            out.with_suffix(".png").unlink()
            continue
        assert proc.returncode == status, text
        assert len(text.strip().splitlines()) == 1, text
        assert not out.exists() and not leftovers(tmp_path)
