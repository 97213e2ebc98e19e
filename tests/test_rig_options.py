"""``--rig FILE`` on the commands, a reference trajectory from CSV, and evaluation on a twin."""

from __future__ import annotations

import json

import numpy as np
import pytest
from _helpers import run_main

from frictionnet.errors import InputError
from frictionnet.estimators import TABLE1
from frictionnet.params import CylinderParams, ValveParams
from frictionnet.rig import Provenance, RigConfig, paper_rig, save_rig
from frictionnet.trajectory import (
    SampledTrajectory,
    paper_trajectory,
    read_reference_csv,
    reference_trajectory,
)


def _paper_csv(path, dt=1e-3, header=True):
    t = np.arange(int(round(8.0 / dt)) + 1) * dt
    y, _, _ = paper_trajectory().sample(t)
    np.savetxt(path, np.column_stack([t, y]), delimiter=",", fmt="%.12g",
               header="t,yd" if header else "", comments="")
    return path


# -- simulate --------------------------------------------------------------------------------

def test_simulate_with_paper_rig_file_is_the_default_run(tmp_path, capsys):
    rig = save_rig(paper_rig(), tmp_path / "paper.toml")
    assert run_main(["simulate", "--out", tmp_path / "a.csv", "--no-plot"], capsys)[0] == 0
    assert run_main(["simulate", "--out", tmp_path / "b.csv", "--no-plot", "--rig", rig],
                    capsys)[0] == 0
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()
    meta = json.loads((tmp_path / "b.json").read_text())
    assert meta["rig_file"] == str(rig)
    assert meta["rig_config"] == paper_rig().to_dict()


def test_options_override_the_rig_file(tmp_path, capsys):
    changed = paper_rig().with_gains(lambda_per_s=30.0).replace(
        cylinder=CylinderParams(mass_kg=30.0))
    rig = save_rig(changed, tmp_path / "heavy.toml")
    # --lambda 25 restores the paper's gain, the file's mass stays
    assert run_main(["simulate", "--out", tmp_path / "a.csv", "--no-plot", "--rig", rig,
                     "--lambda", "25"], capsys)[0] == 0
    meta = json.loads((tmp_path / "a.json").read_text())
    assert meta["rig_config"]["controller"]["lambda_per_s"] == 25.0
    assert meta["rig_config"]["cylinder"]["mass_kg"] == 30.0
    assert meta["rig"]["mass_kg"] == 30.0  # the simulator ran the file's cylinder
    assert meta["controller"]["gains"]["lambda_per_s"] == 25.0
    assert meta["controller"]["law_params"]["mass_kg"] == 30.0  # it knows the rig
    # --friction stribeck replaces the file's model
    assert run_main(["simulate", "--out", tmp_path / "b.csv", "--no-plot", "--rig", rig,
                     "--friction", "stribeck"], capsys)[0] == 0
    assert json.loads((tmp_path / "b.json").read_text())["friction"]["model"] == "stribeck"
    # a bad override names the option
    status, _, err = run_main(["simulate", "--out", tmp_path / "c.csv", "--no-plot", "--rig", rig,
                               "--lambda", "-1"], capsys)
    assert status == 2 and "--lambda" in err and not (tmp_path / "c.csv").exists()


def test_bad_rig_file_on_a_command_exits_2_naming_key(tmp_path, capsys):
    rig = save_rig(paper_rig(), tmp_path / "rig.toml")
    rig.write_text(rig.read_text().replace("mass_kg = 20.66", "mass_kg = 0.0"))
    for argv in (["simulate", "--out", tmp_path / "a.csv", "--no-plot"],
                 ["stability"], ["evaluate", "--weights", tmp_path / "W.npz"]):
        status, _, err = run_main([*argv, "--rig", rig], capsys)
        assert status == 2 and "cylinder.mass_kg" in err and str(rig) in err, err
    assert not (tmp_path / "a.csv").exists()


# -- stability -------------------------------------------------------------------------------

