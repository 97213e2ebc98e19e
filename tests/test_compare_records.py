"""Acceptance runs of `compare` on real and simulated data.

- EMPS (datasets/emps, patterns with the defaults, last 20 % held out): the best network's
  held-out RMS friction error ≤ 0.85 × the Coulomb–viscous baseline's, and the selected model
  within 1.05 × of the best on that block. The full default run is `slow`; a faster variant
  (fewer models and restarts, every second row) stays in the default suite.
- Simulated rig (40 s excitation log, held-out last 20 %, median over 3 simulation seeds):
  the best network beats the best baseline against the true friction by ≥ 20 % (`slow`).
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("torch")


def _check_emps(res, capsys, label: str) -> None:
    hold = {m.name: m.holdout["rms_friction_N"] for m in res.models}
    nets = [m for m in res.models if m.kind == "network"]
    best_net = min(nets, key=lambda m: m.holdout["rms_friction_N"])
    best = min(hold.values())
    with capsys.disabled():
        print(f"\n[EMPS {label}, held-out last 20 %]\n{res.leaderboard()}\n"
              f"best network {best_net.name} {best_net.holdout['rms_friction_N']:.3f} N = "
              f"{best_net.holdout['rms_friction_N'] / hold['coulomb-viscous']:.3f} × "
              f"coulomb-viscous; selected {res.selected} = "
              f"{hold[res.selected] / best:.3f} × best")
    assert best_net.holdout["rms_friction_N"] <= 0.85 * hold["coulomb-viscous"]
    assert hold[res.selected] <= 1.05 * best
    # the published Coulomb–viscous level of this record (docs/SPEC.md §7: 2.47 N)
    assert hold["coulomb-viscous"] == pytest.approx(2.47, rel=0.05)


def test_emps_fast_variant(emps_patterns, capsys):
    from frictionnet.data import Patterns
    from frictionnet.selection import compare_models

    half = Patterns(frame=emps_patterns.frame.iloc[::2].reset_index(drop=True),
                    metadata=dict(emps_patterns.metadata, sample_period_s=2e-3))
    res = compare_models(half, models=["coulomb-viscous", "stribeck", "velocity-net"],
                         restarts=3)
    _check_emps(res, capsys, "fast: every 2nd row, 3 models, 3 restarts")


@pytest.mark.slow
def test_emps_default_models(emps_patterns, capsys):
    from frictionnet.selection import DEFAULT_MODELS, compare_models

    res = compare_models(emps_patterns)
    assert [m.name for m in res.models] == list(DEFAULT_MODELS)
    _check_emps(res, capsys, "default models")


@pytest.mark.slow
def test_simulated_rig_best_network_beats_best_baseline_vs_truth(capsys):
    from frictionnet.data import prepare
    from frictionnet.rig import paper_rig, simulate
    from frictionnet.selection import compare_models
    from frictionnet.trajectory import excitation_trajectory

    traj = excitation_trajectory()                       # the default 40 s excitation
    nets, bases, lines = [], [], []
    for seed in (0, 1, 2):
        patterns = prepare(simulate(paper_rig(), traj, seed=seed))
        res = compare_models(patterns)
        true = {m.name: m.holdout["rms_true_friction_N"] for m in res.models}
        n = min(v for k, v in true.items() if res.model(k).kind == "network")
        b = min(v for k, v in true.items() if res.model(k).kind == "baseline")
        nets.append(n)
        bases.append(b)
        lines.append(f"seed {seed}: best network {n:.2f} N, best baseline {b:.2f} N "
                     f"(selected {res.selected})\n{res.leaderboard()}")
    ratio = float(np.median(nets)) / float(np.median(bases))
    with capsys.disabled():
        print("\n[simulated rig, 40 s excitation, held-out last 20 %, vs true friction]\n"
              + "\n".join(lines) + f"\nmedian: network {np.median(nets):.2f} N, baseline "
              f"{np.median(bases):.2f} N, ratio {ratio:.3f}")
    assert ratio <= 0.8
