"""Selection a user can trust: inner validation rows spread across the training part,
extrapolation weighed by share, distance and error, the choice between flagged and unflagged
models (and the sentence that says why), non-physical parametric fits, and the
estimator-vs-rig mismatch of ``evaluate``. Fast tests; the acceptance runs on whole records
are in test_selection_slow.py.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from frictionnet.selection import (
    SELECTION_MARGIN,
    blocked_folds,
    correlation_rows,
    extrapolation_flagged,
    extrapolation_report,
    extrapolation_warning,
    inner_split,
)
from frictionnet.selection._policy import Candidate, choose


# ------------------------------------------------------------------ splits
def test_inner_split_spreads_eight_blocks_across_the_part_with_gaps():
    fit, val = inner_split(32_000, 0.2, gap_rows=64)
    assert len(val) == 6400                               # 8 of 40 blocks of 800 rows
    starts = val[np.flatnonzero(np.diff(val, prepend=-10) > 1)]
    assert list(starts) == [800 * (5 * j + 2) for j in range(8)]     # the middle phase
    assert val.min() < 0.1 * 32_000 and val.max() > 0.9 * 32_000
    # 64 rows left out of the fit on each side of each of the 8 blocks
    assert len(fit) == 32_000 - 6400 - 8 * 2 * 64
    assert not set(fit) & set(val)
    near = {int(b) + d for b in starts for d in range(-64, 0)}
    assert not near & set(fit)
    # small parts: fewer, longer blocks (at least 25 rows each), still about 20 %
    fit, val = inner_split(300, 0.2)
    assert len(val) == 60 and len(fit) == 240


def test_inner_split_phase_keeps_the_record_extremes_in_the_fit_rows():
    """A speed peak inside the middle phase's third validation block: with the inputs given,
    another phase is chosen so that every validation row lies inside the fit range."""
    n = 4000
    v = np.sin(np.arange(n) / 40.0)
    v[1200:1210] = 3.0                                   # block 12 of 40 (middle phase: 2+5k)
    x = pd.DataFrame({"velocity": v})
    fit0, val0 = inner_split(n, 0.2)
    assert np.any(v[val0] > v[fit0].max())                # the peak only in validation
    fit, val = inner_split(n, 0.2, inputs=x)
    assert v[val].max() <= v[fit].max() and v[val].min() >= v[fit].min()
    assert len(val) == len(val0)


def test_blocked_folds_each_span_the_record_and_cover_it_once():
    folds = blocked_folds(10_000, 5, blocks_per_fold=8, gap_rows=10)
    allval = np.concatenate([v for _, v in folds])
    assert sorted(allval) == list(range(10_000))
    for fit, val in folds:
        assert len(val) == 2000 and val.min() < 1250 and val.max() >= 8750
        assert not set(fit) & set(val)
    # one block per fold: the contiguous K-fold
    assert [list(v) for _, v in blocked_folds(10, 3)] == [[0, 1, 2, 3], [4, 5, 6], [7, 8, 9]]


def test_correlation_rows_of_the_filter():
    assert correlation_rows({"params": {"cutoff_hz": 15.625}, "sample_period_s": 1e-3}) == 64
    assert correlation_rows({"params": {"cutoff_hz": 80.6}, "sample_period_s": 1e-3}) == 13
    assert correlation_rows({}) == 0 and correlation_rows(None) == 0


# ------------------------------------------------------------------ extrapolation
def test_a_few_far_samples_that_carry_the_error_are_flagged():
    """1.5 % of the samples at 2.2× the training force maximum, carrying 27 % of the squared
    error: a sample count alone (> 5 %) would stay silent."""
    rng = np.random.default_rng(0)
    train = pd.DataFrame({"force": np.r_[0.0, rng.uniform(0.0, 100.0, 5000), 100.0]})
    test = pd.DataFrame({"force": rng.uniform(1.0, 99.0, 1000)})
    test.loc[:14, "force"] = 220.0                        # 15 samples = 1.5 %
    err = np.ones(1000)
    # 15·e² / (15·e² + 985) = 0.27  →  e² = 0.27·985 / (0.73·15)
    err[:15] = math.sqrt(0.27 * 985 / (0.73 * 15))
    rep = extrapolation_report(train, test, error=err)
    assert rep["fraction"] == pytest.approx(0.015)
    assert rep["error_share"] == pytest.approx(0.27, rel=1e-9)
    hi = train["force"].max()
    lo = train["force"].min()
    assert rep["max_distance"] == pytest.approx((220.0 - hi) / (hi - lo))
    assert rep["inputs"]["force"]["test_range"] == [pytest.approx(test["force"].min()), 220.0]
    assert extrapolation_flagged(rep)
    assert extrapolation_warning(rep["fraction"]) is None           # the old rule: silent
    text = extrapolation_warning(rep)
    assert "1.5 % of the held-out samples" in text and "27 % of its squared error" in text
    assert "force reaches 220" in text
    # near the range and carrying little error: not flagged
    test.loc[:14, "force"] = hi + 0.1 * (hi - lo)
    rep = extrapolation_report(train, test, error=np.ones(1000))
    assert rep["max_distance"] == pytest.approx(0.1) and not extrapolation_flagged(rep)


def test_score_prediction_carries_the_weighted_extrapolation():
    from frictionnet.selection import score_prediction

    tr = np.array([[0.0], [1.0]])
    te = np.array([[0.5], [1.5], [0.25], [0.75]])
    s = score_prediction([1.0, 3.0, 1.0, 1.0], [1.0, 1.0, 0.0, 1.0], train_inputs=tr,
                         test_inputs=te)
    assert s["extrapolation_fraction"] == 0.25
    assert s["extrapolation_error_share"] == pytest.approx(4.0 / 5.0)
    assert s["extrapolation_distance"] == pytest.approx(0.5)
    assert extrapolation_flagged(s)


# ------------------------------------------------------------------ the choice
def _cand(name, score, *, n=100, inner_bad=0, inner_err=None, scored=None, implausible=()):
    err = np.full(n, score) if inner_err is None else np.asarray(inner_err, float)
    out = np.zeros(n, bool)
    out[:inner_bad] = True
    return Candidate(name=name, score=float(np.sqrt(np.mean(err ** 2))), inner_error=err,
                     inner_outside=out,
                     inner_flag=(f"extrapolates on {inner_bad} % of the inner validation rows"
                                 if inner_bad else None),
                     scored_flags=scored or {}, implausible=list(implausible))


def test_the_lowest_unflagged_score_wins_and_says_so():
    name, why, eff = choose([_cand("a", 2.0), _cand("b", 1.0), _cand("c", 3.0)])
    assert name == "b" and why.startswith("b: the lowest RMS friction error")
    assert "no extrapolation or plausibility flag" in why and eff["b"] == pytest.approx(1.0)


def test_a_model_extrapolating_on_the_held_out_inputs_loses_to_one_within_reach():
    """Share f of the held-out block outside its range: it must be better by 1.25/(1 − f)."""
    flagged = _cand("net", 1.0, scored={"held-out": (0.9, "extrapolates on 90 % of the "
                                                           "held-out block's inputs")})
    assert flagged.margin == pytest.approx(SELECTION_MARGIN / 0.1)
    name, why, _ = choose([flagged, _cand("vel", 5.0)])
    assert name == "vel"                                  # 5 N < 12.5 × 1 N: within reach
    assert "over net (1 N), which is flagged" in why and "90 % of the held-out" in why
    name, why, _ = choose([flagged, _cand("vel", 20.0)])
    assert name == "net" and "although flagged" in why    # everything else 20× worse
    # 100 % outside: never chosen while another model has a finite score
    every = _cand("net", 0.01, scored={"held-out": (1.0, "extrapolates on 100 %")})
    assert math.isinf(every.margin)
    assert choose([every, _cand("vel", 1e6)])[0] == "vel"
    assert choose([every])[0] == "net"


def test_inner_extrapolation_is_judged_on_the_rows_the_model_covers():
    """The flagged model is better overall, but on the rows inside its range it does not
    beat the unflagged one by the margin: the unflagged one is chosen."""
    e_flag = np.r_[np.full(10, 0.0), np.full(90, 1.0)]    # its error 0 on its 10 outside rows
    e_ok = np.full(100, 1.1)
    e_ok[:10] = 3.0                                       # worse overall (1.40 N vs 0.95 N)
    flag = _cand("f", 0, inner_bad=10, inner_err=e_flag)
    ok = _cand("ok", 0, inner_err=e_ok)
    assert flag.score < ok.score
    name, why, _ = choose([flag, ok])
    assert name == "ok" and "on the inner rows inside its range" in why
    # better by more than the margin on the rows it covers: kept
    e_ok[10:] = 1.0 * SELECTION_MARGIN * 1.01
    name, why, _ = choose([flag, _cand("ok", 0, inner_err=e_ok)])
    assert name == "f"


def test_a_non_physical_fit_loses_to_a_plausible_one_within_reach():
    bad = _cand("stribeck", 1.0, implausible=["static level below the Coulomb level"])
    name, why, _ = choose([bad, _cand("cv", 1.2)])
    assert name == "cv" and "non-physical fit: static level below the Coulomb level" in why
    assert choose([bad, _cand("cv", 1.3)])[0] == "stribeck"


# ------------------------------------------------------------------ compare: blocks and flags
M_KG = 20.0


def _patterns(n=4000, *, amp=0.1, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-3
    w = 2 * np.pi * 0.7
    v = amp * w * np.cos(w * t)
    a = -amp * w * w * np.sin(w * t)
    true = 120.0 * np.tanh(v / 1e-3) + 900.0 * v
    fr = true + rng.normal(0.0, 1.0, n)
    return pd.DataFrame({"t": t, "force": fr + M_KG * a, "velocity": v, "acceleration": a,
                         "friction": fr, "position": amp * np.sin(w * t),
                         "true_friction": true})


def test_compare_reports_every_block_and_says_why_in_json_and_table(tmp_path, capsys):
    from frictionnet.cli import main

    frame = _patterns()
    # the held-out block moves twice as fast: every model extrapolates there (the split)
    n_hold = round(0.2 * len(frame))
    fast = _patterns(n_hold, amp=0.2, seed=1)
    frame.iloc[-n_hold:, 1:] = fast.iloc[:, 1:].to_numpy()
    path = tmp_path / "P.csv"
    frame.to_csv(path, index=False)
    path.with_suffix(".json").write_text(json.dumps({"mass_kg": M_KG,
                                                     "sample_period_s": 1e-3}))
    out = tmp_path / "c.json"
    assert main(["compare", str(path), "--json", str(out), "--models",
                 "coulomb-viscous,stribeck"]) == 0
    printed = capsys.readouterr()
    d = json.loads(out.read_text())
    assert d["selection_reason"] and d["selection_reason"].startswith(d["selected"])
    assert f"selected (* above): {d['selection_reason']}" in printed.out
    assert d["settings"]["inner"]["scheme"] == "blocks spread across the training part"
    assert d["settings"]["inner"]["validation_blocks"] == 8
    for m in d["models"]:
        ext = m["extrapolation"]
        assert set(ext) == {"training", "inner", "held-out"}
        assert ext["training"]["fraction"] == 0.0          # baselines: the whole part
        assert 0.4 < ext["held-out"]["fraction"] <= 1.0     # the fast held-out block
        # ... but that is the split, the same for both models: neither is flagged for it
        assert ext["held-out"]["shared_fraction"] == pytest.approx(
            ext["held-out"]["fraction"])
        assert ext["held-out"]["flagged"] is False and m["selection"]["flags"] == []
        assert m["selection"]["margin"] == 1.0
    shared = [w for w in d["warnings"] if w.startswith("every model extrapolates on")]
    assert len(shared) == 1 and "held-out samples (velocity spans" in shared[0]
    assert not any("the model extrapolates" in w for w in d["warnings"])
    assert d["settings"]["extrapolation_shared"]["held-out"] > 0.4


def test_compare_help_shows_json_as_required(capsys):
    from frictionnet.cli import main

    with pytest.raises(SystemExit):
        main(["compare", "--help"])
    text = capsys.readouterr().out
    usage = text.split("\n\n")[0]
    assert "compare PATTERNS.csv --json OUT.json" in usage and "[--json" not in usage
    required = text.split("required (except with --list):")[1]
    assert required.lstrip().startswith("--json OUT.json")


# ------------------------------------------------------------------ parametric plausibility
def _velocity_patterns(law, n=6000, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-3
    v = 0.3 * np.sin(2 * np.pi * 0.5 * t) + 0.05 * np.sin(2 * np.pi * 2.1 * t)
    return pd.DataFrame({"velocity": v, "friction": law(v) + rng.normal(0, 1.0, n)})


def test_negative_viscous_coefficient_is_non_physical():
    from frictionnet.estimators import CoulombViscousBaseline

    df = _velocity_patterns(lambda v: 300.0 * np.sign(v) - 200.0 * v)
    m = CoulombViscousBaseline().fit(df[["velocity"]], df["friction"])
    assert m.params_["viscous_Ns_per_m"] == pytest.approx(-200.0, rel=0.02)
    flags = [p for p in m.plausibility_ if p["kind"] == "non-physical"]
    assert [p["parameter"] for p in flags] == ["viscous_Ns_per_m"]
    assert "negative viscous coefficient" in m.warnings_[0]
    d = m.to_dict()
    assert d["plausibility"] == m.plausibility_ and d["warnings"] == m.warnings_
    again = type(m).from_dict(json.loads(json.dumps(d)))
    assert again.plausibility_ == m.plausibility_


def test_static_level_below_coulomb_is_non_physical():
    """Friction that rises below 20 mm/s instead of falling (an inverse Stribeck bump): the
    fit's static level Fs comes out below its Coulomb level Fc."""
    from frictionnet.estimators import LuGreStaticBaseline

    df = _velocity_patterns(lambda v: (300.0 - 150.0 * np.exp(-(v / 0.02) ** 2)) * np.sign(v)
                            + 500.0 * v)
    m = LuGreStaticBaseline().fit(df[["velocity"]], df["friction"])
    assert m.params_["static_N"] == pytest.approx(150.0, rel=0.05)
    assert m.params_["coulomb_N"] == pytest.approx(300.0, rel=0.02)
    texts = [p["text"] for p in m.plausibility_ if p["kind"] == "non-physical"]
    assert len(texts) == 1 and "static level Fs = " in texts[0] and "below the Coulomb" in texts[0]