def test_stability_rig_uses_its_gains_and_area(tmp_path, capsys):
    rig = paper_rig().with_gains(kd_N_s_per_m=5000.0).replace(
        cylinder=CylinderParams(area_m2=1e-3))
    path = save_rig(rig, tmp_path / "rig.toml")
    status, out, _ = run_main(["stability", "--rig", path, "--json", tmp_path / "s.json"], capsys)
    assert status == 0
    assert "KD = 5000 N·s/m" in out and "A = 0.001 m²" in out
    # λmin of N2 = [[λ²KD, 0, −λA/2], [0, KD, −A/2], [−λA/2, −A/2, KP]]
    lam, kd, kp, a = 25.0, 5000.0, 500.0, 1e-3
    n2 = np.array([[lam**2 * kd, 0, -lam * a / 2], [0, kd, -a / 2], [-lam * a / 2, -a / 2, kp]])
    doc = json.loads((tmp_path / "s.json").read_text())
    assert doc["lambda_min"] == pytest.approx(np.linalg.eigvalsh(n2)[0], rel=1e-12)
    assert doc["rig_config"]["controller"]["kd_N_s_per_m"] == 5000.0
    # options override the file
    status, out, _ = run_main(["stability", "--rig", path, "--kd", "11000", "--area", "7.6576e-4"],
                              capsys)
    assert status == 0
    assert out == run_main(["stability"], capsys)[1]


# -- prepare ---------------------------------------------------------------------------------

def test_prepare_takes_mass_and_area_from_the_rig(tmp_path, capsys):
    from _synthlog import make_log

    make_log(tmp_path / "LOG.csv", n=600, sidecar=False)
    rig = save_rig(RigConfig(cylinder=CylinderParams(mass_kg=31.0, area_m2=1e-3)),
                   tmp_path / "rig.toml")
    assert run_main(["prepare", tmp_path / "LOG.csv", "--out", tmp_path / "P.csv", "--no-plot",
                     "--rig", rig], capsys)[0] == 0
    md = json.loads((tmp_path / "P.json").read_text())
    assert md["mass_kg"] == 31.0 and md["area_m2"] == 1e-3
    assert md["mass_source"] == f"rig file {rig}"
    assert md["rig_config"]["cylinder"]["mass_kg"] == 31.0
    assert run_main(["prepare", tmp_path / "LOG.csv", "--out", tmp_path / "Q.csv", "--no-plot",
                     "--rig", rig, "--mass", "20"], capsys)[0] == 0
    md = json.loads((tmp_path / "Q.json").read_text())
    assert md["mass_kg"] == 20.0 and md["area_m2"] == 1e-3


# -- reference trajectory from CSV -----------------------------------------------------------

def test_sampled_reference_reproduces_the_paper_trajectory():
    t = np.arange(801) * 1e-2  # 10 ms samples, interpolated to any instant
    y, _, _ = paper_trajectory().sample(t)
    ref = reference_trajectory(t, y)
    fine = np.linspace(0.0, 8.0, 20001)
    ye, ve, ae = paper_trajectory().sample(fine)
    ys, vs, as_ = ref.sample(fine)
    assert np.max(np.abs(ys - ye)) < 1e-6  # m
    assert np.max(np.abs(vs - ve)) < 1e-4  # m/s (peak 0.656)
    assert np.max(np.abs(as_ - ae)) < 0.02  # m/s² (peak 2.25)
    for ti in (0.0, 0.3217, 2.5, 5.75, 8.0, 9.0):
        assert ref(ti) == pytest.approx(tuple(float(v[0]) for v in ref.sample([ti])), abs=1e-12)


def test_irregular_sampling_is_accepted(tmp_path):
    rng = np.random.default_rng(0)
    t = np.sort(np.concatenate([[0.0, 8.0], rng.uniform(0.0, 8.0, 3000)]))
    y, _, _ = paper_trajectory().sample(t)
    path = tmp_path / "irregular.csv"
    np.savetxt(path, np.column_stack([t, y]), delimiter=",", fmt="%.12g")  # no header
    ref = read_reference_csv(path)
    assert isinstance(ref, SampledTrajectory) and ref.duration_s == 8.0
    fine = np.linspace(0.0, 8.0, 4001)
    assert np.max(np.abs(ref.sample(fine)[0] - paper_trajectory().sample(fine)[0])) < 1e-6
    ref.check_within(CylinderParams(), ValveParams())


