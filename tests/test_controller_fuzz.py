"""Fuzz test of the controller's promises (docs/SPEC.md §3): it never raises, never emits NaN
or a command outside ±u_max, and faults to 0 V with the right flag.

10⁵ random measurement vectors (t, y, v, pΔ), extreme values included (±inf, NaN, ±1e308,
subnormals, 0, huge times), go through `CascadeController.step` for CC, the paper network
(Table 1) and the oracle (whose "true friction" is fuzzed too); 2·10⁴ for every other
estimator family (each parametric baseline, networks reading other inputs) and for
estimators that misbehave (raise, return NaN, None or text). Every output must be finite,
|u|, |uc| ≤ u_max, a bad measurement gives 0 V and the measurement fault, and the healthy step
that follows every fuzzed step gives a non-faulted, finite command — the same command a freshly
reset controller gives for it (ṗΔd restarts at 0 after a fault).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from frictionnet.control import (
    FAULT_ESTIMATE,
    FAULT_MEASUREMENT,
    FAULT_NONE,
    LAW_PARAMS,
    CascadeController,
    OracleEstimator,
)
from frictionnet.estimators import BASELINE_FAMILIES, NetSpec, NetworkEstimator
from frictionnet.trajectory import paper_trajectory

N_FUZZ = 100_000
N_FAMILY = 20_000
TINY = 5e-324  # smallest subnormal
# 1e200, -1e160: huge but finite, whose squares overflow (where 1e308 / vs is already inf)
SPECIALS = np.array([math.nan, math.inf, -math.inf, 1e308, -1e308, 1.7976931348623157e308,
                     TINY, -TINY, 2.2250738585072014e-308 / 3, 0.0, -0.0, 1e-300, 1e30, -1e30,
                     1e200, -1e160])


def _column(rng: np.random.Generator, n: int, low: float, high: float,
            p_special: float = 0.25) -> np.ndarray:
    """n values: uniform in [low, high] (beyond the fault limits too), some specials."""
    x = rng.uniform(low, high, n)
    special = rng.random(n) < p_special
    x[special] = rng.choice(SPECIALS, int(special.sum()))
    return x


def _fuzz_vectors(seed: int, limits: dict[str, float], n: int = N_FUZZ) -> np.ndarray:
    """(n, 4) float64 array of t, y, v, pΔ (vectorised generation)."""
    rng = np.random.default_rng(seed)
    t = _column(rng, n, -1.0, 20.0)
    huge_t = rng.random(n) < 0.05
    t[huge_t] = 10.0 ** rng.uniform(6, 300, int(huge_t.sum()))
    y = _column(rng, n, -1.5 * limits["y_fault_m"], 1.5 * limits["y_fault_m"])
    v = _column(rng, n, -1.5 * limits["v_fault_m_per_s"], 1.5 * limits["v_fault_m_per_s"])
    p = _column(rng, n, -1.5 * limits["p_fault_Pa"], 1.5 * limits["p_fault_Pa"])
    return np.column_stack([t, y, v, p])


def _healthy_vectors(seed: int, n: int, limits: dict[str, float]) -> np.ndarray:
    """n measurement vectors well inside the fault limits, during the paper trajectory."""
    rng = np.random.default_rng(seed)
    return np.column_stack([
        rng.uniform(0.0, 8.0, n),
        rng.uniform(-0.5, 0.5, n) * limits["y_fault_m"],
        rng.uniform(-0.5, 0.5, n) * limits["v_fault_m_per_s"],
        rng.uniform(-0.5, 0.5, n) * limits["p_fault_Pa"],
    ])


def _bad_measurement(x: np.ndarray, limits: dict[str, float]) -> np.ndarray:
    """Which vectors the fault rule must refuse: non-finite, or beyond a fault limit."""
    with np.errstate(invalid="ignore"):
        return (~np.isfinite(x).all(axis=1)
                | (np.abs(x[:, 1]) > limits["y_fault_m"])
                | (np.abs(x[:, 2]) > limits["v_fault_m_per_s"])
                | (np.abs(x[:, 3]) > limits["p_fault_Pa"]))


@pytest.mark.parametrize("kind", ["cc", "ccnn", "oracle"])
def test_fuzzed_measurements_keep_the_controller_promises(kind):
    traj = paper_trajectory()
    estimator = {"cc": None, "ccnn": NetworkEstimator.table1(),
                 "oracle": OracleEstimator()}[kind]
    ctl = CascadeController(traj, estimator=estimator)
    limits = dict(zip(LAW_PARAMS, ctl.law_params, strict=True))
    u_max = limits["u_max_V"]
    seed = {"cc": 1, "ccnn": 2, "oracle": 3}[kind]
    fuzz = _fuzz_vectors(seed, limits)
    healthy = _healthy_vectors(seed + 100, N_FUZZ, limits)
    truth = _column(np.random.default_rng(seed + 200), N_FUZZ, -3000.0, 3000.0, 0.2)
    bad = _bad_measurement(fuzz, limits)
    assert 0.3 < bad.mean() < 0.9  # both kinds are well represented

    out = np.empty((N_FUZZ, 4))  # u, uc, friction estimate of the fuzzed step; fault
    rec = np.empty((N_FUZZ, 4))  # the same for the healthy step after it
    fuzz_l, healthy_l, truth_l = fuzz.tolist(), healthy.tolist(), truth.tolist()
    step = ctl.step
    observe = estimator.observe_truth if kind == "oracle" else None
    for i in range(N_FUZZ):
        if observe is not None:
            observe(truth_l[i])
        r = step(*fuzz_l[i])
        out[i] = (r.u_V, r.uc_V, r.friction_estimate_N, r.fault)
        if observe is not None:
            observe(100.0)
        r = step(*healthy_l[i])
        rec[i] = (r.u_V, r.uc_V, r.friction_estimate_N, r.fault)

    fault = out[:, 3]
    assert np.isfinite(out).all() and np.isfinite(rec).all()
    assert (np.abs(out[:, :2]) <= u_max).all() and (np.abs(rec[:, :2]) <= u_max).all()
    # a bad measurement: 0 V and the measurement fault, whatever the estimator says
    assert (fault[bad] == FAULT_MEASUREMENT).all()
    assert (out[fault != FAULT_NONE, :2] == 0.0).all()
    if kind == "oracle":
        finite_truth = np.isfinite(truth)
        assert (fault[~bad & ~finite_truth] == FAULT_ESTIMATE).all()
        moderate = ~bad & finite_truth & (np.abs(truth) <= 1e6)
        assert (fault[moderate] == FAULT_NONE).all()
        # a finite but absurd estimate (1e308 N) may overflow the law: then it is refused
        assert np.isin(fault[~bad & finite_truth], (FAULT_NONE, FAULT_MEASUREMENT)).all()
    else:
        assert (fault[~bad] == FAULT_NONE).all()
        assert (out[~bad, 1] != 0.0).mean() > 0.5  # healthy steps really command the valve
    # recovery: the healthy step after each fuzzed one is healthy ...
    assert (rec[:, 3] == FAULT_NONE).all()
    # ... and after a fault it is the first step of a fresh controller (ṗΔd = 0)
    fresh = CascadeController(traj, estimator=estimator)
    after_fault = np.flatnonzero(fault != FAULT_NONE)[:2000]
    assert after_fault.size == 2000
    for i in after_fault.tolist():
        fresh.reset()
        if observe is not None:
            observe(100.0)
        r = fresh.step(*healthy_l[i])
        assert (r.u_V, r.uc_V, r.fault) == (rec[i, 0], rec[i, 1], FAULT_NONE)


# ----------------------------------------------------------------------------- every family
def _fitted(family: str) -> object:
    """A baseline of ``family`` fitted to a smooth Stribeck-like friction curve."""
    rng = np.random.default_rng(7)
    v = rng.uniform(-0.4, 0.4, 4000)
    f = (250.0 + 100.0 * np.exp(-(v / 0.01) ** 2)) * np.tanh(v / 1e-3) + 1000.0 * v
    model = BASELINE_FAMILIES[family](decimate=1)
    return model.fit(v.reshape(-1, 1), f + rng.normal(0.0, 5.0, v.size))


class _Raising:
    """An estimator whose arithmetic fails on some inputs, as a user-written one may."""

    inputs = ("force", "velocity")

    def estimate(self, force_N: float, velocity_m_per_s: float) -> float:
        if velocity_m_per_s > 0.3:
            raise OverflowError("math range error")
        if velocity_m_per_s < -0.3:
            return math.log(-1.0)                      # ValueError: math domain error
        return 1e3 * velocity_m_per_s


class _Returning:
    """An estimator that returns NaN, None, text or a NumPy scalar depending on the force."""

    inputs = ("force", "velocity")

    def estimate(self, force_N: float, velocity_m_per_s: float) -> object:
        k = int(abs(force_N)) % 5 if math.isfinite(force_N) else 0
        return (math.nan, None, "12 N", np.float64(40.0), 25.0)[k]


def _network(inputs: tuple[str, ...]) -> NetworkEstimator:
    """A random network on ``inputs`` (every weight and scale positive), ±500 N output."""
    spec = NetSpec(inputs=inputs, hidden=(5,))
    w = np.abs(np.random.default_rng(len(inputs)).normal(0.0, 0.5, spec.n_flat)) + 0.1
    w[-1] = 500.0                                            # output scale [N]
    return NetworkEstimator.from_flat(spec, w)


FAMILIES = {
    **{f"baseline-{name}": (lambda name=name: _fitted(name)) for name in BASELINE_FAMILIES},
    "network-velocity,position": lambda: _network(("velocity", "position")),
    "network-force,velocity,position": lambda: _network(("force", "velocity", "position")),
    "network-velocity": lambda: _network(("velocity",)),
    "raising": _Raising,
    "returning": _Returning,
}


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_every_estimator_family_keeps_the_controller_promises(family: str) -> None:
    """Huge but finite measurements (±1e308) through a parametric curve overflowed in
    ``(v / vs) ** 2`` and raised; an estimator that raises or returns something that is not
    a finite number now gives 0 V with `FAULT_ESTIMATE`, a bad measurement `FAULT_MEASUREMENT`.
    """
    estimator = FAMILIES[family]()
    traj = paper_trajectory()
    ctl = CascadeController(traj, estimator=estimator)
    limits = dict(zip(LAW_PARAMS, ctl.law_params, strict=True))
    u_max = limits["u_max_V"]
    seed = 10 + sorted(FAMILIES).index(family)
    fuzz = _fuzz_vectors(seed, limits, N_FAMILY)
    healthy = _healthy_vectors(seed + 100, N_FAMILY, limits)
    bad = _bad_measurement(fuzz, limits)
    out = np.empty((N_FAMILY, 4))
    rec = np.empty((N_FAMILY, 4))
    step = ctl.step
    for i, (x, h) in enumerate(zip(fuzz.tolist(), healthy.tolist(), strict=True)):
        r = step(*x)
        out[i] = (r.u_V, r.uc_V, r.friction_estimate_N, r.fault)
        r = step(*h)
        rec[i] = (r.u_V, r.uc_V, r.friction_estimate_N, r.fault)
        assert isinstance(r.friction_estimate_N, float)
    assert np.isfinite(out).all() and np.isfinite(rec).all()
    assert (np.abs(out[:, :2]) <= u_max).all() and (np.abs(rec[:, :2]) <= u_max).all()
    fault = out[:, 3]
    assert (fault[bad] == FAULT_MEASUREMENT).all()
    assert (out[fault != FAULT_NONE, :2] == 0.0).all()
    assert (rec[fault != FAULT_NONE, :2] != 0.0).any()          # it recovers
    if family.startswith(("baseline", "network")):
        assert (fault[~bad] == FAULT_NONE).all()
        assert (rec[:, 3] == FAULT_NONE).all()
    else:                       # the misbehaving ones fault their bad estimates, only those
        assert (fault[~bad] == FAULT_ESTIMATE).any() and (fault[~bad] == FAULT_NONE).any()
        assert np.isin(rec[:, 3], (FAULT_NONE, FAULT_ESTIMATE)).all()


@pytest.mark.parametrize("family", ["stribeck", "lugre-static"])
@pytest.mark.parametrize("v", [1e308, -1e308, 1.7976931348623157e308, 1e200])
def test_parametric_curve_of_a_huge_velocity_does_not_raise(family: str, v: float) -> None:
    """The estimate itself is finite or ±inf for a huge velocity (no OverflowError), and
    the controller answers a huge measured velocity with the measurement fault."""
    model = _fitted(family)
    f = model.estimate(0.0, v)
    assert not math.isnan(f) and math.copysign(1.0, f) == math.copysign(1.0, v)
    ctl = CascadeController(paper_trajectory(), estimator=model)
    r = ctl.step(1.0, 0.0, v, 0.0)
    assert (r.u_V, r.uc_V, r.fault) == (0.0, 0.0, FAULT_MEASUREMENT)
