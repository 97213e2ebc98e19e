"""identify's automatic choices: the computation delay found from the log, the controller the
closed-loop validation replays, the sensor noise measured from the log, the twin's
controller section."""

from __future__ import annotations

import json
import logging

import pytest

from frictionnet.control import CascadeGains
from frictionnet.errors import ParameterError
from frictionnet.identification import identify
from frictionnet.params import CylinderParams, ValveParams
from frictionnet.rig import LuGreFriction, RigConfig, SensorParams, paper_rig, simulate
from frictionnet.trajectory import excitation_trajectory

P = CylinderParams()
#: the README's stand-in rig (mass +30 %, β −30 %, Ks +20 %, edges ±50 %, friction +30 %),
#: with a quiet sensor set (1 µm, 5 kPa), one sample of computation delay and a softer
#: pressure loop (KP 250 1/s, at which that delay does not make the loop chatter)
RIG = RigConfig(cylinder=CylinderParams(mass_kg=P.mass_kg * 1.3, bulk_modulus_Pa=6.3e8,
                                        valve_gain=7.86e-8),
                valve=ValveParams(ce_V=-0.75, cd_V=0.45),
                friction=LuGreFriction(coulomb_N=325.0, static_N=455.0,
                                       sigma2_N_s_per_m=700.0),
                sensors=SensorParams(position_noise_m=1e-6, pressure_noise_Pa=5e3),
                delay_samples=1).with_gains(kp_per_s=250.0)
_COLUMNS = ["t", "y", "pa", "pb", "uc", "yd"]


@pytest.fixture(scope="module")
def log():
    return simulate(RIG, excitation_trajectory(12.0, seed=1), seed=1)


@pytest.fixture(scope="module")
def undeclared(log):
    """The log as a user's CSV: the columns only, no metadata (no delay, no controller)."""
    return identify(log.frame[_COLUMNS])


def _beta_error(res) -> float:
    return res.value("bulk_modulus_Pa") / RIG.cylinder.bulk_modulus_Pa - 1.0


def test_an_undeclared_delay_is_found_from_the_log(undeclared):
    d = undeclared.details["delay"]
    assert d["method"] == "auto" and d["declared"] == {}
    assert d["chosen"] == 1 and undeclared.to_rig().delay_samples == 1
    # the evidence: every scanned delay's chamber-fit residual, 0 … two past the best
    assert d["candidates"] == [0, 1, 2, 3]
    r = dict(zip(d["candidates"], d["relative_residual"], strict=True))
    assert min(r, key=r.get) == 1
    assert d["margin"] == pytest.approx(min(r[0], r[2]) / r[1]) and d["margin"] > 10.0
    assert d["warnings"] == []
    # with it, β within 5 % (without: below, next test), and the chamber parameters exact
    assert abs(_beta_error(undeclared)) < 0.05
    assert undeclared.value("valve_gain") == pytest.approx(RIG.cylinder.valve_gain, rel=0.02)
    assert abs(undeclared.value("cd_V") - RIG.valve.cd_V) < 0.02


def test_a_forced_delay_the_log_contradicts_is_warned_about(log, undeclared, caplog):
    with caplog.at_level(logging.WARNING, logger="frictionnet"):
        res = identify(log.frame[_COLUMNS], delay_samples=0, validate=False)
    d = res.details["delay"]
    assert d["method"] == "forced" and d["chosen"] == 0 and res.to_rig().delay_samples == 0
    # the same scan as the automatic choice, another choice (the edges searched in full at
    # the forced delay, polished from there at the others: residuals within 1 %)
    assert d["relative_residual"] == pytest.approx(
        undeclared.details["delay"]["relative_residual"], rel=0.01)
    (warning,) = d["warnings"]
    ratio = d["relative_residual"][0] / d["relative_residual"][1]
    assert f"×{ratio:.3g} better at 1 sample" in warning and "0 samples is forced" in warning
    assert warning in caplog.text
    assert _beta_error(res) < -0.10  # what a wrong delay does to β


