"""Identification of a digital twin from one simulated log (frictionnet.identification)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from frictionnet.control import CascadeController
from frictionnet.errors import InputError, ParameterError
from frictionnet.identification import (
    IdentificationResult,
    IdentifySettings,
    fit_percent,
    identify,
)
from frictionnet.params import CylinderParams, ValveParams
from frictionnet.rig import (
    LuGreFriction,
    RigConfig,
    SensorParams,
    StribeckFriction,
    replay_open_loop,
    simulate,
)
from frictionnet.trajectory import excitation_trajectory, paper_trajectory

# one worker runs them all: the compiled replay kernels and the logs are made once
pytestmark = pytest.mark.xdist_group("identify")

P = CylinderParams()
# three rigs that differ from the paper's: mass ±30 %, β ±30 %, Ks ±20 %, edges ±50 %,
# friction levels ±30 %
RIGS = {
    "A": (CylinderParams(mass_kg=P.mass_kg * 1.3, bulk_modulus_Pa=9e8 * 0.7,
                         valve_gain=6.55e-8 * 1.2),
          ValveParams(ce_V=-0.75, cd_V=0.45),
          LuGreFriction(coulomb_N=325.0, static_N=455.0, sigma2_N_s_per_m=700.0)),
    "B": (CylinderParams(mass_kg=P.mass_kg * 0.75, bulk_modulus_Pa=9e8 * 0.75,
                         valve_gain=6.55e-8 * 0.85),
          ValveParams(ce_V=-0.3, cd_V=1.3),
          LuGreFriction(coulomb_N=187.5, static_N=262.5, sigma2_N_s_per_m=750.0)),
    "C": (CylinderParams(mass_kg=P.mass_kg * 1.2, bulk_modulus_Pa=9e8 * 1.25,
                         valve_gain=6.55e-8 * 0.85),
          ValveParams(ce_V=-0.7, cd_V=0.5),
          StribeckFriction(coulomb_N=312.5, static_N=440.0, viscous_N_s_per_m=1250.0)),
}


def _plant(rig: str, **changes) -> RigConfig:
    cyl, valve, fric = RIGS[rig]
    return RigConfig(cylinder=cyl, valve=valve, friction=fric, sensors=SensorParams()).replace(
        **changes)


def _log(rig: str, duration_s: float, seed: int = 1, **changes):
    traj = excitation_trajectory(duration_s, seed=seed)
    # the logged run: the controller believes the paper's rig (the user's starting file)
    return simulate(_plant(rig, **changes), traj, controller=CascadeController(traj), seed=seed)


def _start(rig: str, **changes) -> RigConfig:
    """The user's starting rig: the paper's, with the friction model of the right type."""
    friction = LuGreFriction() if isinstance(RIGS[rig][2], LuGreFriction) else StribeckFriction()
    return RigConfig(friction=friction, **changes)


def test_plot_identification_draws_the_validation(tmp_path):
    from frictionnet.identification import plot_identification

    res = identify(_log("A", 8.0), start=_start("A"))
    ol, cl = res.traces["open_loop"], res.traces["closed_loop"]
    assert ol["v_twin"].shape == ol["t_s"].shape == (res.validation["open_loop"]["windows"],
                                                     1000)
    # the traces are what the fit % was computed on
    good = np.all(np.isfinite(ol["v_twin"]), axis=1)
    assert fit_percent(ol["v_log"][good].ravel(), ol["v_twin"][good].ravel()) == \
        pytest.approx(res.validation["open_loop"]["velocity_fit_percent"])
    assert fit_percent(cl["e_log_m"], cl["e_twin_m"]) == pytest.approx(
        res.validation["closed_loop"]["tracking_error_fit_percent"])
    out = plot_identification(res, tmp_path / "v.png")
    assert out.stat().st_size > 10_000
    with pytest.raises(ParameterError, match="validate"):
        plot_identification(identify(_log("A", 8.0), validate=False), tmp_path / "x.png")
    assert not (tmp_path / "x.png").exists()


def test_fit_percent_analytic():
    x = np.sin(np.linspace(0, 10, 1001))
    assert fit_percent(x, x) == pytest.approx(100.0)
    assert fit_percent(x, np.full_like(x, x.mean())) == pytest.approx(0.0)
    assert fit_percent(x, x + 0.1 * (x - x.mean())) == pytest.approx(90.0)


def _true_replay_inputs(f, valve, fric, starts):
    """The applied valve opening and the TRUE start states (y, ẏ, pa, pb, z) of a simulated
    log at ``starts``, for replay tests."""
    from frictionnet.control import apply_valve_deadzone

    ue = apply_valve_deadzone(np.clip(f["uc"].to_numpy(), -10, 10), valve=valve)
    x0 = np.column_stack([f[c].to_numpy()[starts] for c in
                          ("true_y", "true_v", "true_pa", "true_pb")] + [np.zeros(starts.size)])
    # the bristle state is not logged: start where friction equals the logged true friction
    x0[:, 4] = (f["true_friction"].to_numpy()[starts] - fric.sigma2_N_s_per_m * x0[:, 1]) \
        / fric.sigma0_N_per_m
    return ue, x0


def test_open_loop_replay_reproduces_the_true_rig():
    cyl, valve, fric = RIGS["A"]
    log = _log("A", 6.0)
    f = log.frame
    starts = np.array([1000, 3000], dtype=np.int64)
    ue, x0 = _true_replay_inputs(f, valve, fric, starts)
    out = replay_open_loop(cylinder=cyl, friction=fric, x0=x0, starts=starts, ue_V=ue,
                           n_steps=200, ts_s=1e-3)
    idx = (starts[:, None] + np.arange(200)).ravel()
    assert fit_percent(f["true_v"].to_numpy()[idx], out[:, :, 1].ravel()) > 95.0
    assert fit_percent(f["true_pa"].to_numpy()[idx], out[:, :, 2].ravel()) > 95.0


def test_identify_short_log_fast():
    """A 15 s log of rig A: the chamber parameters and the sliding friction come out."""
    cyl, valve, fric = RIGS["A"]
    res = identify(_log("A", 15.0), start=_start("A"))
    assert isinstance(res, IdentificationResult)
    assert res.value("bulk_modulus_Pa") == pytest.approx(cyl.bulk_modulus_Pa, rel=0.05)
    assert res.value("valve_gain") == pytest.approx(cyl.valve_gain, rel=0.05)
    assert abs(res.value("ce_V") - valve.ce_V) < 0.1
    assert abs(res.value("cd_V") - valve.cd_V) < 0.1
    assert res.value("coulomb_N") == pytest.approx(fric.coulomb_N, rel=0.1)
    assert res.value("sigma2_N_s_per_m") == pytest.approx(fric.sigma2_N_s_per_m, rel=0.1)
    assert res.cylinder.bulk_modulus_Pa == res.value("bulk_modulus_Pa")
    assert res.valve.cd_V == res.value("cd_V")
    assert "volume_m3" in res.assumed and "sigma0_N_per_m" in res.assumed
    assert "FL + friction offset" in res.estimates["load_force_N"]["note"]
    ol, cl = res.validation["open_loop"], res.validation["closed_loop"]
    assert ol["velocity_fit_percent"] > 80.0
    assert cl["tracking_error_fit_percent"] > 70.0
    assert cl["tracking_error_rms_ratio"] == pytest.approx(1.0, abs=0.15)
    d = res.to_dict()
    assert set(d) >= {"twin", "estimates", "assumed", "validation"}


def test_identify_fixed_groups_stay_as_given():
    cyl, valve, fric = RIGS["A"]
    start = CylinderParams(bulk_modulus_Pa=cyl.bulk_modulus_Pa)
    res = identify(_log("A", 12.0), start=RigConfig(cylinder=start), free="valve_gain,deadzone",
                   validate=False)
    assert set(res.estimates) == {"valve_gain", "ce_V", "cd_V"}
    assert res.cylinder.mass_kg == start.mass_kg
    assert res.cylinder.bulk_modulus_Pa == cyl.bulk_modulus_Pa
    assert res.value("valve_gain") == pytest.approx(cyl.valve_gain, rel=0.05)
    assert res.assumed["bulk_modulus_Pa"] == "given (not free)"


def test_identify_bad_input():
    log = _log("A", 3.0)
    with pytest.raises(ParameterError, match="free"):
        identify(log, free="mass,color")
    with pytest.raises(InputError, match="'uc'"):
        identify(log.frame.drop(columns=["uc", "u"]))
    with pytest.raises(InputError, match="'pa'"):
        identify(log.frame.drop(columns=["pa"]))
    bad = log.frame.copy()
    bad.loc[10, "y"] = np.nan
    with pytest.raises(InputError, match="row 10: column 'y'"):  # read_log's message
        identify(bad)
    with pytest.raises(InputError, match="1999 samples, too few"):
        identify(log.frame.iloc[:1999])
    with pytest.raises(InputError, match="force column"):
        identify(log.frame.drop(columns=["pa", "pb"]).assign(force=0.0))
    with pytest.raises(ParameterError, match="start"):
        identify(log, start=CylinderParams())
    with pytest.raises(ParameterError, match="settings"):
        identify(log, settings={"window_s": 1.0})
    with pytest.raises(ParameterError, match="mech_cutoff_hz"):  # above Nyquist at 1 kHz
        identify(log, settings=IdentifySettings(mech_cutoff_hz=600.0))


def _check(res, rig):
    cyl, valve, fric = RIGS[rig]
    visc = "sigma2_N_s_per_m" if isinstance(fric, LuGreFriction) else "viscous_N_s_per_m"
    truth = {"bulk_modulus_Pa": (cyl.bulk_modulus_Pa, 0.05), "valve_gain": (cyl.valve_gain, 0.05),
             "mass_kg": (cyl.mass_kg, 0.10), "coulomb_N": (fric.coulomb_N, 0.10),
             visc: (getattr(fric, visc), 0.10), "static_N": (fric.static_N, 0.20)}
    for name, (value, rel) in truth.items():
        est, std = res.value(name), res.std(name)
        assert est == pytest.approx(value, rel=rel), (rig, name)
        assert abs(est - value) <= 2.0 * std, (rig, name, est, std)
    for name in ("ce_V", "cd_V"):
        value = getattr(valve, name)
        assert abs(res.value(name) - value) < 0.1, (rig, name)
        lo, hi = res.estimates[name]["interval_2sigma"]
        assert lo <= value <= hi, (rig, name)
    assert abs(res.value("leakage_m3_per_s_Pa")) <= 2.0 * res.std("leakage_m3_per_s_Pa")


@pytest.mark.slow
@pytest.mark.parametrize("rig", sorted(RIGS))
def test_identify_40s_logs_of_three_rigs(rig):
    log = _log(rig, 40.0)
    t0 = time.process_time()
    res = identify(log, start=_start(rig), validate=False)
    assert time.process_time() - t0 < 60.0
    _check(res, rig)


def _tracking_rms(plant, believed, estimator=None) -> float:
    cyl, valve, fric = plant
    rig = RigConfig(cylinder=cyl, valve=valve, friction=fric, controller_cylinder=believed[0],
                    controller_valve=believed[1])
    return simulate(rig, paper_trajectory(), estimator=estimator, seed=3).tracking_error_rms_m()


@pytest.mark.slow
@pytest.mark.parametrize("rig", sorted(RIGS))
def test_twin_predicts_cc_tracking(rig):
    """CC tracking-error RMS on the twin within 10 % of the true rig (paper trajectory).

    The controller is designed on the twin (believes its parameters) and runs on both,
    with the same noise seed.
    """
    log = _log(rig, 40.0)
    res = identify(log, start=_start(rig), validate=False)
    believed = (res.cylinder, res.valve)
    twin = (res.cylinder, res.valve, res.friction)
    assert _tracking_rms(twin, believed) == pytest.approx(_tracking_rms(RIGS[rig], believed),
                                                          rel=0.10)


@pytest.mark.slow
@pytest.mark.parametrize("rig", [
    "A",
    "B",
    "C",
])
def test_twin_predicts_ccnn_tracking(rig, tmp_path):
    """CCNN tracking-error RMS on the twin within 20 % of the true rig: a 2-4-1 network
    trained (3000 full-batch iterations) on the log's own patterns, the same network and
    noise seed on both plants; the controller believes the twin. The patterns' cut-off is
    fixed at 30 Hz so that the test is about the twin, not the automatic cut-off choice
    (on rig C the default choice, 118 Hz, leaves a noisier target and a network whose
    tracking differs by 20.4 % between twin and rig: the twin's Stribeck velocity, 17 mm/s
    against 10 mm/s, is what one log determines least).
    """
    from pathlib import Path

    from frictionnet.data import LogData, make_patterns
    from frictionnet.network import LoggingConfig, StoppingConfig, TrainConfig, train_network

    log = _log(rig, 40.0)
    res = identify(log, start=_start(rig), validate=False)
    believed = (res.cylinder, res.valve)
    twin = (res.cylinder, res.valve, res.friction)
    pats = make_patterns(LogData(path=Path("log.csv"), frame=log.frame[["t", "y", "pa", "pb"]],
                                 sample_period_s=1e-3),
                         mass_kg=res.cylinder.mass_kg, area_m2=res.cylinder.area_m2,
                         params={"cutoff_hz": 30.0})
    config = TrainConfig(stopping=StoppingConfig(max_iterations=3000),
                         logging=LoggingConfig(progress_bar=False, log_figures=False), seed=0)
    net = train_network(pats.frame, config, out_dir=tmp_path / "run").estimator
    ccnn_true = _tracking_rms(RIGS[rig], believed, net)
    assert _tracking_rms(twin, believed, net) == pytest.approx(ccnn_true, rel=0.20)

@pytest.mark.slow
def test_bench_identify_file_runs_on_a_short_log():
    """frictionnet/bench/_identify.py (the bench package is assembled on another branch)."""
    import importlib.util
    from pathlib import Path

    import frictionnet

    path = Path(frictionnet.__file__).parent / "bench" / "_identify.py"
    spec = importlib.util.spec_from_file_location("_bench_identify", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = mod.bench_identify(duration_s=10.0)
    assert out["identify_samples"] == 10001
    assert 0 < out["identify_validate_s"] < out["identify_s"] < 60.0
    # compiled only when the disk cache is empty (tests/test_jit_cache.py checks that a
    # fresh process compiles nothing)
    n = out["identify_compiled_kernels"]
    assert n >= 0 and n == int(n)
    if out["identify_compiled_kernels"] == 0:
        assert 0 < out["identify_first_call_s"] < 5.0


def test_cli_identify_writes_a_twin_rig_file(tmp_path):
    from frictionnet.cli import main
    from frictionnet.rig import load_rig

    cyl, valve, fric = RIGS["A"]
    log = _log("A", 12.0)
    frame = log.frame[["t", "y", "pa", "pb", "uc", "yd"]].copy()
    frame["pa"] /= 1e5  # in bar, and the command under another name
    frame["pb"] /= 1e5
    frame = frame.rename(columns={"uc": "valve_V", "pa": "pA_bar"})
    csv = tmp_path / "mine.csv"
    frame.to_csv(csv, index=False)
    out, js = tmp_path / "twin.toml", tmp_path / "report.json"
    code = main(["identify", str(csv), "--out", str(out), "--json", str(js),
                 "--column", "uc=valve_V", "--column", "pa=pA_bar", "--unit", "pa=bar",
                 "--unit", "pb=bar"])
    assert code == 0
    twin = load_rig(out)
    assert twin.cylinder.valve_gain == pytest.approx(cyl.valve_gain, rel=0.05)
    assert abs(twin.valve.cd_V - valve.cd_V) < 0.1
    assert "cylinder.valve_gain" in twin.provenance.identified
    assert "cylinder.volume_m3" in twin.provenance.assumed
    import json

    report = json.loads(js.read_text())
    assert report["validation"]["closed_loop"]["tracking_error_fit_percent"] > 50.0
    png = js.with_suffix(".png")  # the validation figure beside --json
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # --plot needs the validation; refused before any output
    out3, png3 = tmp_path / "twin3.toml", tmp_path / "fig3.png"
    assert main(["identify", str(csv), "--out", str(out3), "--plot", str(png3),
                 "--no-validate", "--column", "uc=valve_V", "--column", "pa=pA_bar",
                 "--unit", "pa=bar", "--unit", "pb=bar"]) == 2
    assert not out3.exists() and not png3.exists()
    # --iv: the instrumental-variable step runs (kept or rejected, it is reported)
    out4, js4 = tmp_path / "twin4.toml", tmp_path / "report4.json"
    assert main(["identify", str(csv), "--out", str(out4), "--json", str(js4), "--iv",
                 "--no-validate", "--column", "uc=valve_V", "--column", "pa=pA_bar",
                 "--unit", "pa=bar", "--unit", "pb=bar"]) == 0
    assert "instrumental_variables" in json.loads(js4.read_text())["details"]
    assert "instrumental_variables" not in report["details"]
    # bad input: exit 2, no output
    out2 = tmp_path / "twin2.toml"
    assert main(["identify", str(csv), "--out", str(out2), "--free", "mass,colour"]) == 2
    assert main(["identify", str(csv), "--out", str(out2), "--refine-min-speed", "0",
                 "--column", "uc=valve_V", "--column", "pa=pA_bar", "--unit", "pa=bar",
                 "--unit", "pb=bar"]) == 2
    assert main(["identify", str(csv), "--out", str(out2), "--column", "uc=nope"]) == 2
    assert main(["identify", str(csv), "--out", str(out2), "--unit", "uc=kV",
                 "--column", "uc=valve_V", "--column", "pa=pA_bar"]) == 2
    assert not out2.exists()


def test_cli_identify_reads_the_log_once(tmp_path, monkeypatch):
    """One read of the file per command (`frictionnet.data.read_log`, mapping and units
    applied there): the reference yd is read in the position's unit."""
    import json
    import os

    import pandas as pd

    import frictionnet.data
    import frictionnet.identification._signals as signals
    from frictionnet.cli import main

    log = _log("A", 8.0)
    frame = log.frame[["t", "y", "yd", "pa", "pb", "uc"]].copy()
    frame[["y", "yd"]] *= 1e3  # mm
    csv = tmp_path / "mm.csv"
    frame.to_csv(csv, index=False)
    calls = {"read_log": 0, "read_csv": 0}

    def counted(name, real):
        def wrapper(*args, **kwargs):  # reads of the file itself (not of a header peeked)
            if name != "read_csv" or isinstance(args[0], str | os.PathLike):
                calls[name] += 1
            return real(*args, **kwargs)
        return wrapper

    monkeypatch.setattr(frictionnet.data, "read_log",
                        counted("read_log", frictionnet.data.read_log))
    monkeypatch.setattr(signals, "read_log", counted("read_log", signals.read_log))
    monkeypatch.setattr(pd, "read_csv", counted("read_csv", pd.read_csv))
    out, js = tmp_path / "twin.toml", tmp_path / "twin.json"
    assert main(["identify", str(csv), "--out", str(out), "--json", str(js), "--unit", "y=mm",
                 "--no-refine"]) == 0
    assert calls["read_log"] == 1 and calls["read_csv"] <= 1
    cl = json.loads(js.read_text())["validation"]["closed_loop"]
    e = (log.frame["y"] - log.frame["yd"]).to_numpy()
    assert cl["tracking_error_rms_log_m"] == pytest.approx(float(np.sqrt(np.mean(e ** 2))),
                                                           rel=1e-9)


