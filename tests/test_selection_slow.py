"""Acceptance runs of the model choice on whole records (``compare`` with the default models).

- The README's "Bring your own rig" log (simulate on docs/examples/other_rig.toml → identify →
  prepare --rig twin.toml → compare) and three other simulated rigs (heavier mass and other
  friction; another valve with spool lag and static Stribeck friction; 2 kHz sampling with a
  light mass): the selected model is within 1.10× of the best model on the held-out block.
- EMPS trained on its first 80 %: the same (test_compare_slow.py holds it to 1.05×).
- Trained on the accelerating part of a one-direction move of EMPS and scored on its
  decelerating part, where the applied force changes sign: the networks that read the force
  extrapolate there and are not selected (a fast variant runs in the default tier).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import pytest

pytest.importorskip("torch")

ROOT = Path(__file__).resolve().parents[1]


def _held(res) -> dict[str, float]:
    return {m.name: m.holdout["rms_friction_N"] for m in res.models}


def _check(res, capsys, label: str, limit: float = 1.10) -> float:
    hold = _held(res)
    best = min(hold, key=hold.get)
    ratio = hold[res.selected] / hold[best]
    with capsys.disabled():
        print(f"\n[{label}] selected {res.selected} = {ratio:.3f} × best ({best})\n"
              f"{res.leaderboard()}\n{res.reason}")
    assert ratio <= limit, (label, res.selected, best, ratio)
    assert res.reason.startswith(res.selected)
    return ratio


OTHER_RIGS = ("heavy", "valve", "fast")


def _rig(name: str):
    from frictionnet.rig import LuGreFriction, StribeckFriction, paper_rig

    base = paper_rig()
    if name == "heavy":      # heavier moving mass, lower Coulomb / higher breakaway, less viscous
        return base.replace(cylinder=dataclasses.replace(base.cylinder, mass_kg=60.0),
                            friction=LuGreFriction(coulomb_N=150.0, static_N=300.0,
                                                   stribeck_velocity_m_per_s=0.02,
                                                   sigma2_N_s_per_m=400.0))
    if name == "valve":      # valve gain −25 %, other dead zone, spool lag; static Stribeck
        return base.replace(
            valve=dataclasses.replace(base.valve, ce_V=-0.3, cd_V=1.2, spool_order=1,
                                      spool_bandwidth_rad_per_s=300.0),
            cylinder=dataclasses.replace(base.cylinder,
                                         valve_gain=0.75 * base.cylinder.valve_gain),
            friction=StribeckFriction(coulomb_N=300.0, static_N=420.0,
                                      viscous_N_s_per_m=1500.0))
    # 2 kHz (ts 0.5 ms, λ 30), light mass, strong viscous friction
    return base.replace(cylinder=dataclasses.replace(base.cylinder, mass_kg=14.0),
                        friction=LuGreFriction(coulomb_N=120.0, static_N=200.0,
                                               sigma2_N_s_per_m=2000.0)).with_gains(
        ts_s=5e-4, lambda_per_s=30.0)


@pytest.mark.slow
@pytest.mark.parametrize("name", OTHER_RIGS)
def test_other_simulated_rigs_select_within_ten_percent_of_the_best(name, capsys):
    from frictionnet.data import prepare
    from frictionnet.rig import simulate
    from frictionnet.selection import compare_models
    from frictionnet.trajectory import excitation_trajectory

    log = simulate(_rig(name), excitation_trajectory(40.0, seed=3), seed=3)
    res = compare_models(prepare(log))
    _check(res, capsys, f"rig {name}")


@pytest.mark.slow
def test_readme_own_rig_log_selects_within_ten_percent_of_the_best(tmp_path, capsys):
    """The README's commands, in order: the inner block no longer decides by one motion."""
    from frictionnet.cli import main
    from frictionnet.selection import compare_models

    log, twin, pat = tmp_path / "mylog.csv", tmp_path / "twin.toml", tmp_path / "patterns.csv"
    assert main(["simulate", "--trajectory", "excitation", "--duration", "40", "--seed", "1",
                 "--rig", str(ROOT / "docs" / "examples" / "other_rig.toml"),
                 "--out", str(log)]) == 0
    assert main(["identify", str(log), "--out", str(twin), "--json",
                 str(tmp_path / "twin.json")]) == 0
    assert main(["prepare", str(log), "--out", str(pat), "--rig", str(twin)]) == 0
    capsys.readouterr()
    res = compare_models(pat)
    _check(res, capsys, "README own rig")
    assert res.selected != "stribeck"
    d = res.to_dict()
    json.dumps(d, allow_nan=False)
    vel = d["settings"]["inner"]["range"]["velocity"]
    lo, hi = vel["inner_validation"]
    assert lo < -0.2 and hi > 0.5 and vel["share_of_range"] > 0.55  # both directions


@pytest.mark.slow
def test_emps_first_80_percent_selects_within_ten_percent_of_the_best(capsys):
    from frictionnet.data import prepare
    from frictionnet.datasets import emps
    from frictionnet.selection import compare_models

    p = prepare(emps(), columns={"t": "t_s", "y": "qm_m", "force": "force_N"},
                mass_kg=95.1089)
    _check(compare_models(p), capsys, "EMPS, first 80 %")


# one-direction moves of EMPS (pattern rows): the run starts at rest, accelerates, cruises and
# decelerates to rest at its end; the held-out share is the deceleration
MOVES = {"short move": (402, 1290, 0.15), "long move": (1290, 2615, 0.12)}


@pytest.fixture(scope="module")
def emps_patterns():
    from frictionnet.data import prepare
    from frictionnet.datasets import emps

    return prepare(emps(), columns={"t": "t_s", "y": "qm_m", "force": "force_N"},
                   mass_kg=95.1089)


def _move(p, name):
    from frictionnet.data import Patterns

    a, b, h = MOVES[name]
    return Patterns(frame=p.frame.iloc[a:b].reset_index(drop=True), metadata=p.metadata), h


def _check_move(res, capsys, label):
    held = res.holdout_frame
    train = res.train_frame
    assert train["force"].min() > 0 > held["force"].min()      # the force changes sign
    force_nets = [m.name for m in res.models if "force" in m.inputs]
    assert res.selected not in force_nets
    for name in force_nets:
        ext = res.model(name).extrapolation["held-out"]
        assert ext["flagged"] and ext["beyond_shared"]["fraction"] > 0.5
    _check(res, capsys, label)


def test_a_force_reading_network_is_not_chosen_where_the_force_changes_sign(
        emps_patterns, capsys):
    """Fast variant: the long move, two networks, two restarts each (the LM network that
    reads the force wins the inner rows but is 2× worse where the force changes sign)."""
    from frictionnet.selection import compare_models

    name = "long move"
    patterns, h = _move(emps_patterns, name)
    res = compare_models(patterns, holdout_fraction=h, restarts=2,
                         models=["paper-net-lm", "velocity-net"])
    _check_move(res, capsys, f"EMPS {name}, 2 models")
    assert res.selected == "velocity-net"
    lm = res.model("paper-net-lm")
    assert any("held-out block's inputs" in f for f in lm.selection_flags)
    assert math.isfinite(lm.selection_margin) and lm.selection_margin > 5.0


@pytest.mark.slow
@pytest.mark.parametrize("name", list(MOVES))
def test_default_models_where_the_force_changes_sign(emps_patterns, capsys, name):
    from frictionnet.selection import compare_models

    patterns, h = _move(emps_patterns, name)
    _check_move(compare_models(patterns, holdout_fraction=h), capsys, f"EMPS {name}")
