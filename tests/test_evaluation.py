"""Closed-loop evaluation: metrics, report, sweep, the paper's claim end to end."""

from __future__ import annotations

import json
import statistics

import numpy as np
import pandas as pd
import pytest

from frictionnet.cli import main
from frictionnet.trajectory import paper_trajectory

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

# one worker runs them all: the module's demo run is made once
pytestmark = pytest.mark.xdist_group("evaluation_demo")


# -- metrics on a log with a known error -----------------------------------------------------

def _synthetic_log(offset_m: float, amplitude_m: float) -> tuple[pd.DataFrame, object]:
    traj = paper_trajectory()
    t = np.arange(8001) * 1e-3
    yd, vd, _ = traj.sample(t)
    moving = np.abs(vd) > 0
    err = np.where(moving, amplitude_m * np.sin(2 * np.pi * 5 * t), offset_m)
    u = np.where(t < 4, 2.0, -2.0)
    frame = pd.DataFrame({"t": t, "yd": yd, "true_y": yd + err, "u": u,
                          "fault": np.zeros(t.size, int)})
    return frame, traj


def test_tracking_metrics_match_analytic_values():
    from frictionnet.evaluation import tracking_metrics

    frame, traj = _synthetic_log(offset_m=2e-5, amplitude_m=1e-3)
    m = tracking_metrics(frame, traj)
    # moving half of the time with a 5 Hz sine (whole periods in each 1 s move), resting with
    # a constant offset the other half
    assert m["rms_error_motion_m"] == pytest.approx(1e-3 / np.sqrt(2), rel=2e-3)
    expected_rms = np.sqrt(0.5 * (1e-3**2 / 2) + 0.5 * (2e-5) ** 2)
    assert m["rms_error_m"] == pytest.approx(expected_rms, rel=2e-3)
    assert m["max_error_m"] == pytest.approx(1e-3, rel=1e-3)
    assert m["steady_state_error_m"] == pytest.approx([2e-5] * 4, rel=1e-9)
    assert m["rms_command_v"] == pytest.approx(2.0)
    assert m["control_effort_v2s"] == pytest.approx(4.0 * 8.001, rel=1e-3)
    # one jump of 4 V in 8000 steps of 1 ms
    assert m["mean_abs_command_rate_v_per_s"] == pytest.approx(4.0 / 8.0, rel=1e-3)
    assert m["fault_samples"] == 0


def test_sweep_cases_cover_seeds_mismatch_and_friction():
    from frictionnet.evaluation import ExperimentSettings, sweep_cases
    from frictionnet.rig import paper_rig

    base = paper_rig()
    cases = sweep_cases(base, ExperimentSettings())
    groups = [g for g, _, _, _ in cases]
    assert groups.count("noise") == 4 and groups.count("mismatch") == 6
    assert groups.count("friction") == 5
    assert sorted(s.seed for g, _, _, s in cases if g in ("nominal", "noise")) == [0, 1, 2, 3, 4]
    masses = sorted(r.believed_cylinder.mass_kg for g, _, r, _ in cases if g == "mismatch"
                    and r.believed_cylinder.mass_kg != base.cylinder.mass_kg)
    assert masses == pytest.approx([0.8 * 20.66, 1.2 * 20.66])
    # the mismatch is in what the controller believes, never in the plant
    assert all(r.cylinder == base.cylinder for g, _, r, _ in cases if g == "mismatch")
    coulombs = sorted({r.friction.coulomb_N for g, _, r, _ in cases if g == "friction"
                       and hasattr(r.friction, "sigma0_N_per_m")})
    assert coulombs == pytest.approx([175.0, 250.0, 325.0])
    assert any(type(r.friction).__name__ == "StribeckFriction" for _, _, r, _ in cases)


def test_oracle_and_cc_do_not_need_a_network():
    from frictionnet.evaluation import run_comparison
    from frictionnet.rig import paper_rig

    comp = run_comparison(paper_rig(), None)
    assert set(comp.metrics) == {"cc", "oracle"}
    assert comp.ratio("oracle", "cc") < 0.35