@pytest.mark.parametrize("text,needles", [
    ("t,yd\n0,0\n0.001,0\n0.002,0\n0.002,0\n0.003,0\n0.004,0\n0.005,0\n",
     ["row 5", "does not increase"]),
    ("t,yd\n0,0\n0.001,0\n0.002,nan\n0.003,0\n0.004,0\n0.005,0\n0.006,0\n",
     ["row 4", "yd is not a finite number"]),
    ("t,yd\n0,0\n0.001,0\n0.002,0\n", ["too few rows (3)"]),
    ("t,yd\n0,0\n0.001,abc\n0.002,0\n", ["row 3", "yd = 'abc' is not a number"]),
    ("time,pos\n0,0\n", ["row 1", "lacks column(s) t, yd"]),
    ("", ["empty reference file"]),
])
def test_bad_reference_csv_exits_2_naming_file_and_row(tmp_path, capsys, text, needles):
    ref = tmp_path / "REF.csv"
    ref.write_text(text)
    status, _, err = run_main(["simulate", "--out", tmp_path / "a.csv", "--no-plot",
                               "--trajectory", ref], capsys)
    assert status == 2, err
    assert str(ref) in err and err.count("\n") == 1
    for needle in needles:
        assert needle in err, err
    assert not (tmp_path / "a.csv").exists()


def test_reference_too_fast_or_beyond_the_stroke_exits_2(tmp_path, capsys):
    t = np.arange(2001) * 1e-3
    # 0.3 m in 0.1 s: peak speed 2.1875·0.3/0.1 = 6.6 m/s > 2.46 m/s at full opening
    fast = paper_trajectory(ti_s=0.1).sample(t)[0]
    path = tmp_path / "fast.csv"
    np.savetxt(path, np.column_stack([t, fast]), delimiter=",", header="t,yd", comments="",
               fmt="%.12g")
    status, _, err = run_main(["simulate", "--out", tmp_path / "a.csv", "--no-plot",
                               "--trajectory", path], capsys)
    assert status == 2 and "too fast for the rig" in err and str(path) in err and "row " in err
    # extending first: Ks·(u_max − cd)·√ps/A = 6.55e-8·9.1·√1e7/7.6576e-4 = 2.461 m/s
    assert "full valve opening 2.461 m/s" in err
    # 0.6 m plateau: beyond the usable stroke 0.9·v/(2A) = 0.5617 m
    far = paper_trajectory(0.6).sample(t * 4)[0]
    path = tmp_path / "far.csv"
    np.savetxt(path, np.column_stack([t * 4, far]), delimiter=",", header="t,yd",
               comments="", fmt="%.12g")
    status, _, err = run_main(["simulate", "--out", tmp_path / "a.csv", "--no-plot",
                               "--trajectory", path], capsys)
    assert status == 2 and "beyond the usable stroke ±0.5617 m" in err
    row = int(np.flatnonzero(np.abs(far) >= 0.9 * CylinderParams().singular_position_m)[0]) + 2
    assert f"row {row}:" in err
    with pytest.raises(InputError, match="too fast"):
        read_reference_csv(tmp_path / "fast.csv").check_within(CylinderParams(), ValveParams())


def test_csv_copy_of_the_paper_trajectory_is_tracked_like_it(tmp_path, capsys):
    ref = _paper_csv(tmp_path / "ref.csv", dt=2e-3)
    for controller in ("cc", "oracle"):
        assert run_main(["simulate", "--out", tmp_path / "p.csv", "--no-plot", "--controller",
                         controller], capsys)[0] == 0
        assert run_main(["simulate", "--out", tmp_path / "r.csv", "--no-plot", "--controller",
                         controller, "--trajectory", ref], capsys)[0] == 0
        rms = []
        for name in ("p", "r"):
            meta = json.loads((tmp_path / f"{name}.json").read_text())
            import pandas as pd

            f = pd.read_csv(tmp_path / f"{name}.csv")
            rms.append(float(np.sqrt(np.mean((f["true_y"] - f["yd"]) ** 2))))
        assert meta["trajectory"]["name"] == "csv(ref.csv)"
        assert rms[1] == pytest.approx(rms[0], rel=0.02)
    assert rms[0] == pytest.approx(0.0587e-3, rel=0.01)  # oracle, today's figure


# -- evaluate on a twin ----------------------------------------------------------------------

