"""How well `prepare`'s automatic cut-off does on records nobody tuned it on.

For each record: the cut-off the defaults choose (the friction target's spectrum, SPEC §5),
the former choice (the position spectrum's noise floor), and — on simulated records, which
carry the true friction — the RMS error of the friction target against ``true_friction`` for
both and for the best FIXED cut-off of a grid, chosen with the truth. Prints a Markdown table;
``--json OUT`` writes the numbers too. Run from the repository root::

    python scripts/cutoff_choice.py [--quick] [--json cutoff_choice.json]

The records: the default simulated rig (paper trajectory, and a 40 s excitation) at 1 kHz,
the excitation at 2 kHz and 5 kHz (``ts_s``), a short one-direction move (accelerate then
decelerate, 1.6 s) at 1 and 2 kHz, the rig of docs/examples/other_rig.toml, a quiet-sensor
rig, the 1 kHz excitation resampled to 2 kHz, and EMPS (whole and in halves; no truth).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from frictionnet.data import make_patterns, noise_floor_cutoff_hz, read_log
from frictionnet.datasets import emps
from frictionnet.rig import SensorParams, load_rig, paper_rig, simulate
from frictionnet.trajectory import Trajectory, excitation_trajectory, paper_trajectory

ROOT = Path(__file__).resolve().parents[1]
EMPS_COLUMNS = {"t": "t_s", "y": "qm_m", "force": "force_N"}
EMPS_MASS_KG = 95.1089


def one_way_trajectory() -> Trajectory:
    """Rest 0.3 s, 0.3 m in one direction in 1 s (accelerate, then decelerate), rest 0.3 s."""
    return Trajectory((0.0, 0.3, 1.3, 1.6), (0.0, 0.0, 0.3, 0.3), name="one-way")


def simulated_records(quick: bool = False, names: list[str] | None = None
                      ) -> dict[str, object]:
    """Name -> simulated log (a `SimulationLog`, with ``true_friction``); only ``names``."""
    rig = paper_rig()
    dur = 20.0 if quick else 40.0
    exc = excitation_trajectory(dur, seed=1)
    out = {
        "paper trajectory, 1 kHz": lambda: simulate(rig, paper_trajectory(), seed=0),
        "excitation, 1 kHz": lambda: simulate(rig, exc, seed=1),
        "excitation, 2 kHz": lambda: simulate(rig.with_gains(ts_s=5e-4), exc, seed=1),
        "excitation, 5 kHz": lambda: simulate(rig.with_gains(ts_s=2e-4), exc, seed=1),
        "one-way move, 1 kHz": lambda: simulate(rig, one_way_trajectory(), seed=0),
        "one-way move, 2 kHz": lambda: simulate(rig.with_gains(ts_s=5e-4),
                                                one_way_trajectory(), seed=0),
    }
    if not quick:
        other = load_rig(ROOT / "docs" / "examples" / "other_rig.toml")
        quiet = rig.replace(sensors=SensorParams(position_noise_m=5e-7, pressure_noise_Pa=2e3))
        out.update({
            "other_rig.toml excitation, 1 kHz": lambda: simulate(other, exc, seed=1),
            "quiet sensors (0.5 µm, 0.02 bar), 1 kHz": lambda: simulate(quiet, exc, seed=1),
            "quiet sensors (0.5 µm, 0.02 bar), 2 kHz":
                lambda: simulate(quiet.with_gains(ts_s=5e-4), exc, seed=1),
        })
    return {name: make() for name, make in out.items() if names is None or name in names}


def resampled(log: object, factor: int) -> pd.DataFrame:
    """The log interpolated ``factor`` times finer (cubic spline): a record whose noise has
    been smoothed by resampling, as a logger's export may be.
    """
    from scipy.interpolate import make_interp_spline

    frame = log.frame
    t = frame["t"].to_numpy()
    fine = np.linspace(t[0], t[-1], factor * (t.size - 1) + 1)
    cols = ["t", "y", "pa", "pb", "true_friction", "true_v"]
    out = pd.DataFrame({c: make_interp_spline(t, frame[c].to_numpy(), k=3)(fine)
                        for c in cols})
    out["t"] = fine
    return out


def _rms(patterns, t0: float, t1: float) -> float:
    f = patterns.frame
    m = ((f["t"] >= t0) & (f["t"] <= t1)).to_numpy()
    return float(np.sqrt(np.mean((f["friction"].to_numpy()[m]
                                  - f["true_friction"].to_numpy()[m]) ** 2)))


def evaluate(name: str, data, *, kw: dict, truth: bool, n_grid: int = 24) -> dict:
    """The choices (and with the truth, their RMS errors and the best fixed cut-off)."""
    dt = data.sample_period_s
    fs = 1.0 / dt
    y = data.frame["y"].to_numpy()
    default = make_patterns(data, **kw)
    choice = default.metadata["cutoff_choice"]
    row = {"record": name, "fs_Hz": round(fs), "samples": len(y),
           "old_cutoff_Hz": noise_floor_cutoff_hz(y, dt),
           "new_cutoff_Hz": default.metadata["params"]["cutoff_hz"],
           "method": choice["method"], "warnings": default.metadata["warnings"]}
    if not truth:
        return row
    grid = np.geomspace(max(2.0, fs / 2000.0), 0.2 * fs, n_grid)
    grid = grid[np.ceil(1.0 / (grid * dt)) <= len(y) // 8]
    # every candidate is scored on the same rows: inside the widest edge of them all
    t = data.frame["t"].to_numpy()
    edge = max(50, math.ceil(1.0 / (min(grid[0], row["old_cutoff_Hz"]) * dt))) * dt
    t0, t1 = t[0] + edge, t[-1] - edge
    fixed = [_rms(make_patterns(data, params={"cutoff_hz": float(fc)}, **kw), t0, t1)
             for fc in grid]
    best = int(np.argmin(fixed))
    old = make_patterns(data, params={"cutoff_hz": row["old_cutoff_Hz"]}, **kw)
    row.update({"new_rms_N": _rms(default, t0, t1), "old_rms_N": _rms(old, t0, t1),
                "best_fixed_Hz": float(grid[best]), "best_fixed_rms_N": fixed[best]})
    row["new_ratio"] = row["new_rms_N"] / row["best_fixed_rms_N"]
    row["old_ratio"] = row["old_rms_N"] / row["best_fixed_rms_N"]
    return row


def main(argv: list[str] | None = None) -> int:
    """Evaluate every record; print the table."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="20 s excitations, fewer records")
    p.add_argument("--json", metavar="OUT", help="write the rows as JSON")
    args = p.parse_args(argv)
    rows = []
    logs = simulated_records(args.quick)
    for name, log in logs.items():
        rows.append(evaluate(name, read_log(log), kw={}, truth=True))
        print(f"{name}: done", file=sys.stderr)
    base = logs["excitation, 1 kHz"]
    meta = base.metadata["rig"]
    rows.append(evaluate("excitation 1 kHz resampled to 2 kHz (cubic spline)",
                         read_log(resampled(base, 2)), truth=True,
                         kw={"mass_kg": meta["mass_kg"], "area_m2": meta["area_m2"]}))
    record = read_log(emps(), columns=EMPS_COLUMNS)
    rows.append(evaluate("EMPS", record, kw={"mass_kg": EMPS_MASS_KG}, truth=False))
    half = len(record.frame) // 2
    for label, part in (("first", slice(0, half)), ("second", slice(half, None))):
        sub = read_log(record.frame.iloc[part].reset_index(drop=True))
        rows.append(evaluate(f"EMPS, {label} half", sub, kw={"mass_kg": EMPS_MASS_KG},
                             truth=False))
    print("| record | fs | old cut-off (RMS vs truth) | new cut-off (RMS vs truth) | "
          "best fixed (RMS) | new / best |")
    print("|---|---:|---:|---:|---:|---:|")
    for r in rows:
        if "new_rms_N" in r:
            print(f"| {r['record']} | {r['fs_Hz']} Hz | {r['old_cutoff_Hz']:.1f} Hz "
                  f"({r['old_rms_N']:.2f} N) | {r['new_cutoff_Hz']:.1f} Hz "
                  f"({r['new_rms_N']:.2f} N) | {r['best_fixed_Hz']:.1f} Hz "
                  f"({r['best_fixed_rms_N']:.2f} N) | {r['new_ratio']:.3f} |")
        else:
            print(f"| {r['record']} | {r['fs_Hz']} Hz | {r['old_cutoff_Hz']:.1f} Hz | "
                  f"{r['new_cutoff_Hz']:.1f} Hz | (no truth) | |")
    warned = [r for r in rows if r["warnings"]]
    for r in warned:
        print(f"warning on {r['record']}: {r['warnings'][0]}", file=sys.stderr)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
