"""Helpers the tests share (not a test module): synthetic training patterns, copies of
session fixtures' files."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pandas as pd


def synthetic_patterns(n: int, seed: int = 0) -> pd.DataFrame:
    """Smooth friction-like patterns (t [s], force [N], velocity [m/s], friction [N]): Stribeck
    + viscous friction of a sinusoidal motion at 1 kHz, with measurement noise.
    """
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-3
    v = 0.5 * np.sin(2 * np.pi * 0.5 * t) + 0.1 * np.sin(2 * np.pi * 1.7 * t)
    fr = (250 + 100 * np.exp(-(v / 0.01) ** 2)) * np.tanh(v / 1e-3) + 1000 * v
    force = fr + 2000 * np.sin(2 * np.pi * 0.8 * t) + rng.normal(0, 20, n)
    return pd.DataFrame({"t": t, "force": force, "velocity": v,
                         "friction": fr + rng.normal(0, 5, n)})


def copy_to(src: Path, dst: Path) -> Path:
    """Copy a (session fixture's) file and its sidecar JSON, if any, into the folder ``dst``."""
    out = Path(shutil.copy(src, dst / src.name))
    side = src.with_suffix(".json")
    if side.is_file():
        shutil.copy(side, dst / side.name)
    return out