def test_identify_with_a_computation_delay():
    """A rig with one sample of computation delay: the chamber fit and the replays apply the
    logged command one sample late (as the rig did); forcing no delay gives a poor twin,
    and warnings naming the delay."""
    cyl, valve, fric = RIGS["A"]
    log = _log("A", 12.0, delay_samples=1)
    assert log.metadata["rig"]["delay_samples"] == 1
    res = identify(log, start=_start("A"))  # found from the log; LOG.json agrees
    d = res.details["delay"]
    assert d["method"] == "auto" and d["chosen"] == 1
    assert d["declared"] == {"LOG.json": 1, "the start rig": 0}
    # the start rig (delay 0) is contradicted by the log, and says so
    assert any("the start rig declares (0 samples)" in w for w in d["warnings"])
    assert res.details["settings"]["delay_samples"] == 1
    assert res.validation["closed_loop"]["delay_samples"] == 1
    assert res.to_rig().delay_samples == 1  # the twin keeps the delay it was identified with
    assert res.value("valve_gain") == pytest.approx(cyl.valve_gain, rel=0.05)
    assert abs(res.value("cd_V") - valve.cd_V) < 0.1
    assert res.validation["closed_loop"]["tracking_error_rms_ratio"] == pytest.approx(
        1.0, abs=0.15)
    assert res.validation["closed_loop"]["tracking_error_fit_percent"] > 50.0
    assert "closed-loop" not in res.validation.get("warning", "")
    # the command paired one sample early with the pressure derivatives: the twin does not
    # reproduce the log, and identify says so (naming the delay)
    wrong = identify(log, start=_start("A"), delay_samples=0)
    assert wrong.details["delay"]["method"] == "forced"
    assert wrong.details["delay"]["chosen"] == 0 and wrong.to_rig().delay_samples == 0
    assert any("0 samples is forced" in w and "better at 1 sample" in w
               for w in wrong.details["delay"]["warnings"])
    assert wrong.validation["closed_loop"]["tracking_error_fit_percent"] < 50.0
    assert "closed-loop tracking-error fit" in wrong.validation["warning"]
    assert "computation delay" in wrong.validation["warning"]
    with pytest.raises(ParameterError, match="delay_samples"):
        identify(log, delay_samples=-1)
    with pytest.raises(ParameterError, match="delay_samples"):
        identify(log, delay_samples="1")


