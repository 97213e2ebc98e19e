"""Helpers the tests share (not a test module): synthetic training patterns, copies of
session fixtures' files."""

from __future__ import annotations

import shutil
from pathlib import Path

from frictionnet.bench import synthetic_patterns

__all__ = ["copy_to", "synthetic_patterns"]


def copy_to(src: Path, dst: Path) -> Path:
    """Copy a (session fixture's) file and its sidecar JSON, if any, into the folder ``dst``."""
    out = Path(shutil.copy(src, dst / src.name))
    side = src.with_suffix(".json")
    if side.is_file():
        shutil.copy(side, dst / side.name)
    return out