def test_a_declared_delay_the_log_contradicts_is_warned_about(log):
    res = identify(log, start=RIG.replace(delay_samples=0), validate=False,
                   free="bulk_modulus,valve_gain,leakage,deadzone")
    d = res.details["delay"]
    assert d["declared"] == {"LOG.json": 1, "the start rig": 0}
    assert d["chosen"] == 1
    (warning,) = d["warnings"]
    assert "contradicts the computation delay the start rig declares (0 samples)" in warning
    # None: the declared delay (LOG.json's first), checked the same way
    declared = identify(log, delay_samples=None, validate=False,
                        free="bulk_modulus,valve_gain,leakage,deadzone")
    assert declared.details["delay"]["method"] == "declared"
    assert declared.details["delay"]["chosen"] == 1 and declared.details["delay"]["warnings"] == []


def test_sensor_noise_is_measured_from_the_log(undeclared):
    """The log's 1 µm / 5 kPa, not the start's (the paper's) 5 µm / 0.2 bar."""
    twin = undeclared.to_rig()
    assert twin.sensors.position_noise_m == pytest.approx(1e-6, rel=0.12)
    assert twin.sensors.pressure_noise_Pa == pytest.approx(5e3, rel=0.05)
    e = undeclared.estimates
    assert e["position_noise_m"]["start"] == 5e-6 and e["pressure_noise_Pa"]["start"] == 2e4
    assert e["position_noise_m"]["value"] == twin.sensors.position_noise_m
    assert e["position_noise_m"]["source"].startswith("log: white-noise floor")
    assert "sensors.position_noise_m" in twin.provenance.identified
    assert "sensors.pressure_filter_rad_per_s" in twin.provenance.assumed
    # the filter is the start's (a log cannot show it)
    assert twin.sensors.pressure_filter_rad_per_s == paper_rig().sensors.pressure_filter_rad_per_s


def test_sensor_noise_that_agrees_with_the_start_keeps_it():
    log = simulate(RIG.replace(sensors=SensorParams(), delay_samples=0),
                   excitation_trajectory(12.0, seed=2), seed=2)
    res = identify(log, start=RIG.replace(sensors=SensorParams(), delay_samples=0),
                   validate=False, free="sensor_noise,valve_gain")
    n = res.details["sensor_noise"]["raw"]
    assert n["position_noise_m"] == pytest.approx(5e-6, rel=0.12)
    assert n["pressure_noise_Pa"] == pytest.approx(2e4, rel=0.05)
    assert res.sensors == SensorParams()  # within its σ of the start: the start's value
    assert "kept" in res.estimates["pressure_noise_Pa"]["note"]
    fixed = identify(log, validate=False, free="valve_gain")
    assert "sensor_noise" not in fixed.details and "position_noise_m" not in fixed.estimates
    assert fixed.assumed["position_noise_m"] == "given (not free)"


def test_a_guessed_controller_does_not_judge_the_twin(undeclared):
    """Without LOG.json or start rig, the closed loop replays the paper's controller (KP 500
    on a rig run at 250): it says so, and its figures do not make the twin 'poor'."""
    cl = undeclared.validation["closed_loop"]
    assert cl["controller_guessed"] is True
    assert cl["controller_sources"] == {"gains": "paper preset (guessed)",
                                        "beliefs": "paper preset (guessed)"}
    assert cl["gains"]["kp_per_s"] == 500.0
    assert "do not judge the twin" in cl["note"]
    assert "closed-loop" not in undeclared.validation.get("warning", "")
    assert "tracking-error RMS" not in undeclared.validation.get("warning", "")
    c = undeclared.details["controller"]
    assert c["guessed"] is True and "paper preset (guessed)" in c["twin"]