def test_instrumental_variables_step():
    """IDIM-IV: with the regressors' own signal as instrument (Z = X) the IV solution is
    the least-squares one; identify records its simulate → re-solve iterations and the twin
    carries the last one."""
    from frictionnet.identification._mechanics import fit_dynamic
    from frictionnet.identification._signals import read_signals

    cyl, valve, fric = RIGS["A"]
    log = _log("A", 8.0)
    sig = read_signals(log)  # no delay (the rig's)
    keep = np.ones(sig.t.size, bool)
    kw = {"free_mass": True, "free_friction": True, "n_blocks": 10, "cutoff_hz": 20.0,
          "state_cutoff_hz": 200.0,
          "levels": np.array([fric.coulomb_N, fric.static_N, fric.stribeck_velocity_m_per_s])}
    ls = fit_dynamic(sig, keep, cyl, fric, **kw)["values"]
    iv = fit_dynamic(sig, keep, cyl, fric, instrument_y=sig.y, **kw)["values"]
    for name in ("mass_kg", "sigma2_N_s_per_m", "load_force_N"):
        assert iv[name] == pytest.approx(ls[name], rel=1e-6, abs=1e-6)
    # 8 s: the instruments are too weak, the IV solution lands > 3σ away and is rejected
    # (refine=False: the simulation-error refinement would replace the IV mass)
    iv_on = IdentifySettings(instrumental_variables=True, refine=False)
    short = identify(log, start=_start("A"), validate=False, settings=iv_on)
    assert "rejected" in short.details["instrumental_variables"]
    off = identify(log, start=_start("A"), validate=False,
                   settings=IdentifySettings(refine=False))  # least squares
    assert "instrumental_variables" not in off.details
    assert short.value("mass_kg") == off.value("mass_kg")
    res = identify(_log("A", 15.0), start=_start("A"), validate=False,
                   settings=iv_on.replace(iv_iterations=2))
    hist = res.details["instrumental_variables"]["iterations"]
    assert len(hist) == 2 and "rejected" not in res.details["instrumental_variables"]
    assert res.cylinder.mass_kg == pytest.approx(hist[-1]["mass_kg"])
    assert res.friction.sigma2_N_s_per_m == pytest.approx(hist[-1]["sigma2_N_s_per_m"])
    assert "IDIM-IV" in res.estimates["mass_kg"]["source"]
    # the second iteration's instruments come from the twin with the first IV mass
    assert hist[1]["mass_kg"] != hist[0]["mass_kg"]
    with pytest.raises(ParameterError, match="IdentifySettings.iv_iterations"):
        iv_on.replace(iv_iterations=-1)


