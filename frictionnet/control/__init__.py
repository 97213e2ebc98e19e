"""The paper's cascade controller (SPEC §3) with friction feed-forward, NumPy only (never
torch, numba, pandas or matplotlib), so it can run inside a real-time loop; the simulated rig
compiles the same scalar law functions with numba.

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
KernelSpec, ESTIMATOR_MODES
    What a compiled closed loop needs: law parameters, dead zone, reference, feed-forward.
cascade_law, cascade_step, deadzone_compensation, valve_deadzone, LAW_PARAMS
    The pure scalar law (Eq. 5–9), one control period, Eq. 23 and the valve's dead zone;
    ``LAW_PARAMS`` names the ``params`` tuple.
compensate_deadzone, apply_valve_deadzone
    Array versions of the dead-zone compensation (Eq. 23) and of the valve dead zone.
StabilityReport, stability_report, RADIUS_UNIT
    Lyapunov analysis of Eq. 14–22: Eq. 20 condition, λmin(N2), residual-set radius (and
    its unit: the SI norm of the mixed-unit error vector).
FAULT_NONE, FAULT_MEASUREMENT, FAULT_ESTIMATE
    Values of ``ControlOutput.fault``.
"""

from __future__ import annotations

from ..estimators import FrictionEstimator, OracleEstimator
from ._controller import CascadeController, ControlOutput
from ._deadzone import apply_valve_deadzone, compensate_deadzone
from ._gains import CascadeGains
from ._kernel_spec import ESTIMATOR_MODES, KernelSpec
from ._law import (
    FAULT_ESTIMATE,
    FAULT_MEASUREMENT,
    FAULT_NONE,
    LAW_PARAMS,
    cascade_law,
    cascade_step,
    deadzone_compensation,
    valve_deadzone,
)
from ._stability import RADIUS_UNIT, StabilityReport, stability_report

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
    "RADIUS_UNIT",
    "KernelSpec",
    "ESTIMATOR_MODES",
    "cascade_law",
    "cascade_step",
    "deadzone_compensation",
    "valve_deadzone",
    "LAW_PARAMS",
    "FAULT_NONE",
    "FAULT_MEASUREMENT",
    "FAULT_ESTIMATE",
]