def test_plausible_stribeck_fit_has_no_flag():
    from frictionnet.estimators import StribeckBaseline

    df = _velocity_patterns(lambda v: (250.0 + 100.0 * np.exp(-(v / 0.02) ** 2))
                            * np.tanh(v / 1e-3) + 1000.0 * v)
    m = StribeckBaseline().fit(df[["velocity"]], df["friction"])
    assert m.params_["static_N"] == pytest.approx(350.0, rel=0.05)
    assert m.plausibility_ == [] and m.warnings_ == []


@pytest.fixture(scope="module")
def emps_patterns():
    from frictionnet.data import prepare
    from frictionnet.datasets import emps

    return prepare(emps(), columns={"t": "t_s", "y": "qm_m", "force": "force_N"},
                   mass_kg=95.1089)


def test_emps_stribeck_breakaway_below_the_resolution_and_undetermined(emps_patterns):
    """EMPS (a 20 N Coulomb axis): the Stribeck fit puts a breakaway of several times the
    Coulomb level (about 130 N at 0.3 mm/s) inside the 1 mm/s smooth sign; its static level
    and speed rest on a handful of samples."""
    from frictionnet.estimators import LuGreStaticBaseline, StribeckBaseline

    p = emps_patterns
    m = StribeckBaseline().fit(p, p.frame["friction"])
    assert m.params_["coulomb_N"] == pytest.approx(20.4, abs=0.5)
    assert m.params_["static_N"] > 5.0 * m.params_["coulomb_N"]
    assert m.params_["stribeck_velocity_m_per_s"] < 1e-3
    kinds = {(f["parameter"], f["kind"]) for f in m.plausibility_}
    assert ("stribeck_velocity_m_per_s", "non-physical") in kinds
    assert {("static_N", "undetermined"), ("stribeck_velocity_m_per_s", "undetermined")} <= kinds
    text = next(f["text"] for f in m.plausibility_ if f["kind"] == "non-physical")
    assert "below the velocity resolution 1 mm/s" in text and "smooth-sign width" in text
    lugre = LuGreStaticBaseline().fit(p, p.frame["friction"])
    assert lugre.params_["static_N"] < lugre.params_["coulomb_N"]
    assert [f["parameter"] for f in lugre.plausibility_ if f["kind"] == "non-physical"] \
        == ["static_N"]