def _refine_from_wrong_start(noise: bool, **options):
    """`refine_by_simulation_error` on a 12 s log of rig A (true friction and valve), started
    from mass +10 % and bulk modulus −10 %."""
    import dataclasses

    from frictionnet.control import apply_valve_deadzone
    from frictionnet.identification._refine import refine_by_simulation_error
    from frictionnet.identification._signals import lowpass as _lowpass

    cyl, valve, fric = RIGS["A"]
    sensors = SensorParams() if noise else SensorParams(position_noise_m=0.0,
                                                        pressure_noise_Pa=0.0)
    f = _log("A", 12.0, sensors=sensors).frame
    y = f["y"].to_numpy()
    start = dataclasses.replace(cyl, mass_kg=1.1 * cyl.mass_kg,
                                bulk_modulus_Pa=0.9 * cyl.bulk_modulus_Pa)
    out = refine_by_simulation_error(
        y_m=y, pa_Pa=f["pa"].to_numpy(), pb_Pa=f["pb"].to_numpy(),
        velocity_m_per_s=np.gradient(_lowpass(y, 50.0, 1e-3), 1e-3),
        ue_V=apply_valve_deadzone(np.clip(f["uc"].to_numpy(), -10, 10), valve=valve),
        ts_s=1e-3, keep=np.ones(y.size, bool), cylinder=start, friction=fric, **options)
    return cyl, out


