"""Helpers of the fleet tests (not a test module): tiny simulated fleets, the fast per-log
options, running the CLI in this process, and the demo-fleet script.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Sequence
from pathlib import Path

from _helpers import run_main as run_main  # re-exported for the tests that use it

from frictionnet.rig import LuGreFriction, RigConfig, paper_rig, save_rig, simulate
from frictionnet.trajectory import excitation_trajectory

ROOT = Path(__file__).resolve().parents[1]
#: The per-log chain at its cheapest: one baseline, no replays, no second experiment.
FAST = ["--models", "coulomb-viscous", "--no-validate", "--no-refine", "--no-second"]


def write_log(path: Path, *, rig: RigConfig | None = None, seconds: float = 8.0,
              seed: int = 1) -> Path:
    """A closed-loop excitation log (LOG.csv + LOG.json) of ``rig`` (default: the paper's)."""
    traj = excitation_trajectory(seconds, seed=seed)
    simulate(rig or paper_rig(), traj, seed=seed).write(path)
    return path


def corrupt(path: Path) -> Path:
    """Cut a log off in the middle of a row (a logger losing power)."""
    data = path.read_bytes()
    path.write_bytes(data[: int(0.6 * len(data))] + b"\n")
    return path


def make_fleet(root: Path, plan: dict[str, Sequence[str]], *, seconds: float = 12.0,
               corrupt_logs: Sequence[tuple[str, str]] = (), rigs: dict[str, RigConfig]
               | None = None, rig_file: bool = True) -> Path:
    """``root/ACTUATOR/DATE.csv`` for ``plan`` (actuator -> dates), ``ACTUATOR/rig.toml``."""
    for k, (actuator, dates) in enumerate(plan.items()):
        (root / actuator).mkdir(parents=True, exist_ok=True)
        if rig_file:
            save_rig(RigConfig(friction=LuGreFriction()), root / actuator / "rig.toml")
        for j, date in enumerate(dates):
            p = write_log(root / actuator / f"{date}.csv",
                          rig=(rigs or {}).get(actuator), seconds=seconds,
                          seed=10 * k + j + 1)
            if (actuator, date) in corrupt_logs:
                corrupt(p)
    return root


def demo_script():
    """``scripts/make_demo_fleet.py`` as a module."""
    spec = importlib.util.spec_from_file_location("make_demo_fleet",
                                                  ROOT / "scripts" / "make_demo_fleet.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
