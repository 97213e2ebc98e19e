"""Synthetic log with known truth for the data/baseline tests (not a test module)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

M_KG = 20.66
A_M2 = 7.6576e-4
FC_N = 250.0
FV_NS_PER_M = 1000.0
EPS_M_PER_S = 0.005


def truth(t: np.ndarray) -> dict[str, np.ndarray]:
    """Smooth position with analytic derivatives and a smooth friction law."""
    w1, w2 = 2 * np.pi * 0.5, 2 * np.pi * 1.3
    y = 0.1 * np.sin(w1 * t) + 0.05 * np.sin(w2 * t)
    v = 0.1 * w1 * np.cos(w1 * t) + 0.05 * w2 * np.cos(w2 * t)
    a = -0.1 * w1**2 * np.sin(w1 * t) - 0.05 * w2**2 * np.sin(w2 * t)
    fric = FC_N * np.tanh(v / EPS_M_PER_S) + FV_NS_PER_M * v
    return {"y": y, "v": v, "a": a, "friction": fric, "force": M_KG * a + fric}


def make_log(path: Path, n: int = 4000, *, seed: int = 0, sidecar: bool = True,
             ts_s: float = 1e-3, noise: bool = True) -> pd.DataFrame:
    """Write a (t, y, pa, pb, true_friction, true_v) log like the rig's, with its LOG.json."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * ts_s
    tr = truth(t)
    dp = tr["force"] / A_M2
    sy, sp = (5e-6, 2e4) if noise else (0.0, 0.0)
    frame = pd.DataFrame({
        "t": t, "y": tr["y"] + rng.normal(0, sy, n),
        "pa": 5e6 + 0.5 * dp + rng.normal(0, sp, n), "pb": 5e6 - 0.5 * dp + rng.normal(0, sp, n),
        "true_friction": tr["friction"], "true_v": tr["v"],
    })
    frame.to_csv(path, index=False, float_format="%.12g")
    if sidecar:
        meta = {"format": "frictionnet-log", "format_version": 1, "sample_period_s": ts_s,
                "columns": {"t": "s", "y": "m", "pa": "Pa", "pb": "Pa", "true_friction": "N",
                            "true_v": "m/s"},
                "rig": {"mass_kg": M_KG, "area_m2": A_M2}}
        path.with_suffix(".json").write_text(json.dumps(meta))
    return frame