def test_refinement_is_exact_on_a_noise_free_log():
    """The replay is the simulator's own plant: with the other parameters true, the output
    error returns the true mass and bulk modulus from 10 % off, to rounding."""
    cyl, out = _refine_from_wrong_start(noise=False)
    assert "rejected" not in out
    assert out["values"]["mass_kg"] == pytest.approx(cyl.mass_kg, rel=1e-4)
    assert out["values"]["bulk_modulus_Pa"] == pytest.approx(cyl.bulk_modulus_Pa, rel=1e-4)
    assert out["windows"] >= 30
    # a cap on the windows (long logs) keeps them evenly spread, and the answer
    cyl, few = _refine_from_wrong_start(noise=False, max_windows=20)
    assert few["windows"] == 20
    assert few["values"]["mass_kg"] == pytest.approx(cyl.mass_kg, rel=1e-4)


def test_refinement_with_noise_lands_inside_its_sigma():
    cyl, out = _refine_from_wrong_start(noise=True)
    for name in ("mass_kg", "bulk_modulus_Pa"):
        est, std = out["values"][name], out["std"][name]
        assert est == pytest.approx(getattr(cyl, name), rel=0.01), name
        assert abs(est - getattr(cyl, name)) <= 3.0 * std, (name, est, std)
        assert std < 0.01 * getattr(cyl, name)
    assert out["cost_end"] < out["cost_start"]
    # the channel weights came out as the log's noise levels
    assert out["residual_rms"]["pa_Pa"] == pytest.approx(2e4, rel=0.1)
    assert out["residual_rms"]["y_m"] == pytest.approx(5e-6, rel=0.2)


