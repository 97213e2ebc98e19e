"""frictionnet.baselines on synthetic patterns with known parameters and on EMPS (SPEC §7)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from frictionnet.baselines import CoulombViscousBaseline, StribeckBaseline, baseline_from_dict
from frictionnet.cli import main
from frictionnet.data import make_patterns, read_log
from frictionnet.datasets import emps

EMPS = emps()  # the record bundled as package data (datasets/emps in a clone)
PUBLISHED = {"mass_kg": 95.1089, "viscous_Ns_per_m": 203.5034, "coulomb_N": 20.3935,
             "offset_N": -3.1648}
PUBLISHED_REL_ERROR_PERCENT = 4.0834


def _patterns(n: int = 5000, *, noise_N: float = 0.0, seed: int = 0, mass: float = 20.0,
              fv: float = 800.0, fc: float = 200.0, off: float = 5.0, fc_neg: float | None = None,
              stribeck: tuple[float, float] | None = None) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-3
    v = 0.3 * np.sin(2 * np.pi * 0.7 * t) + 0.05 * np.sin(2 * np.pi * 3.1 * t)
    a = 0.3 * 2 * np.pi * 0.7 * np.cos(2 * np.pi * 0.7 * t) \
        + 0.05 * 2 * np.pi * 3.1 * np.cos(2 * np.pi * 3.1 * t)
    if stribeck is not None:
        fs, vs = stribeck
        fr = (fc + (fs - fc) * np.exp(-(v / vs) ** 2)) * np.tanh(v / 1e-3) + fv * v + off
    elif fc_neg is not None:
        fr = fv * v + np.where(v > 0, fc, 0.0) - np.where(v < 0, fc_neg, 0.0)
    else:
        fr = fv * v + fc * np.sign(v) + off
    fr = fr + rng.normal(0, noise_N, n) if noise_N else fr
    force = mass * a + fr
    return pd.DataFrame({"t": t, "force": force, "velocity": v, "acceleration": a,
                         "friction": fr})


def test_coulomb_viscous_exact() -> None:
    b = CoulombViscousBaseline().fit(_patterns())
    assert b.viscous_Ns_per_m == pytest.approx(800.0, rel=1e-10)
    assert b.coulomb_N == pytest.approx(200.0, rel=1e-10)
    assert b.offset_N == pytest.approx(5.0, rel=1e-9)
    assert b.relative_error < 1e-12


def test_estimate_mass_exact() -> None:
    b = CoulombViscousBaseline(estimate_mass=True).fit(_patterns(mass=33.0))
    assert b.mass_kg == pytest.approx(33.0, rel=1e-10)
    assert b.viscous_Ns_per_m == pytest.approx(800.0, rel=1e-10)


def test_asymmetric_coulomb() -> None:
    b = CoulombViscousBaseline(asymmetric=True).fit(_patterns(fc=180.0, fc_neg=240.0))
    assert b.coulomb_pos_N == pytest.approx(180.0, rel=1e-10)
    assert b.coulomb_neg_N == pytest.approx(240.0, rel=1e-10)
    assert b.coulomb_N == pytest.approx(210.0) and b.offset_N == pytest.approx(-30.0)
    assert b.estimate(0.0, 0.1) == pytest.approx(80.0 + 180.0)
    assert b.estimate(0.0, -0.1) == pytest.approx(-80.0 - 240.0)


def test_standard_deviations_match_scatter() -> None:
    fits = [CoulombViscousBaseline().fit(_patterns(n=2000, noise_N=20.0, seed=s))
            for s in range(30)]
    spread = np.std([f.coulomb_N for f in fits], ddof=1)
    reported = np.mean([f.std["coulomb_N"] for f in fits])
    assert reported == pytest.approx(spread, rel=0.35)  # σ²(XᵀX)⁻¹ predicts the scatter


def test_stribeck_recovers_parameters() -> None:
    pat = _patterns(n=8000, stribeck=(320.0, 0.02), noise_N=2.0)
    s = StribeckBaseline().fit(pat)
    assert s.coulomb_N == pytest.approx(200.0, rel=0.01)
    assert s.static_N == pytest.approx(320.0, rel=0.02)
    assert s.stribeck_velocity_m_per_s == pytest.approx(0.02, rel=0.03)
    assert s.viscous_Ns_per_m == pytest.approx(800.0, rel=0.01)
    assert s.relative_error < 0.02
    assert all(np.isfinite(v) and v > 0 for v in s.std.values())


def test_estimator_interface_and_json_round_trip(tmp_path: Path) -> None:
    pat = _patterns(stribeck=(320.0, 0.02))
    for model in (CoulombViscousBaseline().fit(pat), StribeckBaseline().fit(pat)):
        v = np.linspace(-0.4, 0.4, 41)
        f = np.zeros_like(v)
        arr = model.estimate_array(f, v)
        assert isinstance(model.estimate(0.0, 0.1), float)
        np.testing.assert_allclose(arr, [model.estimate(0.0, x) for x in v], rtol=1e-12)
        path = tmp_path / f"{model.model}.json"
        path.write_text(json.dumps(model.to_dict()))
        again = baseline_from_dict(json.loads(path.read_text()))
        np.testing.assert_allclose(again.estimate_array(f, v), arr, rtol=1e-15)
        assert again.std == model.std


@pytest.fixture(scope="module")
def emps_patterns():
    log = read_log(EMPS, columns={"t": "t_s", "y": "qm_m", "force": "force_N"})
    # the published processing: Butterworth 4th order 100 Hz, filtfilt, central differences,
    # 50 border samples dropped; decimation by 10 is IDIM-LS parallel filtering in the fit
    return make_patterns(log, method="butter-central",
                         params={"cutoff_hz": 100.0, "order": 4, "edge": 50}, mass_kg=95.1089)


def test_emps_published_table(emps_patterns) -> None:
    b = CoulombViscousBaseline(estimate_mass=True, decimate=10).fit(emps_patterns)
    # got: M 95.114, Fv 203.371, Fc 20.409, offset −3.1700, 4.0390 % (≤ 0.16 % off each)
    for key, value in PUBLISHED.items():
        assert getattr(b, key) == pytest.approx(value, rel=0.01), key
    assert abs(100 * b.relative_error - PUBLISHED_REL_ERROR_PERCENT) < 0.3
    assert b.n_samples == 2475


def test_emps_through_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pat = tmp_path / "emps_patterns.csv"
    assert main(["prepare", str(EMPS), "--out", str(pat), "--column", "t=t_s", "--column",
                 "y=qm_m", "--column", "force=force_N", "--method", "butter-central",
                 "--cutoff-hz", "100", "--mass", "95.1089", "--no-plot"]) == 0
    out = tmp_path / "fit.json"
    assert main(["fit-baseline", str(pat), "--estimate-mass", "--decimate", "10",
                 "--json", str(out), "--validate", str(pat)]) == 0
    d = json.loads(out.read_text())
    for key, value in PUBLISHED.items():
        assert d[key] == pytest.approx(value, rel=0.01), key
    assert abs(d["relative_error_percent"] - PUBLISHED_REL_ERROR_PERCENT) < 0.3
    assert d["relative_error"] == pytest.approx(d["relative_error_percent"] / 100)
    assert d["validate"]["relative_error"] == pytest.approx(d["relative_error"], rel=1e-12)
    for key in ("mass_kg_std", "viscous_Ns_per_m_std", "coulomb_N_std", "offset_N_std"):
        assert 0 < d[key] < 0.02 * abs(d[key.removesuffix("_std")])
    printed = capsys.readouterr().out
    assert "95.11" in printed and "4.039" in printed


def test_emps_validation_on_other_half(emps_patterns) -> None:
    f = emps_patterns.frame
    half = len(f) // 2
    first = type(emps_patterns)(frame=f.iloc[:half].reset_index(drop=True),
                                metadata=emps_patterns.metadata)
    second = type(emps_patterns)(frame=f.iloc[half:].reset_index(drop=True),
                                 metadata=emps_patterns.metadata)
    b = CoulombViscousBaseline(estimate_mass=True, decimate=10).fit(first)
    assert b.mass_kg == pytest.approx(PUBLISHED["mass_kg"], rel=0.03)
    assert b.score(second) < 0.06  # the model generalises across halves of the run
