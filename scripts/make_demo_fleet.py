"""Build a demo fleet of simulated actuators for ``frictionnet fleet``.

    python scripts/make_demo_fleet.py OUT_FOLDER [--actuators 8] [--duration 15] [--seed 0]

Writes ``OUT_FOLDER/ACTUATOR/DATE.csv`` (+ its ``DATE.json`` metadata) for two dates per
actuator and ``OUT_FOLDER/ACTUATOR/rig.toml`` (the starting rig an engineer would give:
the paper's nominal rig), plus ``OUT_FOLDER/manifest.csv`` listing the same logs. Every
actuator is a different rig (mass ±15 %, bulk modulus ±20 %, valve gain ±10 %, dead-zone
edges ±0.15 V, friction ±20 %, drawn from --seed); each log is a closed-loop excitation run
of --duration seconds whose controller believes the nominal rig. Two actuators are special:
the third one's friction (Coulomb, breakaway and viscous) rises 40 % between its dates, and
the sixth one's second log is corrupt (cut off in the middle of a row, as by a logger
losing power). ``OUT_FOLDER/truth.json`` records every rig.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np

from frictionnet.params import CylinderParams, ValveParams
from frictionnet.rig import LuGreFriction, RigConfig, save_rig, simulate
from frictionnet.trajectory import excitation_trajectory

DATES = ("2026-01-15", "2026-04-15")
DRIFTING = 2          # index of the actuator whose friction rises
CORRUPT = 5           # index of the actuator whose second log is corrupt
FRICTION_RISE = 1.4


def actuator_rig(rng: np.random.Generator) -> RigConfig:
    """One actuator: the paper's rig with its parameters spread as a production line would."""
    p, v, f = CylinderParams(), ValveParams(), LuGreFriction()
    cyl = dataclasses.replace(p, mass_kg=p.mass_kg * rng.uniform(0.85, 1.15),
                              bulk_modulus_Pa=p.bulk_modulus_Pa * rng.uniform(0.8, 1.2),
                              valve_gain=p.valve_gain * rng.uniform(0.9, 1.1))
    valve = dataclasses.replace(v, ce_V=v.ce_V + rng.uniform(-0.15, 0.15),
                                cd_V=v.cd_V + rng.uniform(-0.15, 0.15))
    level = rng.uniform(0.8, 1.2)
    fric = dataclasses.replace(f, coulomb_N=f.coulomb_N * level, static_N=f.static_N * level,
                               sigma2_N_s_per_m=f.sigma2_N_s_per_m * rng.uniform(0.8, 1.2))
    # the controller believes the nominal (paper) rig, as on a real machine
    return RigConfig(cylinder=cyl, valve=valve, friction=fric,
                     controller_cylinder=CylinderParams(), controller_valve=ValveParams())


def worn(rig: RigConfig, factor: float) -> RigConfig:
    """``rig`` with every friction level (Coulomb, breakaway, viscous) times ``factor``."""
    f = rig.friction
    return rig.replace(friction=dataclasses.replace(
        f, coulomb_N=f.coulomb_N * factor, static_N=f.static_N * factor,
        sigma2_N_s_per_m=f.sigma2_N_s_per_m * factor))


def corrupt(path: Path) -> None:
    """Cut the log off in the middle of a row, 60 % of the way through."""
    data = path.read_bytes()
    cut = int(0.6 * len(data))
    path.write_bytes(data[:cut] + b"\n")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--actuators", type=int, default=8)
    ap.add_argument("--duration", type=float, default=15.0, help="log length [s]")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    args.out.mkdir(parents=True, exist_ok=True)
    manifest = ["actuator,date,log,rig"]
    truth = {}
    for k in range(args.actuators):
        name = f"axis-{k + 1:02d}"
        folder = args.out / name
        folder.mkdir(exist_ok=True)
        rig = actuator_rig(rng)
        save_rig(RigConfig(friction=LuGreFriction()), folder / "rig.toml")
        truth[name] = {}
        for j, date in enumerate(DATES):
            this = worn(rig, FRICTION_RISE) if (k == DRIFTING and j == 1) else rig
            seed = 1000 * args.seed + 10 * k + j + 1
            traj = excitation_trajectory(args.duration, seed=seed)
            log = simulate(this, traj, seed=seed)
            path = folder / f"{date}.csv"
            log.write(path)
            if k == CORRUPT and j == 1:
                corrupt(path)
            truth[name][date] = {"rig": this.to_dict(), "seed": seed,
                                 "corrupt": k == CORRUPT and j == 1,
                                 "friction_factor": FRICTION_RISE if this is not rig else 1.0}
            manifest.append(f"{name},{date},{name}/{date}.csv,{name}/rig.toml")
            print(f"wrote {path}")
    (args.out / "manifest.csv").write_text("\n".join(manifest) + "\n")
    (args.out / "truth.json").write_text(json.dumps(truth, indent=1, default=str) + "\n")
    print(f"wrote {args.out / 'manifest.csv'}: {len(manifest) - 1} logs of {args.actuators} "
          f"actuators (axis-{DRIFTING + 1:02d} friction ×{FRICTION_RISE} on {DATES[1]}, "
          f"axis-{CORRUPT + 1:02d} {DATES[1]} corrupt)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