def test_identify_refines_mass_unless_told_not_to():
    cyl = RIGS["A"][0]
    log = _log("A", 12.0)
    ref = identify(log, start=_start("A"), validate=False)
    raw = identify(log, start=_start("A"), validate=False, settings=IdentifySettings(refine=False))
    se = ref.details["simulation_error"]
    assert "rejected" not in se and se["windows"] >= 20
    assert "simulation_error" not in raw.details
    ee = ref.estimates["mass_kg"]["equation_error"]
    assert ee["value"] == pytest.approx(raw.value("mass_kg"))
    assert abs(ref.value("mass_kg") - cyl.mass_kg) < abs(raw.value("mass_kg") - cyl.mass_kg)
    assert ref.cylinder.mass_kg == ref.value("mass_kg")
    assert "simulation error" in ref.estimates["mass_kg"]["source"]
    with pytest.raises(ParameterError, match="IdentifySettings.refine_window_s"):
        IdentifySettings(refine_window_s=0.0)


def test_replay_and_refinement_follow_spool_dynamics():
    """A rig whose valve spool lags (second order, 1500 rad/s, ζ 0.7): the open-loop replay
    with the valve reproduces it, without it does not; the chamber fit given the valve finds
    β, Ks and the edges."""
    import dataclasses

    cyl, valve, fric = RIGS["A"]
    valve = dataclasses.replace(valve, spool_order=2, spool_bandwidth_rad_per_s=1500.0,
                                spool_damping=0.7)
    log = _log("A", 12.0, valve=valve)
    f = log.frame
    starts = np.array([2000, 5000, 8000], dtype=np.int64)
    ue, x0 = _true_replay_inputs(f, valve, fric, starts)
    idx = (starts[:, None] + np.arange(100)).ravel()
    fits = {}
    for label, v in (("with", valve), ("without", None)):
        out = replay_open_loop(cylinder=cyl, friction=fric, x0=x0, starts=starts, ue_V=ue,
                               n_steps=100, ts_s=1e-3, valve=v)
        fits[label] = fit_percent((f["true_pa"] - f["true_pb"]).to_numpy()[idx],
                                  (out[:, :, 2] - out[:, :, 3]).ravel())
    assert fits["with"] > 95.0
    assert fits["without"] < fits["with"] - 10.0
    # identify given the spool: the chamber flows see its mean opening (ignoring the spool,
    # β comes out 33 % high on this log), the replay its path
    res = identify(log, start=_start("A", valve=valve), validate=False,
                   free="bulk_modulus,valve_gain,leakage,deadzone")
    assert res.value("valve_gain") == pytest.approx(cyl.valve_gain, rel=0.05)
    assert res.value("bulk_modulus_Pa") == pytest.approx(cyl.bulk_modulus_Pa, rel=0.05)
    assert abs(res.value("ce_V") - valve.ce_V) < 0.1
    assert abs(res.value("cd_V") - valve.cd_V) < 0.1
    assert "rejected" not in res.details["simulation_error"]


def test_poor_validation_is_reported():
    from frictionnet.identification._validate import poor_validation as _poor_validation

    good = {"open_loop": {"velocity_fit_percent": 99.0, "load_pressure_fit_percent": 95.0},
            "closed_loop": {"tracking_error_fit_percent": 97.0,
                            "tracking_error_rms_ratio": 1.01}}
    assert _poor_validation(good) == []
    bad = {"open_loop": {"velocity_fit_percent": 42.0, "load_pressure_fit_percent": 95.0},
           "closed_loop": {"tracking_error_fit_percent": 97.0,
                           "tracking_error_rms_ratio": 1.6}}
    assert _poor_validation(bad) == ["open-loop velocity fit 42.0 % (< 80 %)",
                                     "tracking-error RMS twin/log 1.60"]
    assert _poor_validation({}) == []
