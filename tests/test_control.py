"""Cascade controller (docs/SPEC.md §3), dead zone, trajectory (§4) and stability (Eq. 14–22)."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from frictionnet.control import (
    FAULT_ESTIMATE,
    FAULT_MEASUREMENT,
    FAULT_NONE,
    LAW_PARAMS,
    CascadeController,
    CascadeGains,
    ControlOutput,
    FrictionEstimator,
    OracleEstimator,
    apply_valve_deadzone,
    cascade_law,
    compensate_deadzone,
    deadzone_compensation,
    stability_report,
)
from frictionnet.errors import ParameterError
from frictionnet.params import CylinderParams, ValveParams
from frictionnet.trajectory import paper_trajectory

CYL = CylinderParams()


# --------------------------------------------------------------------------- imports
def test_importing_controller_does_not_import_heavy_packages():
    code = (
        "import sys, frictionnet.control, frictionnet.bench._controller; "
        "heavy = [m for m in ('torch', 'numba', 'pandas', 'matplotlib', 'lightning') "
        "if m in sys.modules]; "
        "assert not heavy, heavy; print('ok')"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


# --------------------------------------------------------------------------- gains
def test_gains_defaults_are_the_papers():
    g = CascadeGains()
    assert (g.kp_per_s, g.kd_N_s_per_m, g.lambda_per_s, g.ts_s, g.lc_V) == (
        500.0, 11000.0, 25.0, 1e-3, 0.05)
    g2 = CascadeGains.second_experiment()
    assert (g2.lambda_per_s, g2.ts_s, g2.kp_per_s) == (30.0, 0.5e-3, 500.0)


@pytest.mark.parametrize("field,value", [
    ("kp_per_s", 0.0), ("kd_N_s_per_m", -1.0), ("lambda_per_s", math.nan), ("ts_s", 0.0),
    ("lc_V", -0.05), ("eps_p_Pa", 0.0), ("y_clamp_fraction", 1.0), ("y_fault_fraction", 1.5),
    ("p_fault_fraction", 0.0), ("v_fault_m_per_s", math.inf),
])
def test_gains_validation_names_the_field(field, value):
    with pytest.raises(ParameterError) as exc:
        CascadeGains(**{field: value})
    assert exc.value.name == f"CascadeGains.{field}"


def test_law_params_order_and_values():
    ctl = CascadeController(paper_trajectory())
    p = dict(zip(LAW_PARAMS, ctl.law_params, strict=True))
    assert len(ctl.law_params) == len(LAW_PARAMS)
    assert all(type(v) is float for v in ctl.law_params)
    assert p["kp_per_s"] == 500.0 and p["area_m2"] == CYL.area_m2
    assert p["y_clamp_m"] == pytest.approx(0.9 * 9.5583e-4 / (2 * 7.6576e-4))
    assert p["p_fault_Pa"] == pytest.approx(1.2e7)
    assert ctl.deadzone_params == (-0.5, 0.9, 0.05, 10.0)
    meta = ctl.metadata()
    json.dumps(meta)
    assert meta["variant"] == "cc" and meta["estimator"]["kind"] == "none"
    assert meta["gains"]["kd_N_s_per_m"] == 11000.0


# --------------------------------------------------------------------------- controller
def test_step_is_the_pure_law_plus_compensation():
    """step() must give exactly what the shared pure functions give (no duplicated law)."""
    traj = paper_trajectory()
    est = OracleEstimator()
    ctl = CascadeController(traj, estimator=est)
    prev, first = 0.0, True
    rng = np.random.default_rng(1)
    for k in range(200):
        t = 1.2 + k * 1e-3
        y, v, p = rng.normal(0.1, 0.01), rng.normal(0.3, 0.05), rng.normal(1e6, 1e5)
        truth = rng.normal(0.0, 300.0)
        est.observe_truth(truth)
        out = ctl.step(t, y, v, p)
        yd, vd, ad = traj(t)
        u, prev, fault = cascade_law(yd, vd, ad, y, v, p, prev, first, truth, ctl.law_params)
        first = False
        assert out == ControlOutput(u, deadzone_compensation(u, -0.5, 0.9, 0.05, 10.0), prev,
                                    truth, fault)


def test_exact_tracking_gives_model_pressure_and_command():
    """On the trajectory with pΔ = pΔd, Eq. 7 gives pΔd = (M·ÿd + F̂A)/A and Eq. 9 gives
    u = (ṗΔd/f(y) + A·ẏ) / (Ks·√(ps ∓ pΔ))."""
    traj = paper_trajectory()
    ctl = CascadeController(traj)
    ts = 1e-3
    t0 = 0.4
    y0, v0, a0 = traj(t0 - ts)
    ctl.step(t0 - ts, y0, v0, CYL.mass_kg * a0 / CYL.area_m2)
    yd, vd, ad = traj(t0)
    p_model = CYL.mass_kg * ad / CYL.area_m2
    out = ctl.step(t0, yd, vd, p_model)
    assert out.p_delta_d_Pa == pytest.approx(p_model, rel=1e-12)
    dp = (p_model - CYL.mass_kg * a0 / CYL.area_m2) / ts
    w = dp / CYL.stiffness_factor(yd) + CYL.area_m2 * vd
    u = w / (CYL.valve_gain * math.sqrt(CYL.supply_pressure_Pa - math.copysign(1, w) * p_model))
    assert out.u_V == pytest.approx(u, rel=1e-9)
    assert out.fault == FAULT_NONE


def test_first_step_has_no_pressure_derivative_and_reset_restores_it():
    traj = paper_trajectory()
    ctl = CascadeController(traj)
    yd, vd, ad = traj(0.5)
    a = ctl.step(0.5, yd + 1e-3, vd, 0.0)
    ctl.step(0.501, yd, vd, 0.0)
    ctl.reset()
    b = ctl.step(0.5, yd + 1e-3, vd, 0.0)
    assert a == b
    # first step: w = KP·pΔd / f(y) + A·ẏ (ṗΔd = 0)
    w = 500.0 * a.p_delta_d_Pa / CYL.stiffness_factor(yd + 1e-3) + CYL.area_m2 * vd
    expect = w / (CYL.valve_gain * math.sqrt(CYL.supply_pressure_Pa))
    assert a.u_V == pytest.approx(max(-10.0, min(10.0, expect)), rel=1e-12)


def test_bad_measurements_give_zero_volts_and_fault():
    ctl = CascadeController(paper_trajectory())
    for t, y, v, p in [(1.0, math.nan, 0.0, 0.0), (1.0, 0.0, math.inf, 0.0),
                       (1.0, 0.0, 0.0, -math.inf), (1.0, 0.6, 0.0, 0.0), (1.0, 0.0, 6.0, 0.0),
                       (1.0, 0.0, 0.0, 1.3e7), (math.nan, 0.0, 0.0, 0.0)]:
        out = ctl.step(t, y, v, p)
        assert out.u_V == 0.0 and out.uc_V == 0.0 and out.fault == FAULT_MEASUREMENT

    class Broken:
        def estimate(self, force_N, velocity_m_per_s):
            return math.nan

        def estimate_array(self, force_N, velocity_m_per_s):
            return np.full_like(force_N, math.nan)

    out = CascadeController(paper_trajectory(), estimator=Broken()).step(1.0, 0.3, 0.0, 0.0)
    assert out == ControlOutput(0.0, 0.0, 0.0, 0.0, FAULT_ESTIMATE)


def test_random_and_extreme_inputs_never_give_nan_or_exceed_saturation():
    rng = np.random.default_rng(42)
    extremes = [0.0, -0.0, 1e-300, -1e-300, 1e300, -1e300, math.inf, -math.inf, math.nan,
                0.62, -0.62, 0.593, 1e7, -1e7, 1.2e7, -1.2e7, 5.0, -5.0, 4.999]
    est = OracleEstimator()
    ctl = CascadeController(paper_trajectory(), estimator=est)
    n_fault = 0
    for k in range(20000):
        if k % 2:
            t, y, v, p, f = (rng.choice(extremes) for _ in range(5))
        else:
            t = rng.uniform(-1, 9)
            y = rng.normal(0, 0.3)
            v = rng.normal(0, 2)
            p = rng.normal(0, 6e6)
            f = rng.normal(0, 1e4)
        est.observe_truth(f)
        out = ctl.step(float(t), float(y), float(v), float(p))
        vals = np.array(out[:4])
        assert np.all(np.isfinite(vals)), (t, y, v, p, f, out)
        assert abs(out.u_V) <= 10.0 and abs(out.uc_V) <= 10.0
        assert out.fault in (0, 1, 2)
        if out.fault:
            n_fault += 1
            assert out.u_V == 0.0 and out.uc_V == 0.0
    assert 2000 < n_fault < 20000  # both branches exercised


def test_oracle_estimator_and_protocol():
    est = OracleEstimator()
    assert isinstance(est, FrictionEstimator)
    est.observe_truth(123.5)
    assert est.estimate(1e3, 0.1) == 123.5
    with pytest.raises(NotImplementedError):
        est.estimate_array(np.zeros(3), np.zeros(3))
    ctl = CascadeController(paper_trajectory(), estimator=est)
    assert ctl.metadata()["variant"] == "oracle"
    ctl.reset()
    assert est.estimate(0.0, 0.0) == 0.0
    with pytest.raises(ParameterError):
        CascadeController(paper_trajectory(), estimator=object())


# --------------------------------------------------------------------------- dead zone
def test_deadzone_compensation_is_inverse_outside_lc_and_continuous():
    valve = ValveParams()
    lc = 0.05
    u = np.concatenate([np.linspace(-9.4, -lc - 1e-9, 2001), np.linspace(lc + 1e-9, 9.0, 2001)])
    ue = apply_valve_deadzone(compensate_deadzone(u, valve=valve, lc_V=lc), valve=valve)
    np.testing.assert_allclose(ue, u, rtol=0, atol=1e-12)
    # continuity at −lc, 0, +lc: jump across a 2e-12 V gap is of that order only
    for x in (-lc, 0.0, lc):
        left, right = compensate_deadzone(np.array([x - 1e-12, x + 1e-12]), lc_V=lc)
        assert abs(right - left) < 1e-9, x
    # branch values at the joints (Eq. 23 corrected): uc(±lc) = ±lc + (ce | cd)
    assert compensate_deadzone(-lc, lc_V=lc) == pytest.approx(-lc - 0.5)
    assert compensate_deadzone(lc, lc_V=lc) == pytest.approx(lc + 0.9)
    assert compensate_deadzone(0.0) == 0.0
    # saturation, and the dead band passes nothing
    np.testing.assert_array_equal(compensate_deadzone(np.array([-10.0, 9.5, 50.0])),
                                  [-10.0, 10.0, 10.0])
    np.testing.assert_array_equal(apply_valve_deadzone(np.array([-0.5, 0.0, 0.9])), 0.0)
    # the array helper is the scalar law element-wise
    grid = np.linspace(-11, 11, 1001)
    np.testing.assert_array_equal(
        compensate_deadzone(grid),
        [deadzone_compensation(float(x), -0.5, 0.9, 0.05, 10.0) for x in grid])
    assert compensate_deadzone(np.zeros((2, 3))).shape == (2, 3)


# --------------------------------------------------------------------------- trajectory
def test_trajectory_derivatives_match_finite_differences():
    traj = paper_trajectory()
    t = np.linspace(0.0, 8.0, 8001)
    y, v, a = traj.sample(t)
    h = 1e-6
    yp, vp, _ = traj.sample(t + h)
    ym, vm, _ = traj.sample(t - h)
    inner = (t > h) & (t < 8.0 - h)
    np.testing.assert_allclose(((yp - ym) / (2 * h))[inner], v[inner], atol=1e-6)
    np.testing.assert_allclose(((vp - vm) / (2 * h))[inner], a[inner], atol=1e-5)
    # scalar evaluation agrees with the array one
    for tk in (0.3, 1.7, 2.5, 4.2, 6.9, 7.99):
        assert traj(tk) == pytest.approx(tuple(float(x[0]) for x in traj.sample(np.array([tk]))),
                                         abs=1e-12)


def test_trajectory_joints_are_continuous_to_second_order():
    traj = paper_trajectory()
    eps = 1e-9
    for tk in range(1, 8):
        left, right = traj(tk - eps), traj(tk + eps)
        assert abs(left[0] - right[0]) < 1e-9
        assert abs(left[1] - right[1]) < 1e-7
        assert abs(left[2] - right[2]) < 1e-5
    assert traj(0.0) == (0.0, 0.0, 0.0) and traj(8.0) == (0.0, 0.0, 0.0)


def test_paper_trajectory_plateaus_and_peak_speed():
    traj = paper_trajectory()
    t = np.linspace(0, 8, 80001)
    y, v, a = traj.sample(t)
    for t0, t1, level in ((1, 2, 0.3), (3, 4, 0.0), (5, 6, -0.3), (7, 8, 0.0)):
        m = (t >= t0) & (t <= t1)
        np.testing.assert_allclose(y[m], level, atol=1e-12)
    assert np.max(np.abs(v)) == pytest.approx(0.3 * 35 / 16, rel=1e-6)  # 0.65625 m/s
    assert round(float(np.max(np.abs(v))), 3) == 0.656
    assert traj.duration_s == 8.0
    # the printed polynomial (Y = 0.1 m) is one option away: yd1 = 0.1·s7 (docs/SPEC.md §4)
    small = paper_trajectory(amplitude_m=0.1)
    tau = 0.37
    printed = -2 * tau**7 + 7 * tau**6 - 8.4 * tau**5 + 3.5 * tau**4
    assert small(tau)[0] == pytest.approx(printed, rel=1e-12)
    assert small.max_abs_position_m == 0.1
    assert np.max(np.abs(small.sample(t)[1])) == pytest.approx(0.1 * 35 / 16, rel=1e-6)


# --------------------------------------------------------------------------- stability
def test_n2_positive_definite_iff_eq20():
    a = CYL.area_m2
    thr = 0.5 * a * a  # KD·KP threshold
    for kd in (1.0, 10.0):
        ok = stability_report(CascadeGains(kd_N_s_per_m=kd, kp_per_s=1.5 * thr / kd), CYL)
        bad = stability_report(CascadeGains(kd_N_s_per_m=kd, kp_per_s=0.5 * thr / kd), CYL)
        assert ok.condition_holds and ok.positive_definite and ok.lambda_min > 0
        assert not bad.condition_holds and not bad.positive_definite and bad.lambda_min < 0
        assert math.isinf(bad.residual_radius) and bad.to_dict()["residual_radius"] is None
        # det N2 = λ²·KD·(KD·KP − A²/2)
        for r in (ok, bad):
            det = r.lambda_per_s**2 * kd * (kd * r.kp_per_s - thr)
            assert np.linalg.det(np.array(r.n2)) == pytest.approx(det, rel=1e-6)
            assert np.prod(r.eigenvalues) == pytest.approx(det, rel=1e-6)


def test_lambda_min_and_residual_radius_by_hand():
    # λ = 1, KD = 1, KP = 1, A = 2: N2 = [[1,0,-1],[0,1,-1],[-1,-1,1]];
    # eigenvalues 1 and 1 ± √2 -> λmin = 1 − √2 < 0 (KD·KP = 1 < A²/2 = 2)
    r = stability_report(CascadeGains(kp_per_s=1.0, kd_N_s_per_m=1.0, lambda_per_s=1.0),
                         CylinderParams(area_m2=2.0), 10.0)
    np.testing.assert_allclose(r.eigenvalues, [1 - math.sqrt(2), 1.0, 1 + math.sqrt(2)],
                               rtol=1e-12)
    assert not r.condition_holds
    # KP = 3: char. poly (1−x)[(1−x)(3−x) − 2] = (1−x)(x² − 4x + 1) -> x = 1, 2 ± √3 > 0
    r = stability_report(CascadeGains(kp_per_s=3.0, kd_N_s_per_m=1.0, lambda_per_s=1.0),
                         CylinderParams(area_m2=2.0), 10.0)
    assert r.condition_holds  # KD·KP = 3 > A²/2 = 2
    assert r.lambda_min == pytest.approx(2 - math.sqrt(3), rel=1e-12)
    assert r.disturbance_bound == pytest.approx(math.sqrt(2) * 10.0, rel=1e-12)
    assert r.residual_radius == pytest.approx(math.sqrt(2) * 10.0 / (2 - math.sqrt(3)))
    # paper gains: the off-diagonal terms are ~1e-2, so λmin ≈ KP = 500 and radius ≈ F̄/500
    p = stability_report(CascadeGains(), CYL, 400.0)
    assert p.condition_holds
    assert p.lambda_min == pytest.approx(500.0, rel=1e-9)
    assert p.residual_radius == pytest.approx(math.sqrt(1 + 625) * 400.0 / 500.0, rel=1e-9)
    with pytest.raises(ParameterError):
        stability_report(CascadeGains(), CYL, -1.0)


def test_stability_cli_writes_json_and_rejects_bad_values(tmp_path, capsys):
    from frictionnet.cli import main

    out = tmp_path / "st.json"
    assert main(["stability", "--kp", "500", "--kd", "11000", "--lambda", "30",
                 "--friction-error", "200", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["condition_holds"] is True
    assert data["residual_radius"] == pytest.approx(math.sqrt(1 + 900) * 200 / 500, rel=1e-6)
    assert "holds" in capsys.readouterr().out
    bad = tmp_path / "bad.json"
    for argv in (["--kp", "0"], ["--kd", "nan"], ["--lambda", "-3"], ["--friction-error", "-1"]):
        assert main(["stability", *argv, "--json", str(bad)]) == 2
        err = capsys.readouterr().err
        assert err.startswith("frictionnet stability: error: --") and err.count("\n") == 1
    assert not bad.exists() and list(tmp_path.iterdir()) == [out]


# --------------------------------------------------------------------------- closed loop
# These use the simulated rig (frictionnet.rig, numba kernel) as the plant.

def _no_friction():
    """A zero-friction model through the rig's documented plug-in interface."""
    import numba

    @numba.njit
    def zero_rhs(v, z, f_applied, p):
        return 0.0, 0.0

    class NoFriction:
        name = "none"
        rhs = staticmethod(zero_rhs)

        def params_array(self):
            return np.zeros(1)

        def to_dict(self):
            return {"model": "none"}

    return NoFriction()


