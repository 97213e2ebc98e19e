"""One closed-loop step: the controller's KernelSpec, the compiled loop equal to the Python
loop for every network spec, valve spool dynamics and the computation delay (SPEC §2–3).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from frictionnet.control import CascadeController, KernelSpec, OracleEstimator
from frictionnet.errors import ParameterError
from frictionnet.estimators import NetSpec, NetworkEstimator, network_forward, scalar_forward
from frictionnet.evaluation import run_comparison
from frictionnet.params import CylinderParams, ValveParams
from frictionnet.rig import LuGreFriction, RigConfig, paper_rig, simulate
from frictionnet.rig._plant import STATE_SIZE, plant_params, plant_period
from frictionnet.trajectory import paper_trajectory

PAPER = paper_trajectory()
RIG = paper_rig()
_SCALES = {"force": 7657.6, "velocity": 0.7, "position": 0.3}


class SpecNet:
    """A network estimator of any NetSpec with random weights (the estimator contract:
    ``spec``, ``flat_weights``, ``arch``, ``input_codes``; ``estimate`` takes the spec's
    inputs in order and is `network_forward` on the flat weights)."""

    def __init__(self, spec: NetSpec, seed: int = 3) -> None:
        rng = np.random.default_rng(seed)
        layers = rng.normal(0.0, 1.0, spec.n_layer_weights).tolist()
        offsets = [0.0] * spec.n_inputs
        scales = [_SCALES[name] for name in spec.inputs]
        self.spec = spec
        self.flat_weights = tuple(layers + offsets + scales + [0.0, 400.0])
        self.arch = spec.arch
        self.input_codes = spec.input_codes
        self._f = scalar_forward(spec, self.flat_weights)

    def estimate(self, force_N, velocity_m_per_s):
        return self._f(force_N, velocity_m_per_s)

    def estimate_vector(self, x):
        return self._f(*x)


def _network(spec: NetSpec, seed: int = 3) -> NetworkEstimator:
    """The library's NetworkEstimator with SpecNet's random weights."""
    return NetworkEstimator.from_flat(spec, SpecNet(spec, seed).flat_weights)


SPECS = {
    "2-4-1": NetSpec(),
    "2-8-1": NetSpec(hidden=(8,)),
    "2-8-8-1": NetSpec(hidden=(8, 8)),
    "velocity-6-1": NetSpec(inputs=("velocity",), hidden=(6,)),
    "velocity,position-5-1": NetSpec(inputs=("velocity", "position"), hidden=(5,)),
}


def _frames_equal(a, b):
    x, y = a.frame.to_numpy(dtype=float), b.frame.to_numpy(dtype=float)
    return x.shape == y.shape and np.array_equal(x, y)


# ------------------------------------------------------------------ KernelSpec
def test_kernel_spec_describes_cc_oracle_and_network():
    cc = CascadeController(PAPER).kernel_spec()
    assert isinstance(cc, KernelSpec) and cc.estimator == "none" and cc.estimator_code == 0
    assert cc.ts_s == 1e-3 and cc.trajectory == PAPER
    assert cc.deadzone == (-0.5, 0.9, 0.05, 10.0)
    assert CascadeController(PAPER, estimator=OracleEstimator()).kernel_spec().estimator \
        == "oracle"
    net = _network(SPECS["2-8-8-1"])
    spec = CascadeController(PAPER, estimator=net).kernel_spec()
    assert spec.estimator == "network" and spec.estimator_code == 1
    assert spec.arch.tolist() == [0, 0, 2, 8, 8, 1]
    assert spec.input_codes.tolist() == [0, 1]
    assert spec.weights.tolist() == list(net.flat_weights)
    assert spec.buffer_size == 16
    assert not spec.weights.flags.writeable and spec.arch.dtype == np.int64
    # the arrays evaluate to the estimator's own estimate
    assert network_forward([1234.0, 0.3], spec.weights, spec.arch, [0.0] * 16) \
        == net.estimate(1234.0, 0.3)


def test_kernel_spec_is_none_for_an_estimator_it_cannot_compile():
    class Custom:
        def estimate(self, force_N, velocity_m_per_s):
            return 100.0 * math.tanh(velocity_m_per_s / 0.01)

    c = CascadeController(PAPER, estimator=Custom())
    assert c.kernel_spec() is None
    assert simulate(RIG, PAPER, estimator=Custom(), duration_s=0.2).metadata["rig"][
        "runner"] == "python"
    with pytest.raises(ParameterError, match="fast"):
        simulate(RIG, PAPER, controller=c, duration_s=0.2, fast=True)


def test_kernel_spec_rejects_inconsistent_network_description():
    net = SpecNet(SPECS["2-4-1"])
    with pytest.raises(ParameterError, match="weights"):
        KernelSpec(trajectory=PAPER, law_params=CascadeController(PAPER).law_params,
                   deadzone=(-0.5, 0.9, 0.05, 10.0), estimator="network",
                   weights=net.flat_weights[:-1], arch=net.arch, input_codes=net.input_codes)
    with pytest.raises(ParameterError, match="input_codes"):
        KernelSpec(trajectory=PAPER, law_params=CascadeController(PAPER).law_params,
                   deadzone=(-0.5, 0.9, 0.05, 10.0), estimator="network",
                   weights=net.flat_weights, arch=net.arch, input_codes=(0, 3))


# ------------------------------------------------------------------ compiled == Python, bitwise
@pytest.mark.parametrize("name", ["cc", "oracle", *SPECS, "stand-in 2-8-8-1"])
def test_compiled_loop_is_bit_identical_to_python_loop(name):
    est = {"cc": None, "oracle": OracleEstimator(),
           "stand-in 2-8-8-1": SpecNet(SPECS["2-8-8-1"])}.get(name) or (
        _network(SPECS[name]) if name in SPECS else None)
    fast = simulate(RIG, PAPER, estimator=est, seed=4, fast=True)
    slow = simulate(RIG, PAPER, estimator=est, seed=4, fast=False)
    assert fast.metadata["rig"]["runner"] == "compiled"
    assert slow.metadata["rig"]["runner"] == "python"
    assert _frames_equal(fast, slow)
    if est is not None:  # the feed-forward did something
        assert fast.frame["friction_estimate"].abs().max() > 1.0
        assert fast.tracking_error_rms_m() != simulate(RIG, PAPER,
                                                       seed=4).tracking_error_rms_m()


@pytest.mark.parametrize("valve,delay", [
    (ValveParams(spool_order=1, spool_bandwidth_rad_per_s=800.0), 0),
    (ValveParams(spool_order=2, spool_bandwidth_rad_per_s=1500.0, spool_damping=0.7), 1),
    (ValveParams(), 2),
])
def test_compiled_equals_python_with_spool_and_delay(valve, delay):
    net = _network(SPECS["velocity,position-5-1"])
    rig = RIG.replace(valve=valve, delay_samples=delay)
    fast = simulate(rig, PAPER, estimator=net, seed=2, duration_s=3.0)
    slow = simulate(rig, PAPER, estimator=net, seed=2, duration_s=3.0, fast=False)
    assert fast.metadata["rig"]["runner"] == "compiled"
    assert _frames_equal(fast, slow)


# ------------------------------------------------------------------ valve spool
def _spool_step(valve, t_end_s, ts_s=1e-3, n_sub=10):
    """Spool position xv(t) [V] after a 1 V step of ue from rest (the plant's own stepper)."""
    dt = ts_s / n_sub
    pp = plant_params(CylinderParams(), "two-chamber", valve, dt)
    fr = LuGreFriction()
    x = np.zeros(STATE_SIZE)
    x[2] = x[3] = 5e6
    t, xv = [0.0], [0.0]
    step = plant_period()          # the compiled, disk-cached stepper the Python loop uses
    for k in range(int(round(t_end_s / ts_s))):
        ok, _, _ = step(x, 1.0, dt, n_sub, pp, fr.rhs, fr.params_array(), 1.0)
        assert ok
        t.append((k + 1) * ts_s)
        xv.append(x[5])
    return np.array(t), np.array(xv)


def test_first_order_spool_step_response_is_one_minus_exp():
    w = 200.0
    t, xv = _spool_step(ValveParams(spool_order=1, spool_bandwidth_rad_per_s=w), 0.03)
    np.testing.assert_allclose(xv, 1.0 - np.exp(-w * t), rtol=0, atol=1e-12)
    assert xv[5] == pytest.approx(1.0 - math.exp(-1.0), rel=1e-12)  # one time constant


def test_second_order_spool_step_response_is_the_analytic_one():
    w, z = 300.0, 0.4
    t, xv = _spool_step(ValveParams(spool_order=2, spool_bandwidth_rad_per_s=w,
                                    spool_damping=z), 0.05)
    wd = w * math.sqrt(1.0 - z * z)
    exact = 1.0 - np.exp(-z * w * t) * (np.cos(wd * t) + z / math.sqrt(1 - z * z)
                                        * np.sin(wd * t))
    np.testing.assert_allclose(xv, exact, rtol=0, atol=1e-10)
    assert xv.max() == pytest.approx(1.0 + math.exp(-z * math.pi / math.sqrt(1 - z * z)),
                                     rel=2e-3)  # overshoot of an underdamped pair


@pytest.mark.parametrize("valve", [
    ValveParams(spool_order=1, spool_bandwidth_rad_per_s=1e5),
    ValveParams(spool_order=2, spool_bandwidth_rad_per_s=1e5, spool_damping=0.7),
])
def test_fast_spool_gives_the_ideal_valves_tracking(valve):
    ideal = simulate(RIG, PAPER).tracking_error_rms_m()
    assert ideal == pytest.approx(1.542e-3, abs=5e-7)  # the paper rig's CC figure
    rms = simulate(RIG.replace(valve=valve), PAPER).tracking_error_rms_m()
    assert rms == pytest.approx(ideal, rel=0.005)
    slow = ValveParams(spool_order=valve.spool_order, spool_bandwidth_rad_per_s=300.0,
                       spool_damping=valve.spool_damping)
    lagged = simulate(RIG.replace(valve=slow), PAPER).tracking_error_rms_m()
    assert lagged > 1.5 * ideal  # a slow spool does show


# ------------------------------------------------------------------ computation delay
def test_delay_shifts_an_open_loop_response_by_whole_samples():
    class Pulse:
        def reset(self):
            pass

        def step(self, t_s, y_m, v_m_per_s, p_delta_Pa):
            return 3.0 if t_s < 2.5e-3 else 0.0

    base = simulate(RIG, PAPER, controller=Pulse(), duration_s=0.05).frame
    for n in (1, 3):
        late = simulate(RIG.replace(delay_samples=n), PAPER, controller=Pulse(),
                        duration_s=0.05).frame
        for col in ("true_y", "true_v", "true_pa", "true_pb"):
            np.testing.assert_array_equal(late[col].to_numpy()[n:],
                                          base[col].to_numpy()[:-n])
        assert late["uc"].equals(base["uc"])  # the log keeps the command as computed


def test_one_sample_delay_takes_cc_to_about_3_7_mm():
    log = simulate(RIG.replace(delay_samples=1), PAPER)
    assert log.metadata["rig"]["delay_samples"] == 1
    assert log.tracking_error_rms_m() == pytest.approx(3.7e-3, rel=0.10)


def test_evaluation_passes_delay_and_valve_through():
    delayed = RIG.replace(delay_samples=1)
    comp = run_comparison(delayed, None, controllers=("cc",))
    assert comp.metrics["cc"]["rms_error_m"] == pytest.approx(
        simulate(delayed, PAPER).tracking_error_rms_m(), rel=1e-12)
    assert comp.to_dict()["settings"]["delay_samples"] == 1
    spool = ValveParams(spool_order=1, spool_bandwidth_rad_per_s=300.0)
    comp = run_comparison(RIG.replace(valve=spool), None, controllers=("cc",))
    assert comp.logs["cc"].metadata["valve"]["spool_order"] == 1
    assert comp.metrics["cc"]["rms_error_m"] > 2e-3


@pytest.mark.parametrize("bad", [-1, 1.5, True, "2"])
def test_bad_delay_is_named(bad):
    with pytest.raises(ParameterError, match="delay_samples"):
        RigConfig(delay_samples=bad)
