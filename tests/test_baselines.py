"""Parametric baselines (frictionnet.estimators) on synthetic patterns with known parameters
and on EMPS (docs/SPEC.md §7); the parametric estimator file; fit-baseline defaults.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from frictionnet.cli import main
from frictionnet.data import make_patterns, read_log
from frictionnet.datasets import emps
from frictionnet.errors import InputError
from frictionnet.estimators import (
    AsymmetricCoulombBaseline,
    CoulombViscousBaseline,
    FrictionEstimator,
    LuGreStaticBaseline,
    StribeckBaseline,
    baseline_from_dict,
    load_estimator,
)

EMPS = emps()  # the record bundled as package data (datasets/emps in a clone)
PUBLISHED = {"mass_kg": 95.1089, "viscous_Ns_per_m": 203.5034, "coulomb_N": 20.3935,
             "offset_N": -3.1648}
PUBLISHED_REL_ERROR_PERCENT = 4.0834


def _patterns(n: int = 5000, *, noise_N: float = 0.0, seed: int = 0, mass: float = 20.0,
              fv: float = 800.0, fc: float = 200.0, off: float = 5.0, fc_neg: float | None = None,
              stribeck: tuple[float, float] | None = None, lugre: bool = False
              ) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-3
    v = 0.3 * np.sin(2 * np.pi * 0.7 * t) + 0.05 * np.sin(2 * np.pi * 3.1 * t)
    a = 0.3 * 2 * np.pi * 0.7 * np.cos(2 * np.pi * 0.7 * t) \
        + 0.05 * 2 * np.pi * 3.1 * np.cos(2 * np.pi * 3.1 * t)
    if stribeck is not None:
        fs, vs = stribeck
        sign = np.sign(v) if lugre else np.tanh(v / 1e-3)
        fr = (fc + (fs - fc) * np.exp(-(v / vs) ** 2)) * sign + fv * v + off
    elif fc_neg is not None:
        fr = fv * v + np.where(v > 0, fc, 0.0) - np.where(v < 0, fc_neg, 0.0)
    else:
        fr = fv * v + fc * np.sign(v) + off
    fr = fr + rng.normal(0, noise_N, n) if noise_N else fr
    force = mass * a + fr
    return pd.DataFrame({"t": t, "force": force, "velocity": v, "acceleration": a,
                         "friction": fr})


def _fit(model, frame):
    """``model.fit(X, y)`` on a patterns frame: X the frame, y its target column."""
    return model.fit(frame, frame[model.target])


def test_coulomb_viscous_exact() -> None:
    b = _fit(CoulombViscousBaseline(), _patterns())
    assert b.params_["viscous_Ns_per_m"] == pytest.approx(800.0, rel=1e-10)
    assert b.params_["coulomb_N"] == pytest.approx(200.0, rel=1e-10)
    assert b.params_["offset_N"] == pytest.approx(5.0, rel=1e-9)
    assert b.relative_error_ < 1e-12


def test_estimate_mass_exact() -> None:
    pat = _patterns(mass=33.0)
    b = CoulombViscousBaseline(estimate_mass=True)
    assert b.fit_inputs == ("velocity", "acceleration") and b.target == "force"
    b.fit(pat[["velocity", "acceleration"]].to_numpy(), pat["force"])    # an (n, 2) array
    assert b.mass_kg_ == pytest.approx(33.0, rel=1e-10) == b.params_["mass_kg"]
    assert b.params_["viscous_Ns_per_m"] == pytest.approx(800.0, rel=1e-10)
    # predict is the fitted target, τ̂ = M·ÿ + F̂(ẏ); estimate_array the friction alone
    np.testing.assert_allclose(b.predict(pat), pat["force"], rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(b.estimate_array(pat), pat["friction"], rtol=1e-9, atol=1e-6)


def test_asymmetric_coulomb() -> None:
    b = _fit(AsymmetricCoulombBaseline(), _patterns(fc=180.0, fc_neg=240.0))
    p = b.params_
    assert p["coulomb_pos_N"] == pytest.approx(180.0, rel=1e-10)
    assert p["coulomb_neg_N"] == pytest.approx(240.0, rel=1e-10)
    assert p["coulomb_N"] == pytest.approx(210.0) and p["offset_N"] == pytest.approx(-30.0)
    assert b.estimate(0.0, 0.1) == pytest.approx(80.0 + 180.0)
    assert b.estimate(0.0, -0.1) == pytest.approx(-80.0 - 240.0)


def test_standard_deviations_match_scatter() -> None:
    fits = [_fit(CoulombViscousBaseline(), _patterns(n=2000, noise_N=20.0, seed=s))
            for s in range(30)]
    spread = np.std([f.params_["coulomb_N"] for f in fits], ddof=1)
    reported = np.mean([f.std_["coulomb_N"] for f in fits])
    assert reported == pytest.approx(spread, rel=0.35)  # σ²(XᵀX)⁻¹ predicts the scatter


def _assert_stribeck_curve(p: dict[str, float]) -> None:
    """The fitted Stribeck curve is the one `_patterns` draws with its default Fc, Fv and
    ``stribeck=(320.0, 0.02)``: Fc 200 N, Fs 320 N, vs 0.02 m/s, Fv 800 N·s/m."""
    assert p["coulomb_N"] == pytest.approx(200.0, rel=0.01)
    assert p["static_N"] == pytest.approx(320.0, rel=0.02)
    assert p["stribeck_velocity_m_per_s"] == pytest.approx(0.02, rel=0.03)
    assert p["viscous_Ns_per_m"] == pytest.approx(800.0, rel=0.01)


def test_stribeck_recovers_parameters() -> None:
    pat = _patterns(n=8000, stribeck=(320.0, 0.02), noise_N=2.0)
    s = _fit(StribeckBaseline(), pat)
    p = s.params_
    _assert_stribeck_curve(p)
    assert s.relative_error_ < 0.02
    assert all(np.isfinite(v) and v > 0 for v in s.std_.values())


def test_estimator_interface_and_json_round_trip(tmp_path: Path) -> None:
    pat = _patterns(stribeck=(320.0, 0.02))
    for model in (_fit(CoulombViscousBaseline(), pat), _fit(StribeckBaseline(), pat)):
        v = np.linspace(-0.4, 0.4, 41)
        f = np.zeros_like(v)
        arr = model.estimate_array(f, v)
        assert isinstance(model.estimate(0.0, 0.1), float)
        np.testing.assert_allclose(arr, [model.estimate(0.0, x) for x in v], rtol=1e-12)
        path = model.save(tmp_path / f"{model.family}.json")
        again = baseline_from_dict(json.loads(path.read_text()))
        np.testing.assert_allclose(again.estimate_array(f, v), arr, rtol=1e-15)
        assert again.std_ == model.std_ and again.params_ == model.params_


@pytest.fixture(scope="module")
def emps_patterns():
    log = read_log(EMPS, columns={"t": "t_s", "y": "qm_m", "force": "force_N"})
    # the published processing: Butterworth 4th order 100 Hz, filtfilt, central differences,
    # 50 border samples dropped; decimation by 10 is IDIM-LS parallel filtering in the fit
    return make_patterns(log, method="butter-central",
                         params={"cutoff_hz": 100.0, "order": 4, "edge": 50}, mass_kg=95.1089)


def test_emps_published_table(emps_patterns) -> None:
    b = CoulombViscousBaseline(estimate_mass=True)
    b.fit(emps_patterns, emps_patterns.frame["force"])
    assert b.decimate_used_ == 10      # auto: 1 kHz filtered at 100 Hz
    # got: M 95.114, Fv 203.371, Fc 20.409, offset −3.1700, 4.0390 % (≤ 0.16 % off each)
    for key, value in PUBLISHED.items():
        assert b.params_[key] == pytest.approx(value, rel=0.01), key
    assert abs(100 * b.relative_error_ - PUBLISHED_REL_ERROR_PERCENT) < 0.3
    assert b.n_samples_ == 2475


def test_emps_through_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pat = tmp_path / "emps_patterns.csv"
    assert main(["prepare", str(EMPS), "--out", str(pat), "--column", "t=t_s", "--column",
                 "y=qm_m", "--column", "force=force_N", "--method", "butter-central",
                 "--cutoff-hz", "100", "--mass", "95.1089", "--no-plot"]) == 0
    out = tmp_path / "fit.json"
    assert main(["fit-baseline", str(pat), "--estimate-mass",     # decimation by default
                 "--json", str(out), "--validate", str(pat)]) == 0
    d = json.loads(out.read_text())
    for key, value in PUBLISHED.items():
        assert d[key] == pytest.approx(value, rel=0.01), key
    assert abs(d["relative_error_percent"] - PUBLISHED_REL_ERROR_PERCENT) < 0.3
    assert d["relative_error"] == pytest.approx(d["relative_error_percent"] / 100)
    # validated on its own file, every sample: the same as the training patterns' score, and
    # higher than the fit's own error on the decimated data (decimation filters the noise)
    v = d["validate"]
    assert v["relative_error"] == pytest.approx(v["train_relative_error"], rel=1e-12)
    assert d["relative_error"] < v["relative_error"] < 3 * d["relative_error"]
    assert v["extrapolation_fraction"] == 0.0 and 0.9 < v["r2"] <= 1.0
    for key in ("mass_kg_std", "viscous_Ns_per_m_std", "coulomb_N_std", "offset_N_std"):
        assert 0 < d[key] < 0.02 * abs(d[key.removesuffix("_std")])
    printed = capsys.readouterr().out
    assert "95.11" in printed and "4.039" in printed and "decimated by 10 (auto)" in printed
    assert "‖τ − τ̂‖/‖τ‖" in printed and d["target"] == "force" and d["decimate_used"] == 10
    assert type(load_estimator(out)) is CoulombViscousBaseline


def test_emps_validation_on_other_half(emps_patterns) -> None:
    f = emps_patterns.frame
    half = len(f) // 2
    first = type(emps_patterns)(frame=f.iloc[:half].reset_index(drop=True),
                                metadata=emps_patterns.metadata)
    second = type(emps_patterns)(frame=f.iloc[half:].reset_index(drop=True),
                                 metadata=emps_patterns.metadata)
    b = CoulombViscousBaseline(estimate_mass=True).fit(first, first.frame["force"])
    assert b.mass_kg_ == pytest.approx(PUBLISHED["mass_kg"], rel=0.03)
    # the model generalises across halves of the run: R² of τ̂ on the other half
    assert b.score(second, second.frame["force"]) > 0.99
    tau = second.frame["force"].to_numpy()
    assert b.rms_error(second, tau) / np.sqrt(np.mean(tau ** 2)) < 0.06


def test_asymmetric_family_class() -> None:
    a = _fit(AsymmetricCoulombBaseline(), _patterns(fc=180.0, fc_neg=240.0))
    assert a.to_dict()["family"] == "asymmetric" and a.family == "asymmetric"
    assert type(baseline_from_dict(a.to_dict())) is AsymmetricCoulombBaseline


def test_lugre_static_recovers_steady_state_lugre() -> None:
    # the rig's LuGre steady state: gs(v)·sign(v) + σ2·v (docs/SPEC.md §4)
    pat = _patterns(n=8000, stribeck=(320.0, 0.02), lugre=True, noise_N=2.0, off=0.0)
    s = _fit(LuGreStaticBaseline(), pat)
    p = s.params_
    _assert_stribeck_curve(p)
    assert abs(p["offset_N"]) < 0.5
    assert s.estimate(0.0, 0.0) == pytest.approx(p["offset_N"])      # exact sign: 0 at rest
    v = 0.01
    g = 200.0 + 120.0 * np.exp(-(v / 0.02) ** 2)
    assert s.estimate(0.0, v) == pytest.approx(g + 800.0 * v, rel=0.01)
    assert "cannot represent stick" in s.description
    assert s.inputs == ("velocity",)


def test_every_family_is_an_estimator(tmp_path: Path) -> None:
    pat = _patterns(n=4000, stribeck=(320.0, 0.02), noise_N=1.0)
    v = np.linspace(-0.4, 0.4, 41)
    for cls in (CoulombViscousBaseline, AsymmetricCoulombBaseline, StribeckBaseline,
                LuGreStaticBaseline):
        m = _fit(cls(), pat)
        assert isinstance(m, FrictionEstimator) and m.inputs == ("velocity",)
        ref = m.estimate_array(velocity=v)
        np.testing.assert_allclose(m.estimate_array(np.zeros_like(v), v), ref, rtol=1e-15)
        np.testing.assert_allclose(m.estimate_array(pd.DataFrame({"velocity": v})), ref,
                                   rtol=1e-15)
        np.testing.assert_allclose([m.estimate_inputs(force=9.0, velocity=x, position=1.0)
                                    for x in v], ref, rtol=1e-12)
        # predict: one value per row, the friction target (no decimation)
        assert m.predict(pat).shape == (len(pat),)
        np.testing.assert_allclose(m.predict(pat), m.estimate_array(pat), rtol=1e-15)
        # without decimation the R² on the fit data is the one of relative_error_
        assert m.score(pat, pat["friction"]) == pytest.approx(
            1 - m.relative_error_ ** 2 * np.sum(pat["friction"] ** 2)
            / np.sum((pat["friction"] - pat["friction"].mean()) ** 2), rel=1e-9)
        assert "cannot represent stick" in m.description
        # the parametric estimator file
        path = m.save(tmp_path / f"{cls.__name__}.json")
        d = json.loads(path.read_text())
        assert d["format"] == "frictionnet-estimator" and d["family"] == m.to_dict()["family"]
        back = load_estimator(path)
        assert type(back) is cls and back.std_ == m.std_
        np.testing.assert_allclose(back.estimate_array(velocity=v), ref, rtol=1e-15)


@pytest.mark.parametrize("edit,fragment", [
    ({"family": "magic"}, "key 'family': unknown family 'magic'"),
    ({"coulomb_N": "200"}, "key 'coulomb_N': expected a finite number"),
    ({"coulomb_N": None}, "key 'coulomb_N': expected a finite number"),
    ({"static_N": 1e300}, "key 'static_N': expected a finite number"),
    ({"stribeck_velocity_m_per_s": -0.01}, "key 'stribeck_velocity_m_per_s': expected a "
                                           "positive"),
    ({"format_version": 9}, "key 'format_version': unsupported version 9"),
    ({"format": "other"}, "key 'format': expected 'frictionnet-weights'"),
    ({"decimate": 0}, "key 'decimate'"),
])
def test_tampered_parametric_file_refused(tmp_path: Path, edit, fragment) -> None:
    m = _fit(StribeckBaseline(), _patterns(n=3000, stribeck=(320.0, 0.02)))
    d = m.to_dict()
    d.update(edit)
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(d))
    with pytest.raises(InputError) as info:
        load_estimator(p)
    msg = str(info.value)
    assert str(p) in msg and fragment in msg and "\n" not in msg


def test_std_larger_than_value_warns(caplog: pytest.LogCaptureFixture) -> None:
    # true offset 0: its estimate is noise, smaller than its standard deviation
    pat = _patterns(n=2000, off=0.0, noise_N=30.0, seed=4)   # offset ≈ −0.18 σ
    with caplog.at_level(logging.WARNING, logger="frictionnet"):
        b = _fit(CoulombViscousBaseline(), pat)
    assert abs(b.params_["offset_N"]) < b.std_["offset_N"]
    assert len(b.warnings_) == 1 and "offset_N" in b.warnings_[0]
    assert "standard deviation" in caplog.text and "offset_N" in caplog.text
    clean = _fit(CoulombViscousBaseline(), _patterns(n=2000, noise_N=1.0))
    assert clean.warnings_ == []


def test_auto_decimation_from_patterns_metadata() -> None:
    from frictionnet.data import Patterns

    frame = _patterns(n=6000)
    meta = {"sample_period_s": 1e-3, "params": {"cutoff_hz": 100.0}, "mass_kg": 20.0}
    y = frame["friction"]
    auto = CoulombViscousBaseline().fit(Patterns(frame=frame, metadata=meta), y)
    assert auto.decimate_used_ == 10 and auto.n_samples_ == 600
    assert auto.mass_kg_ == 20.0                                  # the recorded mass
    np.testing.assert_allclose(auto.estimate_array(Patterns(frame=frame, metadata=meta)),
                               auto.estimate_array(velocity=frame["velocity"]), rtol=0)
    assert CoulombViscousBaseline().fit(frame, y).decimate_used_ == 1      # no metadata
    off = CoulombViscousBaseline(decimate=1).fit(Patterns(frame=frame, metadata=meta), y)
    assert off.decimate_used_ == 1 and off.n_samples_ == 6000
    savgol = {"sample_period_s": 1e-3, "params": {"window": 31, "polyorder": 3}}
    assert CoulombViscousBaseline().fit(Patterns(frame=frame, metadata=savgol), y
                                        ).decimate_used_ == 1
    few = Patterns(frame=frame.iloc[:450].reset_index(drop=True), metadata=meta)
    assert CoulombViscousBaseline().fit(few, y[:450]).decimate_used_ == 4  # ≥ 100 remain
    assert auto.params_["viscous_Ns_per_m"] == pytest.approx(800.0, rel=1e-6)


def test_fit_baseline_names_the_friction_error(tmp_path: Path, synthetic_patterns_csv: Path,
                                               capsys) -> None:
    pat = synthetic_patterns_csv
    capsys.readouterr()
    out = tmp_path / "fit.json"
    assert main(["fit-baseline", str(pat), "--model", "lugre-static", "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "‖F − F̂‖/‖F‖ (friction target FAc)" in printed and "τ" not in printed.split(
        "relative error")[1]
    d = json.loads(out.read_text())
    assert d["target"] == "friction" and d["family"] == "lugre-static"
    assert d["error_name"].startswith("‖F − F̂‖/‖F‖")
    est = load_estimator(out)
    assert type(est) is LuGreStaticBaseline
    # the file drives the controller: simulate --controller ccnn --weights accepts it
    sim = tmp_path / "sim.csv"
    assert main(["simulate", "--controller", "ccnn", "--weights", str(out), "--out", str(sim),
                 "--trajectory", "excitation", "--duration", "1"]) == 0
    assert "rms tracking error" in capsys.readouterr().out and sim.is_file()
    # … and so does evaluate --weights (the ccnn column uses the parametric model)
    ev = tmp_path / "ev.json"
    assert main(["evaluate", "--weights", str(out), "--no-second", "--json", str(ev)]) == 0
    assert "RMS error / CC RMS error" in capsys.readouterr().out and ev.is_file()


def test_a_parameter_the_data_do_not_see_has_infinite_std(tmp_path) -> None:
    """Only fast sliding (|v| ≥ 0.3 m/s, Stribeck velocity 0.01 m/s): the breakaway level and
    the Stribeck velocity leave no trace in the data. The pseudo-inverse would call them
    exact (σ = 0); they are reported as undetermined, with a warning, and saved as null."""
    import json
    import math

    from frictionnet.estimators import StribeckBaseline

    rng = np.random.default_rng(0)
    n = 4000
    v = np.concatenate([rng.uniform(0.3, 0.8, n // 2), -rng.uniform(0.3, 0.8, n // 2)])
    fr = (250 + 100 * np.exp(-(v / 0.01) ** 2)) * np.sign(v) + 1000 * v \
        + rng.normal(0, 5, n)
    df = pd.DataFrame({"force": fr, "velocity": v, "acceleration": np.zeros(n),
                       "friction": fr})
    m = StribeckBaseline().fit(df[["velocity"]], df["friction"])
    assert m.std_["static_N"] == math.inf
    assert m.std_["stribeck_velocity_m_per_s"] == math.inf
    assert 0 < m.std_["coulomb_N"] < 1.0 and 0 < m.std_["viscous_Ns_per_m"] < 2.0
    assert m.params_["coulomb_N"] == pytest.approx(250.0, abs=2.0)
    # σ = inf, and too few samples below 2·vs: each of the two named twice, nothing else
    assert sum("not determined" in w for w in m.warnings_) == 4
    assert {p["parameter"] for p in m.plausibility_} == {"static_N",
                                                          "stribeck_velocity_m_per_s"}
    assert {p["kind"] for p in m.plausibility_} == {"undetermined"}
    saved = json.loads(m.save(tmp_path / "m.json").read_text())
    assert saved["static_N_std"] is None