def _ideal_run(ts_s, y0_m=0.002, duration_s=0.3):
    """The paper's pΔ model as the rig, exact parameters, no friction, no noise, no filter,
    no dead zone; the trajectory rests at 0 and the piston starts at ``y0_m``."""
    from frictionnet.rig import RigConfig, SensorParams, simulate
    from frictionnet.trajectory import Trajectory

    traj = Trajectory((0.0, duration_s), (0.0, 0.0), name="rest")
    valve = ValveParams(ce_V=0.0, cd_V=0.0)  # compensation is then the identity
    sensors = SensorParams(position_noise_m=0.0, pressure_noise_Pa=0.0,
                           pressure_filter_rad_per_s=None)
    rig = RigConfig(valve=valve, friction=_no_friction(), sensors=sensors,
                    gains=CascadeGains(ts_s=ts_s))
    ctl = rig.controller(traj)
    log = simulate(rig, traj, controller=ctl, y0_m=y0_m, hydraulics="load-pressure")
    f = log.frame
    # replay the controller on the logged (exact) measurements to get pΔd of every step
    ctl.reset()
    y = f["y"].to_numpy()
    p = (f["pa"] - f["pb"]).to_numpy()
    v = np.concatenate([[0.0], np.diff(y) / ts_s])  # the rig's backward difference
    outs = [ctl.step(t, a, b, c) for t, a, b, c in zip(f["t"].to_numpy(), y, v, p, strict=True)]
    u = np.array([o.u_V for o in outs])
    p_dd = np.array([o.p_delta_d_Pa for o in outs])
    return f, u, p_dd


