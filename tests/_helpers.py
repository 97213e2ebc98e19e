"""Helpers the tests share (not a test module): synthetic training patterns, copies of
session fixtures' files, the command line run in this process."""

from __future__ import annotations

import shutil
from collections.abc import Sequence
from pathlib import Path

import pytest

from frictionnet.bench import synthetic_patterns
from frictionnet.cli import main

__all__ = ["copy_to", "run_main", "synthetic_patterns"]


def copy_to(src: Path, dst: Path) -> Path:
    """Copy a (session fixture's) file and its sidecar JSON, if any, into the folder ``dst``."""
    out = Path(shutil.copy(src, dst / src.name))
    side = src.with_suffix(".json")
    if side.is_file():
        shutil.copy(side, dst / side.name)
    return out


def run_main(argv: Sequence[object], capsys: pytest.CaptureFixture[str]
             ) -> tuple[int, str, str]:
    """``frictionnet ARGV`` in this process, every argument as ``str``: (status, stdout,
    stderr)."""
    capsys.readouterr()
    try:
        status = main([str(a) for a in argv])
    except SystemExit as exc:      # argparse usage errors
        status = exc.code
    cap = capsys.readouterr()
    return int(status), cap.out, cap.err