def test_evaluate_on_a_twin_with_a_reference_reports_rig_and_provenance(tmp_path, capsys):
    TABLE1.save(tmp_path / "W.npz")
    twin = RigConfig(
        cylinder=CylinderParams(mass_kg=24.0, bulk_modulus_Pa=1.05e9),
        valve=ValveParams(ce_V=-0.6, cd_V=0.8),
        provenance=Provenance(identified=("cylinder.mass_kg", "cylinder.bulk_modulus_Pa",
                                          "valve.ce_V", "valve.cd_V"),
                              assumed=("cylinder.volume_m3", "friction.sigma0_N_per_m"),
                              source="run7.csv", std={"cylinder.mass_kg": 0.8}))
    rig = save_rig(twin, tmp_path / "TWIN.toml")
    ref = _paper_csv(tmp_path / "REF.csv", dt=5e-3)
    status, out, err = run_main(["evaluate", "--weights", tmp_path / "W.npz", "--rig", rig,
                                 "--trajectory", ref, "--no-second", "--json", tmp_path / "m.json",
                                 "--report", tmp_path / "rep" / "report.md"], capsys)
    assert status == 0, err
    doc = json.loads((tmp_path / "m.json").read_text())
    s = doc["settings"]
    assert s["rig_file"] == str(rig) and s["trajectory"] == "csv(REF.csv)"
    assert s["rig_config"] == twin.to_dict() and s["rig"]["mass_kg"] == 24.0
    report = (tmp_path / "rep" / "report.md").read_text()
    assert f"Rig file: `{rig}`" in report
    assert "Identified from `run7.csv`: `cylinder.mass_kg (σ 0.8)`" in report
    assert "Assumed (not identified): `cylinder.volume_m3`, `friction.sigma0_N_per_m`" in report
    assert "## Tracking on `csv(REF.csv)`" in report
    # the twin's numbers are its own: the same run on the paper rig differs
    assert run_main(["evaluate", "--weights", tmp_path / "W.npz", "--trajectory", ref,
                     "--no-second", "--json", tmp_path / "p.json"], capsys)[0] == 0
    paper = json.loads((tmp_path / "p.json").read_text())
    assert paper["cc"]["rms_error_m"] != doc["cc"]["rms_error_m"]
    assert paper["cc"]["rms_error_m"] == pytest.approx(1.542e-3, rel=0.01)


# -- demo ------------------------------------------------------------------------------------

def test_demo_with_the_paper_rig_file_gives_the_same_numbers(tmp_path, capsys):
    rig = save_rig(paper_rig(), tmp_path / "paper.toml")
    small = ["--duration", "4", "--max-iterations", "30", "--restarts", "1", "--no-sweep"]
    status, out_a, _ = run_main(["demo", "--out", tmp_path / "a", *small], capsys)
    assert status == 0
    status, out_b, _ = run_main(["demo", "--out", tmp_path / "b", *small, "--rig", rig], capsys)
    assert status == 0
    assert out_a.splitlines()[0] == out_b.splitlines()[0]  # the printed table
    a = json.loads((tmp_path / "a" / "metrics.json").read_text())
    b = json.loads((tmp_path / "b" / "metrics.json").read_text())
    for key in ("cc", "ccnn", "oracle"):
        assert a[key] == b[key]  # exactly the same numbers
        assert a["second_experiment"][key] == b["second_experiment"][key]
    assert a["settings"]["rig_config"] == b["settings"]["rig_config"] == paper_rig().to_dict()
    assert b["settings"]["rig_file"] == str(rig) and a["settings"]["rig_file"] is None
    assert (tmp_path / "a" / "training_log.csv").read_bytes() == \
        (tmp_path / "b" / "training_log.csv").read_bytes()
    meta = json.loads((tmp_path / "b" / "training_log.json").read_text())
    assert meta["rig_config"] == paper_rig().to_dict()


def test_sampled_reference_runs_the_same_in_python_and_compiled():
    from frictionnet.rig import simulate

    t = np.arange(401) * 5e-3  # 2 s of the paper trajectory at 5 ms
    y, _, _ = paper_trajectory(ti_s=0.25).sample(t * 1.0)
    ref = reference_trajectory(t, y)
    rig = paper_rig()
    logs = [simulate(rig, ref, seed=3, fast=fast) for fast in (True, False)]
    a, b = (log.frame["true_y"].to_numpy() for log in logs)
    assert np.max(np.abs(a - b)) < 1e-9  # the scalar spline evaluation = the array one
    assert np.array_equal(logs[0].frame["yd"], logs[1].frame["yd"])
