"""End to end on the default simulated training log: network vs Stribeck baseline, held out."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("lightning")


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    from frictionnet.data import prepare
    from frictionnet.network import LoggingConfig, TrainConfig, train_network
    from frictionnet.rig import paper_rig, simulate
    from frictionnet.trajectory import excitation_trajectory

    tmp = tmp_path_factory.mktemp("sim")
    traj = excitation_trajectory()                      # the default 40 s training excitation
    simulate(paper_rig(), traj, seed=0).write(tmp / "log.csv")
    prepare(tmp / "log.csv", tmp / "patterns.csv")
    res = train_network(tmp / "patterns.csv",
                        TrainConfig(logging=LoggingConfig(progress_bar=False)),
                        out_dir=tmp / "run")
    return tmp, res


def _rms(a, b) -> float:
    return float(np.sqrt(np.mean((np.asarray(a) - np.asarray(b)) ** 2)))


def test_network_vs_stribeck_on_held_out_block(trained, capsys):
    from frictionnet.data import read_patterns
    from frictionnet.estimators import StribeckBaseline
    from frictionnet.network import FrictionDataModule

    tmp, res = trained
    read = read_patterns(tmp / "patterns.csv")
    frame, meta = read.frame, read.metadata
    dm = FrictionDataModule(frame)                      # the same time split train_network used
    train, held = dm.train_frame, dm.val_frame
    assert held["t"].min() > train["t"].max()
    baseline = StribeckBaseline().fit(train, train["friction"])
    rms_stribeck = _rms(baseline.predict(held), held["true_friction"])
    est = res.estimator
    rms_nn = _rms(est.estimate_array(held["force"], held["velocity"]), held["true_friction"])
    assert rms_nn == pytest.approx(res.holdout["rms_true_friction_N"], rel=1e-12)
    friction_range = float(frame["true_friction"].max() - frame["true_friction"].min())
    with capsys.disabled():
        print(f"\n[held-out last 20 %] stop={res.stop_reason} after {res.iterations} it, "
              f"train error {res.final_train_error:.4f}; RMS vs true friction: "
              f"network {rms_nn:.1f} N, Stribeck baseline {rms_stribeck:.1f} N "
              f"(range {friction_range:.0f} N)")
    assert res.stop_reason in ("target_error", "max_iterations")
    assert rms_nn <= 0.10 * friction_range             # within 10 % of the friction range
    assert rms_nn <= 1.5 * rms_stribeck                # comparable to the parametric baseline
    m = est.metadata
    assert m["rig"] == {"mass_kg": meta["mass_kg"], "area_m2": meta["area_m2"]}
    assert m["rig"]["mass_kg"] == pytest.approx(20.66)
    assert m["holdout"]["rms_true_friction_N"] == pytest.approx(rms_nn, rel=1e-12)