def test_fit_baseline_prints_and_writes_the_flags(tmp_path, capsys):
    from frictionnet.cli import main

    df = _velocity_patterns(lambda v: 300.0 * np.sign(v) - 200.0 * v)
    df["t"] = np.arange(len(df)) * 1e-3
    df["acceleration"] = np.gradient(df["velocity"], 1e-3)
    df["force"] = df["friction"] + M_KG * df["acceleration"]
    df["position"] = np.cumsum(df["velocity"]) * 1e-3
    path = tmp_path / "P.csv"
    df.to_csv(path, index=False)
    out = tmp_path / "fit.json"
    assert main(["fit-baseline", str(path), "--model", "coulomb-viscous", "--json",
                 str(out)]) == 0
    err = capsys.readouterr().err
    assert "warning: " in err and "negative viscous coefficient" in err
    d = json.loads(out.read_text())
    assert d["plausibility"][0]["parameter"] == "viscous_Ns_per_m"
    assert d["plausibility"][0]["kind"] == "non-physical"


def test_compare_prefers_a_plausible_model_within_reach():
    """Inverse-Stribeck friction: the Stribeck-curve fits are non-physical; unless one is
    better than the best plausible model by the margin, the plausible one is chosen."""
    from frictionnet.selection import compare_models

    rng = np.random.default_rng(4)
    frame = _patterns(6000)
    v = frame["velocity"].to_numpy()
    true = (300.0 - 60.0 * np.exp(-(v / 0.02) ** 2)) * np.sign(v) + 500.0 * v
    frame["true_friction"] = true
    frame["friction"] = true + rng.normal(0.0, 15.0, len(frame))
    frame["force"] = frame["friction"] + M_KG * frame["acceleration"]
    res = compare_models(frame, models=["coulomb-viscous", "lugre-static"])
    lugre = res.model("lugre-static")
    assert any(f.startswith("non-physical fit") for f in lugre.selection_flags)
    assert lugre.selection_margin == SELECTION_MARGIN
    cv = res.model("coulomb-viscous")
    assert lugre.selection_rms_N < cv.selection_rms_N < SELECTION_MARGIN * lugre.selection_rms_N
    assert res.selected == "coulomb-viscous"
    assert "lugre-static" in res.reason and "non-physical" in res.reason
    assert res.to_dict()["models"][1]["selection"]["flags"] == list(lugre.selection_flags)


