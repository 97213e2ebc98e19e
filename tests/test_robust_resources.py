"""Resource bounds: what cannot fit the machine (cores, memory estimated from sizes, run time
estimated from sizes) is refused up front with exit 2 naming the options; long but legal runs
announce an estimate and show progress; a full disk or a file-size limit met while writing is
one line naming the file, with nothing half-written."""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest
from _robust import ROOT, assert_refused, leftovers, run_main, tree

from frictionnet.cli import _common
from frictionnet.errors import InputError


@pytest.mark.parametrize("argv, needles", [
    (["train", "@/P.csv", "--out", "@/RUN", "--devices", "64"], ["--devices 64", "core"]),
    (["train", "@/P.csv", "--out", "@/RUN", "--devices", "64", "--strategy", "ddp"],
     ["--devices 64"]),
    (["simulate", "--out", "@/O.csv", "--ts", "1e-9"], ["--ts 1e-09", "memory"]),
    (["simulate", "--out", "@/O.csv", "--trajectory", "excitation", "--duration", "1e12"],
     ["--duration 1e+12", "memory"]),
    (["simulate", "--out", "@/O.csv", "--substeps", "1e8"], ["--substeps 100000000"]),
    (["simulate", "--out", "@/O.csv", "--ts", "1e-4", "--substeps", "100000"],
     ["--substeps 100000", "sub-step"]),
    (["evaluate", "--weights", "@/W.npz", "--ts", "1e-9"], ["--ts 1e-09", "memory"]),
    (["demo", "--out", "@/D", "--duration", "1e12"], ["--duration 1e+12", "memory"]),
], ids=["devices", "devices-ddp", "sim-ts", "sim-duration", "sim-substeps", "sim-substep-size",
        "evaluate-ts", "demo-duration"])
