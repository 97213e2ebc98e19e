"""Write docs/examples/rig.csv: a log as a data logger writes it, for the README's "own log" block.

Usage: .venv/bin/python scripts/make_example_log.py [OUT.csv]

A 10 s closed-loop run of the paper's rig on the excitation trajectory (cascade controller,
LuGre friction, sensor noise, seed 3), written with a logger's names and units and its
resolution: ``time`` [ms], ``pos`` [mm, 0.1 µm], ``p_A`` and ``p_B`` [bar, 1 mbar]. No
sidecar JSON: like a real log, it says nothing about the rig (mass and area come from the
command line).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

from frictionnet.rig import paper_rig, simulate
from frictionnet.trajectory import excitation_trajectory

DEFAULT_OUT = Path(__file__).resolve().parents[1] / "docs" / "examples" / "rig.csv"


def build(duration_s: float = 10.0, seed: int = 3) -> pd.DataFrame:
    log = simulate(paper_rig(), excitation_trajectory(duration_s, seed=seed), seed=seed)
    f = log.frame
    return pd.DataFrame({
        "time": np.round(f["t"].to_numpy() * 1e3).astype(np.int64),
        "pos": np.round(f["y"].to_numpy() * 1e3, 4),
        "p_A": np.round(f["pa"].to_numpy() / 1e5, 3),
        "p_B": np.round(f["pb"].to_numpy() / 1e5, 3),
    })


def main(argv: list[str]) -> int:
    out = Path(argv[0]) if argv else DEFAULT_OUT
    build().to_csv(out, index=False, lineterminator="\n")
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
