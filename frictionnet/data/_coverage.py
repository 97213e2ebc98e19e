"""`data_warnings`: training data that cannot identify a friction model (one direction, too
few speed levels, stick only).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

__all__ = ["data_warnings"]


def data_warnings(frame: pd.DataFrame, *, stick_speed_m_per_s: float = 1e-3,
                  min_speed_levels: int = 3) -> list[str]:
    """Warnings about training data that cannot identify a friction model.

    - one-direction data: the velocity never changes sign (friction of the other direction is
      extrapolated);
    - too few distinct speed levels: fewer than ``min_speed_levels`` distinct moving speeds
      (|v| binned on a log scale, 4 bins per decade, a bin counting if it holds ≥ 1 % of the
      moving samples) — a Stribeck or viscous curve is not identifiable from one or two;
    - stick-only data: every |v| is below ``stick_speed_m_per_s`` (nothing but stick).

    Parameters
    ----------
    frame : DataFrame
        Patterns with a ``velocity`` column [m/s].
    stick_speed_m_per_s : float
        Speed below which a sample counts as stuck [m/s].
    min_speed_levels : int
        Minimum number of distinct speed levels.
    """
    if "velocity" not in frame.columns or len(frame) == 0:
        return []
    v = frame["velocity"].to_numpy(float)
    moving = np.abs(v) >= stick_speed_m_per_s
    out = []
    if not np.any(moving):
        return [f"stick-only data: every |velocity| is below {stick_speed_m_per_s:g} m/s"]
    vm = v[moving]
    if np.all(vm > 0) or np.all(vm < 0):
        out.append("one-direction data: the velocity never changes sign, so friction in the "
                   "other direction is extrapolated")
    bins = np.floor(4.0 * np.log10(np.abs(vm))).astype(int)
    _, counts = np.unique(bins, return_counts=True)
    levels = int(np.sum(counts >= 0.01 * len(vm)))
    if levels < min_speed_levels:
        out.append(f"too few distinct speed levels: {levels} (fewer than {min_speed_levels}); "
                   "the friction–velocity curve is not identifiable")
    return out