def test_too_big_for_the_machine_is_refused(argv: list[str], needles: list[str], d: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    before = tree(d)
    status, out, err = run_main([a.replace("@", str(d)) for a in argv], capsys)
    assert_refused(status, err, argv[0], needles)
    assert out == "" and tree(d) == before and not leftovers(d)


def test_memory_bound_uses_available_memory(d: Path, capsys: pytest.CaptureFixture[str],
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    """With 10 MB available, the default 40 s excitation log (40 001 samples × 1000 B)
    does not fit and is refused; with 100 MB it does."""
    n, seconds = _common.check_simulation_size(40.0, 1e-3, None)
    assert n == 40001 and seconds == pytest.approx(40001 * 10 * 100e-9)
    monkeypatch.setattr(_common, "available_memory_bytes", lambda: 10 * 2**20)
    status, _, err = run_main(["simulate", "--out", str(d / "O.csv"), "--trajectory",
                               "excitation", "--no-plot"], capsys)
    assert_refused(status, err, "simulate", ["4e+04 samples", "38.1 MiB", "10 MiB"])


def test_simulation_estimates() -> None:
    """Samples = duration/ts + 1; default sub-steps ⌈ts / 0.1 ms⌉; time adds over runs."""
    n, s = _common.check_simulation_size(8.0, 5e-4, None, runs=3)
    assert n == 16001 and s == pytest.approx(3 * 16001 * 5 * 100e-9)
    n, s = _common.check_simulation_size(8.0, 1e-3, 1000)
    assert s == pytest.approx(8001 * 1000 * 100e-9)
    with pytest.raises(InputError, match="would run for at least"):
        _common.check_simulation_size(8.0, 1e-3, 10_000, runs=200_000)


def test_devices_bound_is_the_cpu_count(monkeypatch: pytest.MonkeyPatch) -> None:
    cores = _common.cpu_count()
    assert 1 <= cores <= (__import__("os").cpu_count() or cores)
    _common.check_devices(cores) if _common.available_memory_bytes() is None or \
        _common.available_memory_bytes() > cores * _common.TRAIN_PROCESS_BYTES else None
    with pytest.raises(InputError, match=f"--devices {cores + 1}"):
        _common.check_devices(cores + 1)
    monkeypatch.setattr(_common, "available_memory_bytes", lambda: 100 * 2**20)
    with pytest.raises(InputError, match="memory"):
        _common.check_devices(1)


def test_available_memory_is_plausible() -> None:
    mem = _common.available_memory_bytes()
    assert mem is not None and 50 * 2**20 < mem < 2**50


def test_long_simulation_announces_its_estimate(d: Path, capsys: pytest.CaptureFixture[str],
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(_common, "ANNOUNCE_SECONDS", 0.0)
    status, out, err = run_main(["--progress", "simulate", "--out", str(d / "O.csv"),
                                 "--no-plot"], capsys)
    assert status == 0, err
    assert "simulating 8 s at ts = 0.001 s: about" in err
    status, out, err = run_main(["simulate", "--out", str(d / "O2.csv"), "--no-plot"], capsys)
    assert status == 0 and "simulating" not in err       # stderr is not a terminal here


def test_restarts_show_progress_with_an_estimate(d: Path, capsys: pytest.CaptureFixture[str],
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    """``--restarts N`` says which restart runs and how long the rest will take."""
    import frictionnet.network._fit as tr

    clock = iter(range(0, 10_000, 10))              # every restart "takes" 10 s
    monkeypatch.setattr(tr, "_clock", lambda: float(next(clock)))
    status, out, err = run_main(["train", str(d / "P.csv"), "--out", str(d / "RUN"),
                                 "--max-iterations", "3", "--restarts", "4"], capsys)
    assert status == 0, err
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith("warning: ")]
    assert lines[0] == "restart 1/4 (seed 0)"
    # after k restarts of 10 s each, (4 - k) × 10 s are left
    assert lines[1:] == [f"restart {k + 1}/4 (seed {k}), about {(4 - k) * 10} s left"
                         for k in range(1, 4)]
    assert len(list((d / "RUN").glob("restart-*"))) == 4


# ----------------------------------------------------------------------------- full disks
def _limited(limit: int) -> Callable[[], None]:
    def apply() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return apply


#: command -> (argv, the file-size limit [bytes], the output the message names)
FSIZE = {
    "simulate": (["simulate", "--out", "@/S.csv"], 100_000, "S.csv"),
    "prepare": (["prepare", "@/LOG.csv", "--out", "@/Q.csv"], 30_000, "Q.csv"),
    "fit-baseline": (["fit-baseline", "@/P.csv", "--json", "@/B.json"], 300, "B.json"),
    "export": (["export", "@/W.npz", "--format", "json", "--out", "@/w.json"], 300, "w.json"),
    "stability": (["stability", "--json", "@/T.json"], 300, "T.json"),
    "train": (["train", "@/P.csv", "--out", "@/RUN", "--max-iterations", "5"], 20_000, "RUN"),
    "rig init": (["rig", "init", "--out", "@/R.toml"], 500, "R.toml"),
}


@pytest.mark.parametrize("cmd", sorted(FSIZE))
def test_file_size_limit_names_the_file(cmd: str, d: Path) -> None:
    """``ulimit -f``: write() fails with EFBIG and no file name (TensorBoard's writer thread
    too); the message names the output, one line, nothing half-written is left."""
    argv, limit, name = FSIZE[cmd]
    before = tree(d)
    proc = subprocess.run([sys.executable, "-m", "frictionnet",
                           *[a.replace("@", str(d)) for a in argv]],
                          capture_output=True, timeout=300, preexec_fn=_limited(limit),
                          env={**os.environ, "PYTHONPATH": str(ROOT),
                               "PYTHONDONTWRITEBYTECODE": "1"})
    err = proc.stderr.decode()
    err = "\n".join(ln for ln in err.splitlines() if not ln.startswith("warning: "))
    assert_refused(proc.returncode, err, cmd, [str(d / name), "File too large"])
    assert tree(d) == before and not leftovers(d)