# ------------------------------------------------------------------ evaluate: estimator vs rig
def test_an_emps_fit_on_the_hydraulic_rig_is_named_a_mismatch(emps_patterns):
    from frictionnet.estimators import CoulombViscousBaseline, training_domain
    from frictionnet.evaluation import estimator_rig_mismatch
    from frictionnet.rig import paper_rig

    p = emps_patterns
    m = CoulombViscousBaseline().fit(p, p.frame["friction"])
    dom = training_domain(m)
    assert dom["mass_kg"] == pytest.approx(95.1089) and dom["input"] == "force"
    assert dom["ranges"]["velocity"][1] == pytest.approx(p.frame["velocity"].max())
    rig = paper_rig()
    lines = estimator_rig_mismatch(m, rig)
    assert "95.11 kg moving mass; this rig moves 20.66 kg" in lines[0]
    fmax = float(p.frame["force"].abs().max())
    assert f"training forces reach {fmax:.4g} N" in lines[1]
    assert "7658 N" in lines[1]
    assert "logged force column" in lines[-1]
    # a closed-loop run at the paper trajectory's speeds leaves its velocity range
    t = np.arange(8000) * 1e-3
    run = pd.DataFrame({"y": 0.3 * np.sin(t), "pa": np.full(8000, 5e6), "pb": np.full(8000, 5e6),
                        "true_v": 0.66 * np.cos(2.2 * t)})
    lines = estimator_rig_mismatch(m, rig, run=run)
    run_line = next(w for w in lines if "closed-loop run" in w)
    lo, hi = dom["ranges"]["velocity"]
    v = run["true_v"].to_numpy()
    share = float(np.mean((v < lo) | (v > hi)))
    assert f"training range on {100 * share:.1f} % of the samples" in run_line
    assert "velocity over [-0.66, 0.66] m/s" in run_line


def test_a_model_of_this_rig_gives_no_mismatch():
    from frictionnet.estimators import NetSpec, NetworkEstimator, domain_of
    from frictionnet.evaluation import estimator_rig_mismatch
    from frictionnet.rig import paper_rig

    frame = pd.DataFrame({"force": [-900.0, 900.0], "velocity": [-0.7, 0.7],
                          "position": [-0.3, 0.3], "friction": [-950.0, 950.0]})
    dom = domain_of(frame, {"mass_kg": 20.66, "input": "pressures"})
    est = NetworkEstimator.from_flat(NetSpec(), [1.0] * NetSpec().n_flat,
                                     metadata={"training_domain": dom})
    assert estimator_rig_mismatch(est, paper_rig()) == []
    heavy = NetworkEstimator.from_flat(NetSpec(), [1.0] * NetSpec().n_flat,
                                       metadata={"training_domain": {**dom, "mass_kg": 95.0}})
    assert len(estimator_rig_mismatch(heavy, paper_rig())) == 1
    # no recorded domain (Table 1, the oracle): nothing is claimed
    assert estimator_rig_mismatch(NetworkEstimator.table1(), paper_rig()) == []
