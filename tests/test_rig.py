"""Simulated rig (docs/SPEC.md §2): hydraulics, friction, sensors, runner, logs, validation."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
import pytest
from scipy import signal
from scipy.integrate import solve_ivp

from frictionnet.control import CascadeController, CascadeGains, OracleEstimator
from frictionnet.errors import InputError, ParameterError
from frictionnet.estimators import NetSpec, scalar_forward
from frictionnet.params import CylinderParams
from frictionnet.rig import (
    LOG_COLUMNS,
    LuGreFriction,
    RigConfig,
    SensorParams,
    StribeckFriction,
    paper_rig,
    read_log_file,
    simulate,
)
from frictionnet.rig._plant import _rhs, plant_params
from frictionnet.trajectory import excitation_trajectory, paper_trajectory

CYL = CylinderParams()
PAPER = paper_trajectory()
RIG = paper_rig()
LUGRE = LuGreFriction()


# ------------------------------------------------------------------ a user-written friction
@numba.njit(cache=True)
def _no_friction_rhs(v, z, f_applied, p):
    return 0.0, 0.0


@dataclass(frozen=True)
class NoFriction:
    """Plug-in friction model (the documented interface): no friction at all."""

    name = "none"
    rhs = staticmethod(_no_friction_rhs)

    def params_array(self) -> np.ndarray:
        return np.zeros(1)

    def to_dict(self) -> dict:
        return {"model": self.name}


class Pulse:
    """Open-loop "controller": uc = 3 V during the first period, then 0 V (valve shut)."""

    def reset(self) -> None:
        pass

    def step(self, t_s, y_m, v_m_per_s, p_delta_Pa):
        return 3.0 if t_s == 0.0 else 0.0


class TinyNet:
    """NetworkEstimator-like object: spec + flat_weights, estimate = network_forward."""

    def __init__(self) -> None:
        rng = np.random.default_rng(3)
        w = list(rng.normal(0.0, 1.0, 17))
        self.spec = NetSpec()
        self.flat_weights = tuple(w + [0.0, 0.0, 7657.6, 0.7, 0.0, 400.0])
        self.estimate = scalar_forward(self.spec, self.flat_weights)

    def estimate_array(self, force_N, velocity_m_per_s):
        return np.array([self.estimate(f, v) for f, v in zip(force_N, velocity_m_per_s,
                                                                 strict=True)])


def _rhs_np(state, ue, cyl=CYL, hydraulics="two-chamber", friction=LUGRE):
    pp = plant_params(cyl, hydraulics)
    return np.array(_rhs(*state, ue, pp, friction.rhs, friction.params_array()))


# ------------------------------------------------------------------ hydraulics
def test_stiffness_at_mid_stroke_is_4_beta_over_v():
    # valve shut, piston moving at 1 m/s from mid-stroke: ṗΔ = −A·f(0)
    d = _rhs_np((0.0, 1.0, 5e6, 5e6, 0.0), 0.0)
    f0 = -(d[2] - d[3]) / CYL.area_m2
    assert f0 == pytest.approx(4 * CYL.bulk_modulus_Pa / CYL.volume_m3, rel=1e-12)
    assert f0 == pytest.approx(3.77e12, rel=2e-3)


def test_hydraulic_natural_frequency_from_open_loop_oscillation():
    # a 1-period valve pulse, then a shut valve and no friction: an undamped oil spring
    log = simulate(RIG.replace(friction=NoFriction()).with_gains(ts_s=2e-4), PAPER,
                   controller=Pulse(), duration_s=0.4)
    t = log.frame["t"].to_numpy()[5:]
    v = log.frame["true_v"].to_numpy()[5:]
    i = np.nonzero(np.sign(v[:-1]) != np.sign(v[1:]))[0]
    tc = t[i] - v[i] * (t[i + 1] - t[i]) / (v[i + 1] - v[i])  # interpolated zero crossings
    omega = math.pi * (len(tc) - 1) / (tc[-1] - tc[0])
    expected = math.sqrt(CYL.area_m2**2 * 4 * CYL.bulk_modulus_Pa / CYL.volume_m3 / CYL.mass_kg)
    assert len(tc) > 30
    assert omega == pytest.approx(expected, rel=0.02)
    assert omega == pytest.approx(327.0, rel=0.02)
    assert CYL.natural_frequency_rad_per_s == pytest.approx(omega, rel=0.02)


@pytest.mark.parametrize("ue", [-7.0, -0.3, 0.0, 0.4, 9.1])
@pytest.mark.parametrize("state", [(0.0, 0.0, 5e6, 5e6), (0.2, 0.5, 7.3e6, 2.7e6),
                                   (-0.25, -0.4, 1.5e6, 8.5e6), (0.1, 0.05, 9.5e6, 0.5e6)])
def test_two_chamber_model_reduces_to_paper_load_pressure_model(ue, state):
    cyl = CylinderParams(leakage_m3_per_s_Pa=1e-12)
    x = (*state, 1e-4)
    two = _rhs_np(x, ue, cyl, "two-chamber")
    paper = _rhs_np(x, ue, cyl, "load-pressure")
    assert two[2] - two[3] == pytest.approx(paper[2] - paper[3], rel=1e-9, abs=1e-3)
    np.testing.assert_allclose(two[[0, 1, 4, 5]], paper[[0, 1, 4, 5]], rtol=1e-12)
    # and the paper's formula itself: ṗΔ = f(y)·(−A·ẏ + Ks·√(ps − sign(u)·pΔ)·u − Cl·pΔ)
    y, v, pa, pb = state
    pd = pa - pb
    g = math.sqrt(cyl.supply_pressure_Pa - math.copysign(1.0, ue) * pd)
    expect = cyl.stiffness_factor(y) * (-cyl.area_m2 * v + cyl.valve_gain * g * ue
                                        - cyl.leakage_m3_per_s_Pa * pd)
    assert paper[2] - paper[3] == pytest.approx(expect, rel=1e-9, abs=1e-3)


# ------------------------------------------------------------------ LuGre
def _mass_on_friction(friction, force_N, t_end, ramp_s=0.5, y0=(0.0, 0.0, 0.0)):
    """M·v̇ = F(t) − FA(v, z) with the model's own rhs, integrated by a stiff solver; F ramps
    up to ``force_N`` in ``ramp_s`` (a quasi-static load: a force *step* between Fc and Fs
    makes LuGre overshoot into the Stribeck dip and slide — dynamic breakaway)."""
    p = friction.params_array()
    rhs = friction.rhs

    def f(t, s):
        force = force_N * min(t / ramp_s, 1.0)
        fa, dz = rhs(s[1], s[2], force, p)
        return [s[1], (force - fa) / CYL.mass_kg, dz]

    return solve_ivp(f, (0.0, t_end), y0, method="Radau", rtol=1e-9, atol=1e-12)


def test_lugre_below_breakaway_only_presliding():
    force = 0.8 * LUGRE.static_N
    sol = _mass_on_friction(LUGRE, force, 1.5)
    y, v, z = sol.y
    elastic = force / LUGRE.sigma0_N_per_m  # 0.28 mm
    assert abs(v[-1]) < 1e-7  # at rest
    assert z[-1] == pytest.approx(elastic, rel=1e-4)  # bristles carry the force
    # quasi-static presliding: dz/dy = 1 − σ0·z/Fs, so y = −(Fs/σ0)·ln(1 − F/Fs) (0.56 mm)
    zs = LUGRE.static_N / LUGRE.sigma0_N_per_m
    assert y[-1] == pytest.approx(-zs * math.log(1 - force / LUGRE.static_N), rel=0.05)
    held = sol.t > 0.6  # force constant from 0.5 s: no creep, no sliding
    assert np.ptp(y[held]) < 1e-6


def test_lugre_above_breakaway_slides():
    sol = _mass_on_friction(LUGRE, 1.2 * LUGRE.static_N, 1.0)
    assert sol.y[0][-1] > 0.05  # far beyond the 0.4 mm of elastic presliding


@pytest.mark.parametrize("v", [-0.66, -0.01, 0.002, 0.01, 0.05, 0.3, 0.66])
def test_lugre_steady_sliding_friction(v):
    fc, fs, vs, s2 = 250.0, 350.0, 0.01, 1000.0
    expected = math.copysign(fc + (fs - fc) * math.exp(-(v / vs) ** 2), v) + s2 * v
    assert LUGRE.steady_state(v) == pytest.approx(expected, rel=1e-12)
    # integrate the bristle state at constant velocity from z = 0 until it settles
    p = LUGRE.params_array()
    settle = 30 * (fc + fs) / (LUGRE.sigma0_N_per_m * abs(v))  # 30 bristle time constants
    sol = solve_ivp(lambda t, z: [LUGRE.rhs(v, z[0], 0.0, p)[1]], (0, settle), [0.0],
                    method="Radau", rtol=1e-10, atol=1e-14)
    fa, dz = LUGRE.rhs(v, sol.y[0][-1], 0.0, p)
    assert fa == pytest.approx(expected, rel=1e-6)
    assert abs(dz) < 1e-9


# ------------------------------------------------------------------ static Stribeck
def _euler_mass(friction, force_N, v0, t_end, dt=1e-5):
    p = friction.params_array()
    y, v = 0.0, v0
    vs = []
    for _ in range(int(round(t_end / dt))):
        fa, _dz = friction.rhs(v, 0.0, force_N, p)
        v += dt * (force_N - fa) / CYL.mass_kg
        y += dt * v
        vs.append(v)
    return y, np.array(vs)


def test_stribeck_sticks_below_breakaway_and_slides_above():
    fr = StribeckFriction()
    y, _ = _euler_mass(fr, 0.8 * fr.static_N, 0.0, 0.1)
    assert y == 0.0  # the stick rule balances the applied force exactly
    y, _ = _euler_mass(fr, 1.1 * fr.static_N, 0.0, 0.1)
    assert y > 1e-3
    # a slow piston in the stick band stops with time constant M/d_stick
    _, v = _euler_mass(fr, 0.0, 5e-4, 3e-3)
    tau = CYL.mass_kg / fr.stick_damping_N_s_per_m
    k = int(round(tau / 1e-5)) - 1
    assert v[k] == pytest.approx(5e-4 * math.exp(-1.0), rel=0.01)


def test_stribeck_steady_state():
    fr = StribeckFriction()
    for v in (0.005, 0.01, 0.3, -0.66):
        fa, _ = fr.rhs(v, 0.0, 1e4, fr.params_array())
        gs = 250.0 + 100.0 * math.exp(-(v / 0.01) ** 2)
        assert fa == pytest.approx(gs * math.tanh(v / 1e-3) + 1000.0 * v, rel=1e-12)
        assert fr.steady_state(v) == pytest.approx(fa, rel=1e-12)


# ------------------------------------------------------------------ sensors
def test_sensor_noise_quantisation_and_filter():
    sens = SensorParams(position_quantum_m=1e-6)
    log = simulate(RIG.replace(sensors=sens), PAPER, seed=5)
    f = log.frame
    assert np.std(f["pa"] - f["true_pa"]) == pytest.approx(2e4, rel=0.05)
    assert np.std(f["pb"] - f["true_pb"]) == pytest.approx(2e4, rel=0.05)
    ry = (f["y"] / 1e-6).to_numpy()
    np.testing.assert_allclose(ry, np.round(ry), atol=1e-6)  # on the 1 µm grid
    # same seed → same noise; another seed → other noise
    again = simulate(RIG.replace(sensors=sens), PAPER, seed=5).frame
    assert again.equals(f)
    other = simulate(RIG.replace(sensors=sens), PAPER, seed=6).frame
    assert not np.allclose(other["pa"] - other["true_pa"], f["pa"] - f["true_pa"])
    # exact ZOH discretisation of 80/(s + 80) at 1 ms
    num, den, _ = signal.cont2discrete(([80.0], [1.0, 80.0]), 1e-3, method="zoh")
    cfg = SensorParams()._config(1e-3)
    assert cfg[5] == pytest.approx(-den[1], rel=1e-12)
    assert 1 - cfg[5] == pytest.approx(num[0][1], rel=1e-12)


def test_position_noise_level():
    log = simulate(RIG, PAPER, seed=2, duration_s=2.0)
    err = log.frame["y"] - log.frame["true_y"]
    assert np.std(err) == pytest.approx(5e-6, rel=0.05)


# ------------------------------------------------------------------ closed loop
def test_cc_tracking_error_matches_slotine_li_prediction():
    # with an ideal pressure loop, CC's error obeys M(ë + λė) + KD(ė + λe) = −FA; FA in steady
    # sliding is LuGre's gs(v)·sign(v) + σ2·v along the desired velocity
    log = simulate(RIG, PAPER)
    t = log.frame["t"].to_numpy()
    _yd, vd, _ad = PAPER.sample(t)
    g = CascadeGains()
    model = signal.lti([-1.0], [CYL.mass_kg, CYL.mass_kg * g.lambda_per_s + g.kd_N_s_per_m,
                                g.kd_N_s_per_m * g.lambda_per_s])
    _, e, _ = signal.lsim(model, LUGRE.steady_state(vd), t)
    predicted = float(np.sqrt(np.mean(e**2)))  # 1.54 mm
    assert log.tracking_error_rms_m() == pytest.approx(predicted, rel=0.03)
    oracle = simulate(RIG, PAPER, estimator=OracleEstimator())
    assert oracle.tracking_error_rms_m() < 0.1 * log.tracking_error_rms_m()
    assert log.frame["fault"].sum() == 0


def test_log_rows_pair_truth_and_reference_at_the_same_instant():
    # A one-sample skew between true_y and yd (e.g. logging the state after the period's
    # integration, or a controller that aims at yd(t + ts)) adds ẏd·ts to the error: RMS
    # 0.27 mm on the paper run, 5x the oracle's own residual. Guard the alignment.
    f = simulate(RIG, PAPER, estimator=OracleEstimator()).frame
    t = f["t"].to_numpy()
    yd, vd, _ = PAPER.sample(t)
    np.testing.assert_array_equal(f["yd"].to_numpy(), yd)
    err = f["true_y"].to_numpy() - yd
    skew = float(np.sqrt(np.mean((vd * 1e-3) ** 2)))  # 0.271 mm
    rms = float(np.sqrt(np.mean(err**2)))
    assert rms < 0.3 * skew
    # shifting the log by one row in either direction makes it much worse
    for shifted in (f["true_y"].to_numpy()[1:] - yd[:-1], f["true_y"].to_numpy()[:-1] - yd[1:]):
        assert float(np.sqrt(np.mean(shifted**2))) > 3.0 * rms


def test_halving_the_substep_changes_rms_by_less_than_1_percent():
    rms = [simulate(RIG, PAPER, substeps=n).tracking_error_rms_m() for n in (5, 10, 20)]
    assert rms[1] == pytest.approx(rms[2], rel=0.01)
    assert rms[0] == pytest.approx(rms[1], rel=0.01)
    assert simulate(RIG, PAPER).metadata["rig"]["substeps"] == 10


def test_default_substeps_keep_dt_at_most_0_1_ms():
    log = simulate(RIG.replace(gains=CascadeGains.second_experiment()), PAPER, duration_s=0.1)
    assert log.metadata["rig"]["substeps"] == 5
    assert log.metadata["rig"]["substep_s"] == pytest.approx(1e-4)
    log = simulate(RIG.with_gains(ts_s=3e-4), PAPER, controller=Pulse(), duration_s=0.01)
    assert log.metadata["rig"]["substeps"] == 3


@pytest.mark.parametrize("estimator", [None, "net", "oracle"])
def test_fast_path_equals_generic_python_loop(estimator):
    est = {None: None, "net": TinyNet(), "oracle": OracleEstimator()}[estimator]
    fast = simulate(RIG, PAPER, estimator=est, seed=4, fast=True)
    slow = simulate(RIG, PAPER, estimator=est, seed=4, fast=False)
    assert fast.metadata["rig"]["runner"] == "compiled"
    assert slow.metadata["rig"]["runner"] == "python"
    a = fast.frame.to_numpy(dtype=float)
    b = slow.frame.to_numpy(dtype=float)
    assert np.array_equal(a, b)  # bit-identical: the kernel compiles the same law
    if estimator is not None:  # the feed-forward did something
        assert fast.tracking_error_rms_m() != pytest.approx(
            simulate(RIG, PAPER, seed=4).tracking_error_rms_m(), rel=1e-3)


def test_fast_path_with_real_network_estimator():
    from frictionnet.estimators import NetworkEstimator

    net = NetworkEstimator.table1()
    fast = simulate(RIG, PAPER, estimator=net, duration_s=3.0, fast=True)
    slow = simulate(RIG, PAPER, estimator=net, duration_s=3.0, fast=False)
    assert fast.metadata["rig"]["runner"] == "compiled"
    assert np.array_equal(fast.frame.to_numpy(dtype=float), slow.frame.to_numpy(dtype=float))


def test_load_pressure_hydraulics_gives_same_closed_loop():
    two = simulate(RIG, PAPER).tracking_error_rms_m()
    paper = simulate(RIG, PAPER, hydraulics="load-pressure").tracking_error_rms_m()
    assert paper == pytest.approx(two, rel=0.02)


# ------------------------------------------------------------------ excitation trajectory
def test_excitation_covers_paper_range_and_sticks_during_rests():
    t = np.arange(0.0, 40.0, 1e-3)
    _, v_paper, _ = PAPER.sample(np.arange(0.0, 8.0, 1e-3))
    for seed in range(6):
        traj = excitation_trajectory(seed=seed)
        assert traj == excitation_trajectory(seed=seed)
        yd, vd, _ = traj.sample(t)
        assert np.max(np.abs(vd)) >= np.max(np.abs(v_paper))  # ≥ 0.656 m/s
        assert np.max(np.abs(yd)) < 0.9 * CYL.singular_position_m
        k = np.array(traj.y_knots_m)
        rests = np.sum((k[1:] == k[:-1]) & (np.diff(traj.t_knots_s) >= 0.25))
        assert rests >= 8
    assert excitation_trajectory(seed=0) != excitation_trajectory(seed=1)
    # closed loop on the rig: the friction range of the paper run is covered, and during the
    # second half of each rest the seal holds (|FA| < Fs); without sensor noise the piston
    # is stuck still (with noise the loop dithers it by a few mm/s, within presliding)
    traj = excitation_trajectory(seed=0)
    quiet = SensorParams(position_noise_m=0.0, pressure_noise_Pa=0.0)
    pap = simulate(RIG, PAPER).frame
    tk, yk = np.array(traj.t_knots_s), np.array(traj.y_knots_m)
    for sensors in (SensorParams(), quiet):
        ex = simulate(RIG.replace(sensors=sensors), traj).frame
        assert ex["true_friction"].abs().max() >= 0.98 * pap["true_friction"].abs().max()
        for i in np.nonzero(yk[1:] == yk[:-1])[0]:
            sel = ((ex["t"] > 0.5 * (tk[i] + tk[i + 1])) & (ex["t"] < tk[i + 1])).to_numpy()
            assert ex.loc[sel, "true_friction"].abs().max() < LUGRE.static_N
            if sensors is quiet:
                assert np.ptp(ex.loc[sel, "true_y"]) < 1e-7
                assert ex.loc[sel, "true_v"].abs().max() < 1e-5


# ------------------------------------------------------------------ logs
def test_log_written_and_read_back_equal(tmp_path):
    log = simulate(RIG, PAPER, estimator=OracleEstimator(), duration_s=1.0, seed=9)
    path = log.write(tmp_path / "run.csv")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv", "run.json"]
    back = read_log_file(path)
    assert list(back.frame.columns) == list(LOG_COLUMNS)
    assert back.frame.equals(log.frame)
    assert back.metadata == log.metadata
    m = back.metadata
    assert m["format"] == "frictionnet-log" and m["format_version"] == 1
    assert m["n_samples"] == 1001 and m["sample_period_s"] == 1e-3 and m["seed"] == 9
    assert m["friction"]["model"] == "lugre" and m["friction"]["static_N"] == 350.0
    assert m["controller"]["variant"] == "oracle"
    for key in ("rig", "valve", "sensors", "trajectory", "software_version", "columns"):
        assert key in m


def test_read_log_file_errors_name_file_and_column(tmp_path):
    log = simulate(RIG, PAPER, duration_s=0.05)
    path = log.write(tmp_path / "run.csv")
    text = path.read_text().splitlines()
    text[0] = text[0].replace("true_friction", "friction")
    (tmp_path / "bad.csv").write_text("\n".join(text) + "\n")
    (tmp_path / "bad.json").write_text((tmp_path / "run.json").read_text())
    with pytest.raises(InputError, match=r"bad\.csv.*'true_friction'"):
        read_log_file(tmp_path / "bad.csv")
    with pytest.raises(InputError, match=r"nothere\.json"):
        read_log_file(tmp_path / "nothere.csv")


# ------------------------------------------------------------------ validation
@pytest.mark.parametrize("field,value", [("mass_kg", 0.0), ("mass_kg", -1.0),
                                         ("bulk_modulus_Pa", 0.0), ("bulk_modulus_Pa", -9e8),
                                         ("mass_kg", float("nan"))])
def test_bad_cylinder_parameters_are_named(field, value):
    with pytest.raises(ParameterError, match=field):
        CylinderParams(**{field: value})


@pytest.mark.parametrize("kwargs,name", [
    ({"y0_m": 0.6}, "y0_m"),
    ({"y0_m": -0.57}, "y0_m"),
    ({"y0_m": float("nan")}, "y0_m"),
    ({"substeps": 0}, "substeps"),
    ({"seed": -1}, "seed"),
    ({"hydraulics": "one-chamber"}, "hydraulics"),
    ({"duration_s": -1.0}, "duration_s"),
    ({"estimator": OracleEstimator()}, "estimator"),  # an estimator needs the default controller
])
def test_bad_simulation_settings_are_named(kwargs, name):
    with pytest.raises(ParameterError, match=name):
        simulate(RIG, PAPER, controller=Pulse(), **kwargs)


@pytest.mark.parametrize("ts", [0.0, float("nan")])
def test_bad_sample_period_is_named(ts):
    with pytest.raises(ParameterError, match="ts_s"):
        RIG.with_gains(ts_s=ts)


def test_simulate_takes_one_rig_object():
    with pytest.raises(ParameterError, match="rig"):
        simulate(CascadeController(PAPER), PAPER)  # the old first argument
    with pytest.raises(ParameterError, match="friction"):
        RigConfig(friction=object())
    # the default controller is the rig's: same log as building it by hand
    by_hand = simulate(RIG, PAPER, controller=RIG.controller(PAPER), duration_s=0.5)
    assert by_hand.frame.equals(simulate(RIG, PAPER, duration_s=0.5).frame)
    # a friction model of your own simulates, but a rig file cannot hold it
    own = RIG.replace(friction=NoFriction())
    log = simulate(own, PAPER, duration_s=0.1)
    assert log.metadata["friction"] == {"model": "none"} and "rig_config" not in log.metadata
    with pytest.raises(ParameterError, match="LuGre or Stribeck"):
        own.to_dict()
    assert simulate(RIG, PAPER, duration_s=0.1).metadata["rig_config"] == RIG.to_dict()


def test_bad_model_parameters_are_named():
    with pytest.raises(ParameterError, match="LuGreFriction.coulomb_N"):
        LuGreFriction(coulomb_N=float("nan"))
    with pytest.raises(ParameterError, match="LuGreFriction.static_N"):
        LuGreFriction(static_N=100.0)
    with pytest.raises(ParameterError, match="StribeckFriction.stick_damping_N_s_per_m"):
        StribeckFriction(stick_damping_N_s_per_m=0.0)
    with pytest.raises(ParameterError, match="SensorParams.pressure_noise_Pa"):
        SensorParams(pressure_noise_Pa=float("nan"))
    with pytest.raises(ParameterError, match="SensorParams.pressure_filter_rad_per_s"):
        SensorParams(pressure_filter_rad_per_s=-80.0)
    assert SensorParams(pressure_filter_rad_per_s=0.0)._config(1e-3)[6] == 0.0  # 0 = off


def test_trajectory_outside_stroke_and_mismatched_controller_rejected():
    far = paper_trajectory(0.58)  # 0.9·v/(2A) = 0.562 m
    with pytest.raises(ParameterError, match="trajectory"):
        simulate(RIG, far, controller=Pulse())
    with pytest.raises(ParameterError, match="trajectory"):
        simulate(RIG, PAPER, controller=CascadeController(paper_trajectory(0.1)))
    with pytest.raises(ParameterError, match="control period"):
        simulate(RIG.with_gains(ts_s=5e-4), PAPER, controller=CascadeController(PAPER))


def test_unstable_loop_raises_instead_of_writing_garbage():
    class Runaway:
        def reset(self):
            pass

        def step(self, t_s, y_m, v_m_per_s, p_delta_Pa):
            return 10.0  # valve wide open: the piston runs into the end of the stroke

    with pytest.raises(InputError, match="left the stroke"):
        simulate(RIG, PAPER, controller=Runaway(), duration_s=3.0)


def test_static_stribeck_breakaway_keeps_the_static_friction():
    """Karnopp: breaking loose from rest, the friction is Fs against the applied force (not the
    smooth-sign curve's ≈ 0 N at v ≈ 0); inside the band below Fs it balances the force."""
    from frictionnet.rig import StribeckFriction

    fr = StribeckFriction()
    rhs, p = fr.rhs, fr.params_array()
    fs = fr.static_N
    assert rhs(0.0, 0.0, 1.2 * fs, p) == pytest.approx((fs, 0.0))
    assert rhs(-2e-4, 0.0, -1.5 * fs, p) == pytest.approx((-fs - 0.2, 0.0))
    assert rhs(0.0, 0.0, 0.5 * fs, p) == pytest.approx((0.5 * fs, 0.0))
    v = 0.05  # sliding: the Stribeck curve with viscous friction
    assert rhs(v, 0.0, 0.0, p)[0] == pytest.approx(fr.steady_state(v), rel=1e-9)


@pytest.mark.parametrize("friction", [LuGreFriction(), StribeckFriction()],
                         ids=["lugre", "stribeck"])
def test_built_in_friction_inline_matches_the_function_argument(friction):
    """A built-in friction model runs inline in the plant (friction code in the plant
    parameters); the result is bit for bit the one through its right-hand side function,
    over sliding, sticking and the Stribeck curve's skipped exp."""
    from frictionnet.rig._plant import _FRICTION, plant_period, plant_period_builtin

    pp = plant_params(CylinderParams(), "two-chamber", substep_s=1e-4, friction=friction)
    assert pp[_FRICTION] in (1.0, 2.0)
    generic = pp.copy()
    generic[_FRICTION] = 0.0  # the function argument
    fp = np.ascontiguousarray(friction.params_array())
    rng = np.random.default_rng(3)
    for v, ue in zip([0.0, 1e-5, -2e-3, 0.05, -0.4, 3.0], rng.uniform(-10, 10, 6), strict=True):
        x = np.array([0.1, v, 6e6, 5e6, 1e-5, 0.0, 0.0])
        a, b, c = x.copy(), x.copy(), x.copy()
        ra = plant_period_builtin()(a, ue, 1e-4, 10, pp, fp, 1.0)
        rb = plant_period()(b, ue, 1e-4, 10, pp, friction.rhs, fp, 1.0)
        rc = plant_period()(c, ue, 1e-4, 10, generic, friction.rhs, fp, 1.0)
        assert ra == rb == rc and not np.allclose(a, x)
        assert a.tobytes() == b.tobytes() == c.tobytes()


@pytest.mark.parametrize("fc, fs", [(250.0, 350.0), (300.0, 240.0), (1.0, 1e5), (256.0, 512.0)])
def test_the_stribeck_curve_skips_exp_only_where_it_cannot_change_the_result(fc, fs):
    """Above `negligible_above` the curve is Fc to the last bit: the skipped exp leaves every
    value the full formula gives (and the threshold is not so high that nothing is skipped)."""
    from frictionnet.rig._friction import _TANH_ONE_ABOVE, _stribeck, negligible_above

    rr_max = negligible_above(fc, fs)
    assert 0.0 < rr_max < 60.0
    for rr in np.linspace(0.5 * rr_max, 3.0 * rr_max, 2001):
        assert _stribeck(fc, fs, rr, rr_max) == fc + (fs - fc) * math.exp(-rr)
    assert fc + (fs - fc) * math.exp(-0.9 * rr_max) != fc or fs == fc  # the cut is not loose
    for x in np.linspace(_TANH_ONE_ABOVE, 40.0, 500):
        assert math.tanh(x) == 1.0 and math.tanh(-x) == -1.0