def _closed_loop_prediction(t, y0_m):
    """Eq. 10 + Eq. 11 with F̃A = 0: ỹ̇ = s − λỹ, M·ṡ = −KD·s + A·p̃Δ, p̃̇Δ = −KP·p̃Δ."""
    from scipy.linalg import expm

    m, a, lam, kd, kp = CYL.mass_kg, CYL.area_m2, 25.0, 11000.0, 500.0
    sys_mat = np.array([[-lam, 1.0, 0.0], [0.0, -kd / m, a / m], [0.0, 0.0, -kp]])
    s0 = lam * y0_m  # at rest: s = λ·ỹ
    x0 = np.array([y0_m, s0, kd * s0 / a])  # pΔ = 0, pΔd = −KD·s/A
    return np.array([(expm(sys_mat * tk) @ x0)[0] for tk in t])


def test_pressure_error_decays_as_eq11_on_the_ideal_rig():
    ts = 1e-4
    f, u, p_dd = _ideal_run(ts)
    # the rig's compiled kernel ran exactly the controller's law
    np.testing.assert_array_equal(u, f["u"].to_numpy())
    p_err = (f["true_pa"] - f["true_pb"]).to_numpy() - p_dd
    assert p_err[0] == pytest.approx(11000.0 * 25.0 * 0.002 / CYL.area_m2, rel=1e-9)
    # discrete Eq. 11 (command held over ts): p̃Δ[k+1] = (1 − KP·ts)·p̃Δ[k]
    ratios = p_err[1:21] / p_err[:20]
    np.testing.assert_allclose(ratios, 1.0 - 500.0 * ts, atol=0.005)
    # continuous rate over the first 3 ms: KP within a few %
    k = np.arange(1, 31)
    rate = -np.polyfit(f["t"].to_numpy()[k], np.log(np.abs(p_err[k])), 1)[0]
    assert rate == pytest.approx(500.0, rel=0.04)


