"""`frictionnet compare` / `compare_models`: the JSON contract, the protocol (selection never
sees the held-out block nor --validate), warnings, and the selected model's file.

Fast tests here; the EMPS and simulated-rig acceptance runs are in test_compare_records.py.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("torch")

M_KG = 20.0


def _synthetic(n: int = 4000, *, seed: int = 0, law: str = "stribeck", noise_N: float = 2.0,
               phase: float = 0.0) -> pd.DataFrame:
    """Patterns of a smooth motion with a known velocity-only friction law (truth known)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-3
    w1, w2 = 2 * np.pi * 0.7, 2 * np.pi * 1.9
    y = 0.1 * np.sin(w1 * t + phase) + 0.03 * np.sin(w2 * t)
    v = 0.1 * w1 * np.cos(w1 * t + phase) + 0.03 * w2 * np.cos(w2 * t)
    a = -0.1 * w1**2 * np.sin(w1 * t + phase) - 0.03 * w2**2 * np.sin(w2 * t)
    if law == "stribeck":
        true = (100.0 + 150.0 * np.exp(-(v / 0.05) ** 2)) * np.tanh(v / 1e-3) + 800.0 * v
    else:  # coulomb-viscous, exactly
        true = 120.0 * np.sign(v) + 900.0 * v + 5.0
    friction = true + rng.normal(0.0, noise_N, n)
    force = friction + M_KG * a
    return pd.DataFrame({"t": t, "force": force, "velocity": v, "acceleration": a,
                         "friction": friction, "position": y, "true_friction": true})


def _write(frame: pd.DataFrame, path: Path) -> Path:
    frame.to_csv(path, index=False, float_format="%.12g")
    path.with_suffix(".json").write_text(json.dumps({"format": "frictionnet-patterns",
                                                     "mass_kg": M_KG,
                                                     "sample_period_s": 1e-3}))
    return path


def _rms(a, b) -> float:
    return float(np.sqrt(np.mean((np.asarray(a) - np.asarray(b)) ** 2)))