# -- the whole pipeline once, shared by the tests below --------------------------------------

@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    from frictionnet.pipeline import run_demo

    out = tmp_path_factory.mktemp("demo") / "out"
    return run_demo(out, sweep=False, progress=False, echo=lambda s: None)


def test_demo_writes_report_figures_and_exports(demo):
    out = demo.out_dir
    report = demo.report_path.read_text()
    for name in ("fig13_desired_position", "fig14_cc_tracking_error", "fig16_ccnn_tracking_error",
                 "fig18_cc_vs_ccnn_tracking_error", "fig19_estimated_vs_computed_friction",
                 "fig20_lambda_comparison"):
        png = out / "figures" / f"{name}.png"
        assert png.read_bytes()[:8] == PNG_MAGIC
        assert f"figures/{name}.png" in report
    for name in ("weights.npz", "weights.json", "frictionnet_weights.h", "table1.txt"):
        assert (out / "export" / name).stat().st_size > 0
    assert (out / "patterns.png").read_bytes()[:8] == PNG_MAGIC
    metrics = json.loads(demo.metrics_path.read_text())
    for kind in ("cc", "ccnn", "oracle"):
        for key in ("rms_error_m", "max_error_m", "rms_command_v"):
            assert np.isfinite(metrics[kind][key])
    assert metrics["settings"]["lambda_per_s"] == 25.0
    assert metrics["second_experiment"]["settings"]["lambda_per_s"] == 30.0
    # the tables in the report are the JSON's numbers
    assert f"{1e3 * metrics['cc']['rms_error_m']:.4g}" in report


def test_demo_chooses_its_restart_on_the_inner_rows_never_the_held_out_block(demo):
    """4 restarts by default; the kept one has the lowest inner score, and the report says
    which seed and that the held-out block it reports took no part."""
    from frictionnet.estimators import NetworkEstimator

    m = NetworkEstimator.load(demo.weights_path).metadata
    table = m["restarts"]
    assert len(table) == 4
    inner = [r["selection_score"] for r in table]
    assert m["selected_restart"] == int(np.argmin(inner))
    assert m["seed"] == table[m["selected_restart"]]["seed"]
    assert "inner validation rows" in m["selection"]
    report = demo.report_path.read_text()
    assert (f"seed {m['seed']}, the best of 4 restarts on the inner validation rows"
            in report)
    assert demo.summary["network_heldout_rms_true_N"] == pytest.approx(
        table[m["selected_restart"]]["holdout_rms_true_friction_N"])


def test_ccnn_reaches_the_paper_claim_over_five_seeds(demo):
    """Median over 5 noise seeds: CCNN ≤ 0.35 × CC and ≤ 1.25 × oracle."""
    from frictionnet.estimators import NetworkEstimator
    from frictionnet.evaluation import ExperimentSettings, run_comparison
    from frictionnet.rig import paper_rig

    est = NetworkEstimator.load(demo.weights_path)
    comps = [run_comparison(paper_rig(), est, ExperimentSettings(seed=s)) for s in range(5)]
    over_cc = statistics.median(c.ratio("ccnn", "cc") for c in comps)
    over_oracle = statistics.median(c.ratio("ccnn", "oracle") for c in comps)
    print(f"\n[5 seeds] median CCNN/CC = {over_cc:.3f}, CCNN/oracle = {over_oracle:.3f}, "
          f"CC = {1e3 * statistics.median(c.metrics['cc']['rms_error_m'] for c in comps):.3f} mm")
    assert over_cc <= 0.35
    assert over_oracle <= 1.25


