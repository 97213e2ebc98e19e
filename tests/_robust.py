"""Helpers of the tests/test_robust_*.py modules (not a test module): a small good input set
and the checks every refused command must pass: exit status 2, stderr ending in ONE
``frictionnet CMD: error:`` line naming the path/option/row, no traceback, nothing left over.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

from _helpers import run_main as run_main  # re-exported for the tests that use it
from _synthlog import make_log

from frictionnet._io import TMP_TAG
from frictionnet.cli import main
from frictionnet.estimators import TABLE1

ROOT = Path(__file__).resolve().parents[1]


def make_inputs(d: Path) -> Path:
    """LOG.csv (+ LOG.json), its patterns P.csv (+ P.json) and weights W.npz in ``d``."""
    make_log(d / "LOG.csv", n=600)
    assert main(["-q", "prepare", str(d / "LOG.csv"), "--out", str(d / "P.csv"),
                 "--no-plot"]) == 0
    TABLE1.save(d / "W.npz")
    return d


def copy_inputs(src: Path, dst: Path) -> Path:
    for f in src.iterdir():
        if f.is_file():
            shutil.copy(f, dst / f.name)
    return dst


def tree(d: Path) -> dict[str, bytes | None]:
    """Every file and folder under ``d`` (hidden ones too) with its content."""
    return {str(p.relative_to(d)): (p.read_bytes() if p.is_file() else None)
            for p in sorted(d.rglob("*")) if not p.is_fifo()}


def leftovers(d: Path) -> list[str]:
    """Temporary, stage or lock files under ``d``."""
    return [str(p) for p in d.rglob("*") if TMP_TAG in p.name or "frictionnet-lock" in p.name]


def run_cli(argv: Sequence[str], *, cwd: Path | None = None, timeout: float = 300,
            stdin: bytes | None = None) -> subprocess.CompletedProcess[bytes]:
    """``python -m frictionnet ARGV`` in a subprocess (this checkout first on the path)."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get(
        "PYTHONPATH", "")]), "PYTHONWARNINGS": "ignore"}
    return subprocess.run([sys.executable, "-m", "frictionnet", *argv], cwd=cwd, env=env,
                          input=stdin, capture_output=True, timeout=timeout)


def popen_cli(argv: Sequence[str], *, cwd: Path | None = None) -> subprocess.Popen[bytes]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get(
        "PYTHONPATH", "")]), "PYTHONWARNINGS": "ignore"}
    return subprocess.Popen([sys.executable, "-m", "frictionnet", *argv], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def assert_refused(status: int, err: str, command: str, needles: Sequence[str]) -> None:
    """Exit 2; stderr is one ``frictionnet COMMAND: error: ...`` line holding ``needles``."""
    assert status == 2, err
    assert "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[-1].startswith(f"frictionnet {command}: error: "), err
    for needle in needles:
        assert needle in lines[-1], err
    assert TMP_TAG not in lines[-1], err           # the user's path, never a temporary one