def test_the_logged_controller_is_replayed_and_becomes_the_twins(log):
    """With LOG.json the closed loop replays the logged controller (KP 250, its beliefs), the
    twin's [controller] gets its gains and no beliefs are copied from the start rig."""
    start = paper_rig().replace(controller_cylinder=CylinderParams(mass_kg=30.0))
    res = identify(log, start=start)
    cl = res.validation["closed_loop"]
    assert cl["controller_sources"] == {"gains": "LOG.json", "beliefs": "LOG.json"}
    assert cl["controller_guessed"] is False and "note" not in cl
    assert cl["gains"]["kp_per_s"] == 250.0
    assert cl["controller_believes"]["cylinder"]["mass_kg"] == pytest.approx(
        RIG.cylinder.mass_kg)
    assert cl["tracking_error_fit_percent"] > 70.0
    assert cl["tracking_error_rms_ratio"] == pytest.approx(1.0, abs=0.15)
    twin = res.to_rig()
    assert twin.gains.kp_per_s == 250.0 and twin.delay_samples == 1
    assert twin.controller_cylinder is None and twin.controller_valve is None
    c = res.details["controller"]
    assert c["start_beliefs_dropped"] is True and c["twin"].startswith("gains from LOG.json")
    report = res.to_dict()
    assert report["twin"]["controller"]["kp_per_s"] == 250.0
    assert report["twin"]["controller"]["delay_samples"] == 1
    json.dumps(report, default=float)
    # options over LOG.json: KP given, the rest from the log's metadata
    opt = identify(log, controller={"kp_per_s": 300.0}, free="valve_gain", validate=False)
    assert opt.details["controller"]["sources"]["gains"] == "options (kp_per_s) over LOG.json"
    assert opt.to_rig().gains.kp_per_s == 300.0
    assert opt.to_rig().gains.kd_N_s_per_m == RIG.gains.kd_N_s_per_m


def test_the_estimators_doubts_about_the_start_fit_are_not_warnings(log, caplog):
    """The static start fit's doubts name values the output does not show: details only."""
    with caplog.at_level(logging.WARNING, logger="frictionnet"):
        res = identify(log.frame[_COLUMNS], validate=False, free="mass,friction")
    assert "stribeck fit" not in caplog.text
    start_fit = res.details["mechanics"]["static_start_fit"]
    assert set(start_fit) == {"coulomb_N", "samples", "doubts"}
    assert start_fit["coulomb_N"] > 0


def test_bad_delay_and_controller_arguments(log):
    with pytest.raises(ParameterError, match="delay_samples"):
        identify(log, delay_samples="one")
    with pytest.raises(ParameterError, match="controller"):
        identify(log, controller=RIG)
    with pytest.raises(ParameterError, match="unknown CascadeGains field 'kp'"):
        identify(log, controller={"kp": 250.0})
    with pytest.raises(ParameterError, match="CascadeGains.kp_per_s"):
        identify(log, controller={"kp_per_s": -1.0})
    with pytest.raises(ParameterError, match="IdentifySettings.max_delay_samples"):
        from frictionnet.identification import IdentifySettings

        IdentifySettings(max_delay_samples=-1)
    assert CascadeGains().kp_per_s == 500.0


def test_cli_delay_and_controller_options(tmp_path, log, capsys):
    from frictionnet.cli import main

    csv = tmp_path / "log.csv"
    log.frame[_COLUMNS].to_csv(csv, index=False)
    out = tmp_path / "twin.toml"
    for bad in (["--delay", "one"], ["--delay", "-1"], ["--kp", "-1"], ["--max-delay", "-2"]):
        assert main(["identify", str(csv), "--out", str(out), *bad]) == 2, bad
        err = capsys.readouterr().err
        assert bad[0] in err and err.count("\n") == 1, err
    assert not out.exists()
    js = tmp_path / "twin.json"
    assert main(["identify", str(csv), "--out", str(out), "--json", str(js), "--delay", "0",
                 "--no-validate", "--free", "bulk_modulus,valve_gain,leakage,deadzone"]) == 0
    captured = capsys.readouterr()
    assert "0 samples is forced" in captured.err and "better at 1 sample" in captured.err
    assert "computation delay: 0 sample(s), forced (--delay)" in captured.out
    report = json.loads(js.read_text())
    assert report["details"]["delay"]["chosen"] == 0
    assert report["details"]["delay"]["candidates"] == [0, 1, 2, 3]