def test_lambda30_improves_ccnn(demo):
    """The paper's second experiment (λ = 30 1/s, ts = 0.5 ms) improves CCNN over λ = 25."""
    from frictionnet.estimators import NetworkEstimator
    from frictionnet.evaluation import ExperimentSettings, run_one, second_experiment
    from frictionnet.rig import paper_rig

    est = NetworkEstimator.load(demo.weights_path)
    rig = paper_rig()
    assert second_experiment(rig) == rig.with_gains(lambda_per_s=30.0, ts_s=5e-4)
    assert second_experiment(second_experiment(rig)) == rig
    for seed in (0, 1, 2):
        settings = ExperimentSettings(seed=seed)
        first = run_one(rig, "ccnn", settings, est).tracking_error_rms_m()
        second = run_one(second_experiment(rig), "ccnn", settings, est).tracking_error_rms_m()
        assert second < 0.95 * first


def test_evaluate_cli_json_and_plots(demo, tmp_path):
    out_json = tmp_path / "m.json"
    code = main(["evaluate", "--weights", str(demo.weights_path), "--json", str(out_json),
                 "--plots", str(tmp_path / "plots"), "--report", str(tmp_path / "r.md"),
                 "--no-second"])
    assert code == 0
    doc = json.loads(out_json.read_text())
    assert set(doc) >= {"cc", "ccnn", "oracle", "settings"}
    assert doc["ccnn"]["rms_error_m"] < doc["cc"]["rms_error_m"]
    assert (tmp_path / "plots" / "fig18_cc_vs_ccnn_tracking_error.png").exists()


def test_evaluate_sweep_rows(demo, tmp_path):
    from frictionnet.estimators import NetworkEstimator
    from frictionnet.evaluation import run_sweep
    from frictionnet.rig import paper_rig

    rows = run_sweep(paper_rig(), NetworkEstimator.load(demo.weights_path), progress=False)
    by_case = {r["case"]: r for r in rows}
    assert len(rows) == 16
    nominal = rows[0]
    # the CC run does not depend on the network: the nominal CC is the comparison's CC
    assert nominal["cc_rms_error_m"] == pytest.approx(demo.summary["cc_rms_error_m"], rel=1e-12)
    # more rig friction makes plain CC worse; with the nominal rig, whatever the noise seed,
    # the oracle stays far below CC
    assert by_case["rig Fc, Fs +30%"]["cc_rms_error_m"] > nominal["cc_rms_error_m"]
    assert by_case["rig Fc, Fs -30%"]["cc_rms_error_m"] < nominal["cc_rms_error_m"]
    assert all(r["oracle_rms_error_m"] < 0.35 * r["cc_rms_error_m"] for r in rows
               if r["group"] in ("nominal", "noise"))
    # a valve-gain mismatch mis-scales the A·ẏ flow term of Eq. 9: no friction estimate,
    # however good, removes that error
    assert by_case["ctrl Ks +20%"]["oracle_rms_error_m"] > 5 * nominal["oracle_rms_error_m"]


def test_evaluate_refuses_bad_weights_and_leaves_nothing(tmp_path, capsys):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip file")
    out_json = tmp_path / "m.json"
    code = main(["evaluate", "--weights", str(bad), "--json", str(out_json)])
    assert code == 2
    assert "bad.npz" in capsys.readouterr().err
    assert not out_json.exists()


def test_demo_refuses_a_non_empty_folder(tmp_path, capsys):
    (tmp_path / "keep.txt").write_text("user data")
    assert main(["demo", "--out", str(tmp_path)]) == 2
    assert "not empty" in capsys.readouterr().err
    assert (tmp_path / "keep.txt").read_text() == "user data"


def test_evaluation_script_runs_on_its_own(demo):
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).parents[1] / "scripts" / "evaluate_closed_loop.py"
    proc = subprocess.run([sys.executable, str(script), "--weights", str(demo.weights_path),
                           "--seeds", "0", "1"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = proc.stdout.strip().splitlines()
    seed0 = lines[1].split()
    # the script's seed-0 row is the demo's own comparison
    assert float(seed0[1]) == pytest.approx(1e3 * demo.summary["cc_rms_error_m"], abs=1e-3)
    assert float(seed0[2]) == pytest.approx(1e3 * demo.summary["ccnn_rms_error_m"], abs=1e-3)
    assert float(lines[-1].split()[-1]) <= 0.35
