"""The paper's cascade controller (SPEC §3) with friction feed-forward, NumPy only.

The control law itself lives in pure scalar functions (`_law`) that the real-time
`CascadeController` calls with Python floats and the simulated rig compiles with numba;
this package never imports torch, numba, pandas or matplotlib, so it can run inside a
real-time loop.

Public API
----------
CascadeGains
    Gains (KP, KD, λ), control period and guards; paper values as defaults.
CascadeController
    ``step(t_s, y_m, v_m_per_s, p_delta_Pa) -> ControlOutput``, ``reset()``.
ControlOutput
    NamedTuple (u_V, uc_V, p_delta_d_Pa, friction_estimate_N, fault).
FrictionEstimator
    Protocol of a friction estimator (``estimate``, ``estimate_array``).
OracleEstimator
    Feeds the simulator's true friction (upper bound of compensation).
compensate_deadzone, apply_valve_deadzone
    Array versions of the dead-zone compensation (Eq. 23) and of the valve dead zone.
StabilityReport, stability_report
    Lyapunov analysis of Eq. 14–22: Eq. 20 condition, λmin(N2), residual-set radius.
FAULT_NONE, FAULT_MEASUREMENT, FAULT_ESTIMATE
    Values of ``ControlOutput.fault``.
"""

from __future__ import annotations

from ..estimators import FrictionEstimator, OracleEstimator
from ._controller import CascadeController, ControlOutput
from ._deadzone import apply_valve_deadzone, compensate_deadzone
from ._gains import CascadeGains
from ._law import FAULT_ESTIMATE, FAULT_MEASUREMENT, FAULT_NONE, LAW_PARAMS
from ._stability import StabilityReport, stability_report

__all__ = [
    "CascadeGains",
    "CascadeController",
    "ControlOutput",
    "FrictionEstimator",
    "OracleEstimator",
    "compensate_deadzone",
    "apply_valve_deadzone",
    "StabilityReport",
    "stability_report",
    "LAW_PARAMS",
    "FAULT_NONE",
    "FAULT_MEASUREMENT",
    "FAULT_ESTIMATE",
]