@pytest.mark.parametrize("ts,tol", [(1e-4, 0.003), (1e-3, 0.03)])
def test_tracking_dynamics_follow_eq10_on_the_ideal_rig(ts, tol):
    y0 = 0.002
    f, _, _ = _ideal_run(ts, y0_m=y0)
    # Eq. 10 on the rig itself: M·ÿ = A·pΔ − FA (FA = 0 here)
    newton = (CYL.mass_kg * f["true_a"] - CYL.area_m2 * (f["true_pa"] - f["true_pb"])
              + f["true_friction"])
    assert np.max(np.abs(newton)) < 1e-9 * CYL.max_force_N
    # the closed loop follows the linear error dynamics of Eq. 10–11 (ỹ → 0 at rate λ)
    every = max(1, int(round(2e-3 / ts)))
    t = f["t"].to_numpy()[::every]
    err = (f["true_y"] - f["yd"]).to_numpy()[::every]
    pred = _closed_loop_prediction(t, y0)
    assert np.max(np.abs(err - pred)) < tol * y0
    late = (t > 0.05) & (t < 0.25)
    rate = -np.polyfit(t[late], np.log(np.abs(err[late])), 1)[0]
    assert rate == pytest.approx(25.0, rel=0.02)


def _paper_rms(estimator, gains=None, **kw):
    from frictionnet.rig import RigConfig, simulate

    traj = paper_trajectory()
    log = simulate(RigConfig(gains=gains or CascadeGains()), traj, estimator=estimator, seed=0,
                   **kw)
    f = log.frame
    err = (f["true_y"] - f["yd"]).to_numpy()
    assert f["fault"].sum() == 0
    return float(np.sqrt(np.mean(err**2))), float(np.max(np.abs(err))), log