# ------------------------------------------------------------------------- registry
def test_list_names_every_family_and_says_which_cannot_stick(capsys):
    from frictionnet.cli import main
    from frictionnet.selection import DEFAULT_MODELS, MODEL_FAMILIES

    assert main(["compare", "--list"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == len(MODEL_FAMILIES)
    for line, (name, fam) in zip(out, MODEL_FAMILIES.items(), strict=True):
        assert line.startswith(name + " ")
        assert ("cannot represent stick" in line) == ("force" not in fam.inputs)
    kinds = {MODEL_FAMILIES[n].kind for n in DEFAULT_MODELS}
    assert kinds == {"baseline", "network"}
    assert {"coulomb-viscous", "asymmetric", "stribeck", "lugre-static",
            "paper-net"} <= set(DEFAULT_MODELS)
    paper = MODEL_FAMILIES["paper-net"]
    assert paper.inputs == ("force", "velocity") and paper.spec.hidden == (4,)
    assert paper.optimizer == "sgd" and paper.target_error == 0.01
    assert paper.max_iterations == 10000
    variants = [n for n in DEFAULT_MODELS if MODEL_FAMILIES[n].kind == "network"
                and MODEL_FAMILIES[n].inputs != ("force", "velocity")]
    assert len(variants) >= 2


# ------------------------------------------------------------------------- contract
@pytest.fixture(scope="module")
def cv_run(tmp_path_factory):
    """compare on exact Coulomb–viscous data (baselines only), through the CLI."""
    from frictionnet.cli import main

    tmp = tmp_path_factory.mktemp("cv")
    pat = _write(_synthetic(5000, law="cv", noise_N=0.0), tmp / "P.csv")
    other = _write(_synthetic(3000, law="cv", noise_N=0.0, phase=1.0, seed=3), tmp / "O.csv")
    args = ["compare", str(pat), "--validate", str(other), "--models",
            "coulomb-viscous,asymmetric,stribeck", "--json", str(tmp / "c.json"),
            "--plot", str(tmp / "c.png"), "--report", str(tmp / "c.md"),
            "--save-selected", str(tmp / "sel")]
    assert main(args) == 0
    return tmp, json.loads((tmp / "c.json").read_text())


def test_json_contract_and_exact_scores(cv_run, capsys):
    tmp, d = cv_run
    assert set(d) >= {"selected", "warnings", "models"}
    assert isinstance(d["warnings"], list)
    names = [m["name"] for m in d["models"]]
    assert names == ["coulomb-viscous", "asymmetric", "stribeck"]
    for m in d["models"]:
        assert m["family"] == "baseline" and m["inputs"] == ["velocity"]
        for block in ("holdout", "validation"):
            assert set(m[block]) >= {"rms_friction_N", "relative_error",
                                     "extrapolation_fraction", "rms_true_friction_N"}
            assert 0.0 <= m[block]["extrapolation_fraction"] <= 1.0
    # the data are exactly Coulomb–viscous: its least squares reproduces them
    cv = d["models"][0]
    assert cv["holdout"]["rms_friction_N"] < 1e-6
    assert cv["validation"]["relative_error"] < 1e-8
    assert d["selected"] in ("coulomb-viscous", "asymmetric")      # both span the law
    assert (tmp / "c.png").stat().st_size > 10_000
    report = (tmp / "c.md").read_text()
    assert "## Leaderboard" in report and "c.png" in report and d["selected"] in report


def test_relative_error_is_the_friction_norm_ratio_of_the_saved_model(cv_run):
    """Recompute ‖F − F̂‖/‖F‖ on the last 20 % from the saved file: the JSON must match."""
    from frictionnet.estimators import load_estimator

    tmp, d = cv_run
    sel = next(m for m in d["models"] if m["name"] == d["selected"])
    est = load_estimator(tmp / "sel" / "estimator.json")
    frame = pd.read_csv(tmp / "P.csv")
    held = frame.iloc[len(frame) - round(0.2 * len(frame)):]
    f = held["friction"].to_numpy()
    pred = est.estimate_array(held)
    assert sel["holdout"]["relative_error"] == pytest.approx(
        np.linalg.norm(f - pred) / np.linalg.norm(f), rel=1e-9, abs=1e-12)
    assert sel["holdout"]["rms_friction_N"] == pytest.approx(_rms(f, pred), rel=1e-9,
                                                             abs=1e-12)


def test_no_validation_without_validate_and_tau_error_only_without_force_input(tmp_path):
    """τ-based error ‖τ − (M·ÿ + F̂)‖/‖τ‖ only for models that do not read τ."""
    from frictionnet.estimators import load_estimator
    from frictionnet.selection import compare_models

    pat = _write(_synthetic(3000), tmp_path / "P.csv")
    res = compare_models(pat, models=["coulomb-viscous", "paper-net-lm"], restarts=1)
    d = res.to_dict()
    assert all("validation" not in m for m in d["models"])
    cv, net = d["models"]
    assert net["family"] == "network" and net["inputs"] == ["force", "velocity"]
    assert "force_relative_error" not in net["holdout"]
    res.save_selected(tmp_path / "sel") if res.selected == "coulomb-viscous" else None
    est = res.model("coulomb-viscous").estimator
    frame = pd.read_csv(pat)
    held = frame.iloc[len(frame) - round(0.2 * len(frame)):]
    tau = held["force"].to_numpy()
    tau_hat = M_KG * held["acceleration"].to_numpy() + est.estimate_array(held)
    assert cv["holdout"]["force_relative_error"] == pytest.approx(
        np.linalg.norm(tau - tau_hat) / np.linalg.norm(tau), rel=1e-9)
    if res.selected == "coulomb-viscous":
        assert load_estimator(tmp_path / "sel" / "estimator.json").family == "coulomb-viscous"


# ------------------------------------------------------------------------- protocol
def test_selection_never_looks_at_validate_nor_the_holdout_block():
    """On Stribeck-shaped patterns the Stribeck fit wins the inner block; the validation set
    follows the fitted Coulomb–viscous model exactly, so CV wins it by far. Selection must
    stay with the inner block's choice — it would flip if it looked at --validate."""
    from frictionnet.selection import compare_models

    pat = _synthetic(5000, law="stribeck", noise_N=1.0)
    models = ["coulomb-viscous", "stribeck"]
    alone = compare_models(pat, models=models)
    other = _synthetic(3000, law="cv", noise_N=0.0, phase=0.5)
    other["friction"] = alone.model("coulomb-viscous").estimator.estimate_array(other)
    both = compare_models(pat, models=models, validate=other)
    assert alone.selected == both.selected == "stribeck"
    assert [m.selection_rms_N for m in alone.models] == [m.selection_rms_N for m in both.models]
    val = {m.name: m.validation["rms_friction_N"] for m in both.models}
    assert val["coulomb-viscous"] < 1e-9 < val["stribeck"]     # validate would pick CV
    # the held-out block is not used either: change it completely, selection unchanged
    tail = pat.copy()
    n_hold = round(0.2 * len(tail))
    swap = _synthetic(n_hold, law="cv", noise_N=0.0, seed=9)
    tail.iloc[-n_hold:, :] = swap.to_numpy()
    changed = compare_models(tail, models=models)
    assert changed.selected == "stribeck"
    assert [m.selection_rms_N for m in changed.models] == [m.selection_rms_N
                                                           for m in alone.models]
    assert changed.model("coulomb-viscous").holdout["rms_friction_N"] < \
        changed.model("stribeck").holdout["rms_friction_N"]


def test_networks_keep_the_seed_chosen_on_the_inner_block():
    from frictionnet.selection import compare_models

    res = compare_models(_synthetic(3000), models=["velocity-net"], restarts=3, seed=5)
    m = res.model("velocity-net")
    det = m.details
    assert det["seeds"] == [5, 6, 7]
    scores = det["seed_inner_rms_friction_N"]
    assert det["selected_seed"] == 5 + int(np.argmin(scores))
    assert m.selection_rms_N == pytest.approx(min(scores))
    assert m.n_fit_rows == 3000 - round(0.2 * 3000) - round(0.2 * (3000 - round(0.2 * 3000)))
    assert m.kind == "network" and m.inputs == ("velocity",)
    # a Stribeck curve with 2 N noise: the learned curve is close to the truth
    assert m.holdout["rms_true_friction_N"] < 10.0


def test_blocked_folds_score_every_fold():
    from frictionnet.selection import compare_models

    res = compare_models(_synthetic(4000), models=["coulomb-viscous", "stribeck"], folds=4)
    for m in res.models:
        folds = m.details["fold_rms_friction_N"]
        assert len(folds) == 4
        assert m.selection_rms_N == pytest.approx(float(np.mean(folds)))
    assert res.selected == "stribeck"
    assert res.settings["folds"] == 4
    # a network: K folds × restarts for the score, then its final fit on the inner split
    net = compare_models(_synthetic(3000), models=["velocity-net"], folds=3,
                         restarts=2).model("velocity-net")
    assert len(net.details["fold_rms_friction_N"]) == 3
    assert len(net.details["seed_inner_rms_friction_N"]) == 2
    assert net.selection_rms_N == pytest.approx(float(np.mean(
        net.details["fold_rms_friction_N"])))
    assert net.n_fit_rows == 2400 - round(0.2 * 2400)


# ------------------------------------------------------------------------- warnings
def test_one_direction_data_warn_and_an_unfittable_model_is_reported_not_fatal():
    from frictionnet.selection import compare_models

    frame = _synthetic(3000)
    frame["velocity"] = np.abs(frame["velocity"]) + 0.01          # one direction only
    res = compare_models(frame, models=["coulomb-viscous", "velocity-net"], restarts=1)
    text = " | ".join(res.warnings)
    assert "training data: one-direction data" in text
    assert "coulomb-viscous: not fitted (column 'velocity': the regressors are singular" in text
    assert [m.name for m in res.models] == ["velocity-net"] and res.selected == "velocity-net"
    assert res.to_dict()["settings"]["not_fitted"][0]["name"] == "coulomb-viscous"


def test_stick_only_and_few_speed_levels_warn():
    from frictionnet.selection import compare_models

    frame = _synthetic(3000)
    frame["velocity"] = np.where(frame["velocity"] > 0, 0.2, -0.2)    # two speeds, ±
    res = compare_models(frame, models=["velocity-net"], restarts=1)
    assert any("too few distinct speed levels" in w for w in res.warnings)
    frame["velocity"] = 1e-4 * np.sin(np.arange(len(frame)) / 50.0)
    res = compare_models(frame, models=["velocity-net"], restarts=1)
    assert any("stick-only data" in w for w in res.warnings)


def test_parameter_doubt_is_a_warning():
    """Odd friction on mirrored motion (every sample followed by its mirror image): the
    least-squares offset is 0 and its standard deviation (from the model misfit) exceeds it.
    """
    from frictionnet.selection import compare_models

    half = _synthetic(2000, law="stribeck", noise_N=0.0)
    mirror = half.copy()
    for col in ("force", "velocity", "acceleration", "friction", "position", "true_friction"):
        mirror[col] = -half[col]
    frame = pd.concat([half, mirror]).sort_index(kind="stable").reset_index(drop=True)
    frame["t"] = np.arange(len(frame)) * 1e-3
    res = compare_models(frame, models=["coulomb-viscous"])
    m = res.model("coulomb-viscous")
    assert abs(m.estimator.params_["offset_N"]) < 1e-6 < m.estimator.std_["offset_N"]
    doubt = [w for w in res.warnings if "standard deviation" in w]
    assert doubt == list(m.warnings)
    assert len(doubt) == 1 and doubt[0].startswith("coulomb-viscous: parameter offset_N")


@pytest.fixture(scope="module")
def sim_patterns():
    """A 20 s excitation log of the default simulated rig (truth known), as patterns."""
    from frictionnet.data import prepare
    from frictionnet.rig import paper_rig, simulate
    from frictionnet.trajectory import excitation_trajectory

    traj = excitation_trajectory(duration_s=20.0, seed=2)
    p = prepare(simulate(paper_rig(), traj, seed=0))
    return p.frame.iloc[::4].reset_index(drop=True), p.metadata   # every 4th row: fast fits


def _validation_extrapolation_warnings(res) -> list[str]:
    return [w for w in res.warnings if "extrapolates" in w and "validation" in w]


def test_extrapolation_warning_fires_on_a_force_range_split(sim_patterns):
    from frictionnet.data import Patterns
    from frictionnet.selection import compare_models

    frame, meta = sim_patterns
    limit = float(frame["force"].quantile(0.75))
    low = frame[frame["force"] <= limit].reset_index(drop=True)      # time order kept
    high = frame[frame["force"] > limit].reset_index(drop=True)
    res = compare_models(Patterns(frame=low, metadata=meta), validate=high,
                         models=["coulomb-viscous", "paper-net-lm"], restarts=1)
    warns = _validation_extrapolation_warnings(res)
    assert any(w.startswith("paper-net-lm: the model extrapolates on") for w in warns), warns
    assert res.model("paper-net-lm").validation["extrapolation_fraction"] > 0.9


def test_extrapolation_warning_silent_on_a_random_in_time_split(sim_patterns):
    from frictionnet.data import Patterns
    from frictionnet.selection import compare_models

    frame, meta = sim_patterns
    rng = np.random.default_rng(0)
    pick = np.sort(rng.choice(len(frame), size=len(frame) // 5, replace=False))
    mask = np.zeros(len(frame), bool)
    mask[pick] = True
    res = compare_models(Patterns(frame=frame[~mask].reset_index(drop=True), metadata=meta),
                         validate=frame[mask].reset_index(drop=True),
                         models=["coulomb-viscous", "paper-net-lm"], restarts=1)
    assert _validation_extrapolation_warnings(res) == []
    for m in res.models:
        assert m.validation["extrapolation_fraction"] <= 0.05


# ------------------------------------------------------------------------- CLI
def test_saved_baseline_runs_in_evaluate_and_simulate(cv_run, tmp_path):
    from frictionnet.cli import main

    tmp, d = cv_run
    path = tmp / "sel" / "estimator.json"
    saved = json.loads(path.read_text())
    assert saved["family"] == d["selected"] and saved["format"] == "frictionnet-estimator"
    out = tmp_path / "m.json"
    assert main(["evaluate", "--weights", str(path), "--no-second", "--ts", "0.004",
                 "--json", str(out)]) == 0
    metrics = json.loads(out.read_text())
    assert math.isfinite(metrics["ccnn"]["rms_error_m"])
    log = tmp_path / "log.csv"
    assert main(["simulate", "--out", str(log), "--controller", "ccnn", "--weights", str(path),
                 "--duration", "2", "--ts", "0.004"]) == 0
    assert log.is_file()


def test_saved_network_is_a_weights_file(tmp_path):
    from frictionnet.cli import main
    from frictionnet.estimators import NetworkEstimator, load_estimator

    pat = _write(_synthetic(2500), tmp_path / "P.csv")
    assert main(["compare", str(pat), "--models", "velocity-net", "--restarts", "1",
                 "--json", str(tmp_path / "c.json"), "--save-selected",
                 str(tmp_path / "sel")]) == 0
    est = load_estimator(tmp_path / "sel" / "weights.npz")
    assert isinstance(est, NetworkEstimator) and est.inputs == ("velocity",)
    d = json.loads((tmp_path / "c.json").read_text())
    frame = pd.read_csv(pat)
    held = frame.iloc[len(frame) - round(0.2 * len(frame)):]
    assert _rms(est.estimate_array(held), held["friction"]) == pytest.approx(
        d["models"][0]["holdout"]["rms_friction_N"], rel=1e-9)
    assert est.metadata["compare_name"] == "velocity-net"


@pytest.mark.parametrize("extra, needle", [
    (["--models", "coulomb-viscous,nope"], "--models: unknown model 'nope'"),
    (["--holdout", "1.5"], "--holdout"),
    (["--folds", "1"], "--folds"),
    (["--plot", "x.jpg"], "--plot must end in .png"),
])
def test_cli_bad_options_exit_2_and_write_nothing(tmp_path, capsys, extra, needle):
    from frictionnet.cli import main

    pat = _write(_synthetic(1000), tmp_path / "P.csv")
    out = tmp_path / "c.json"
    assert main(["compare", str(pat), "--json", str(out), *extra]) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_cli_needs_json_and_a_present_column(tmp_path, capsys):
    from frictionnet.cli import main

    pat = _write(_synthetic(1000).drop(columns=["position"]), tmp_path / "P.csv")
    assert main(["compare", str(pat)]) == 2
    assert "--json" in capsys.readouterr().err
    assert main(["compare", str(pat), "--json", str(tmp_path / "c.json"), "--models",
                 "velocity-position-net"]) == 2
    err = capsys.readouterr().err
    assert "P.csv" in err and "'position'" in err and "velocity-position-net" in err
    assert not (tmp_path / "c.json").exists()


# ------------------------------------------------------------------------- train, fit-baseline
def test_fit_baseline_warns_on_speed_levels_and_extrapolation(tmp_path, capsys):
    """The same honest warnings in `fit-baseline`: data that cannot identify the curve, and a
    --validate set outside the fitted velocity range (with its extrapolation fraction)."""
    from frictionnet.cli import main

    frame = _synthetic(3000, law="cv", noise_N=1.0)
    fast_half = np.arange(len(frame)) % 2 == 0       # four speeds, all in one log bin
    frame["velocity"] = np.where(frame["velocity"] > 0, np.where(fast_half, 0.22, 0.2),
                                 np.where(fast_half, -0.25, -0.21))
    pat = _write(frame, tmp_path / "P.csv")
    fast = _synthetic(2000, law="cv", noise_N=1.0)
    fast["velocity"] *= 3.0
    other = _write(fast, tmp_path / "O.csv")
    out = tmp_path / "fit.json"
    assert main(["fit-baseline", str(pat), "--validate", str(other), "--json", str(out)]) == 0
    printed = capsys.readouterr()
    d = json.loads(out.read_text())
    frac = d["validate"]["extrapolation_fraction"]
    v, vo = frame["velocity"], fast["velocity"]
    assert frac == pytest.approx(float(np.mean((vo < v.min()) | (vo > v.max()))))
    assert frac > 0.05
    assert any("too few distinct speed levels" in w for w in d["warnings"])
    assert any(f"extrapolates on {100 * frac:.1f} % of the validation" in w
               for w in d["warnings"])
    # warnings once, on stderr; the result on stdout
    assert printed.err.count("warning: ") == len(d["warnings"])
    assert "the model extrapolates" in printed.err and "warning" not in printed.out


def test_train_warns_on_one_direction_data(tmp_path, capsys):
    from frictionnet.cli import main

    frame = _synthetic(2000)
    frame["velocity"] = np.abs(frame["velocity"]) + 0.01
    pat = _write(frame, tmp_path / "P.csv")
    assert main(["train", str(pat), "--out", str(tmp_path / "run"), "--optimizer", "lm",
                 "--inputs", "velocity", "--hidden", "4", "--max-iterations", "30"]) == 0
    printed = capsys.readouterr()
    assert printed.err.count("one-direction data") == 1
    assert printed.err.startswith("warning: ")
    assert "warning" not in printed.out


def test_json_has_no_nan_even_when_a_score_is_not_finite():
    from frictionnet.selection import ModelResult

    m = ModelResult(name="x", kind="baseline", inputs=("velocity",), description="",
                    selection_rms_N=math.nan, holdout={"rms_friction_N": math.inf},
                    validation=None, estimator=None, n_fit_rows=1, fit_seconds=0.0,
                    details={"a": [1.0, math.nan], "b": {"c": -math.inf}})
    d = m.to_dict()
    assert d["selection"]["rms_friction_N"] is None and d["holdout"]["rms_friction_N"] is None
    assert d["details"] == {"a": [1.0, None], "b": {"c": None}}
    json.dumps(d, allow_nan=False)