def test_oracle_compensation_beats_cc_on_the_default_rig():
    """Default rig: two-chamber, LuGre, default noise and pressure filter."""
    rms_cc, max_cc, log = _paper_rms(None)
    rms_or, _, _ = _paper_rms(OracleEstimator())
    assert rms_or <= 0.35 * rms_cc
    # CC: F̃A = FA, so on the sliding surface ỹ ≈ −FA/(KD·λ); at peak speed
    # FA ≈ Fc + σ2·0.656 m/s (the Stribeck term has vanished)
    expect = (250.0 + 1000.0 * 0.3 * 35 / 16) / (11000.0 * 25.0)
    assert max_cc == pytest.approx(expect, rel=0.05)
    assert 0.8e-3 < rms_cc < 2.5e-3
    assert log.metadata["controller"]["variant"] == "cc"


def test_second_experiment_improves_on_lambda_25():
    """λ = 30 s⁻¹ at ts = 0.5 ms: both CC and the oracle track better than at λ = 25."""
    fast = CascadeGains.second_experiment()
    rms_cc25, _, _ = _paper_rms(None)
    rms_cc30, max_cc30, _ = _paper_rms(None, fast)
    rms_or25, _, _ = _paper_rms(OracleEstimator())
    rms_or30, _, _ = _paper_rms(OracleEstimator(), fast)
    assert rms_cc30 < 0.95 * rms_cc25
    assert rms_or30 < 0.95 * rms_or25
    # the CC error still scales as FA/(KD·λ)
    assert max_cc30 == pytest.approx((250.0 + 1000.0 * 0.65625) / (11000.0 * 30.0), rel=0.05)


@pytest.mark.parametrize("kwargs,name", [
    ({"max_position_m": 5e-5}, "max_position_m"),   # used to loop forever (no move ≥ 0.1 mm)
    ({"max_position_m": 0.0}, "max_position_m"),
    ({"max_position_m": -0.1}, "max_position_m"),
    ({"max_position_m": math.nan}, "max_position_m"),
    ({"speed_range_m_per_s": (0.0, 0.75)}, "speed_range_m_per_s"),
    ({"speed_range_m_per_s": (0.5, 0.1)}, "speed_range_m_per_s"),
    ({"rest_range_s": (-0.1, 1.0)}, "rest_range_s"),
    ({"rest_range_s": (1.0, 0.5)}, "rest_range_s"),
    ({"min_move_s": 0.0}, "min_move_s"),
    ({"fast_every": -1}, "fast_every"),
])
def test_excitation_rejects_bad_settings_instead_of_hanging(kwargs, name):
    from frictionnet.trajectory import excitation_trajectory

    with pytest.raises(ParameterError) as exc:
        excitation_trajectory(10.0, **kwargs)
    assert exc.value.name == name
