"""The cascade controller (SPEC §3, Eq. 5–9 and 23) as a pure-Python real-time object."""

from __future__ import annotations

import math
from typing import Any, NamedTuple

from ..estimators import FrictionEstimator
from ..params import CylinderParams, ValveParams
from ..trajectory import Trajectory
from ._gains import CascadeGains, _law_params
from ._kernel_spec import KernelSpec, network_description
from ._law import FAULT_MEASUREMENT, LAW_PARAMS, cascade_step

__all__ = ["ControlOutput", "CascadeController"]


class ControlOutput(NamedTuple):
    """Result of one control step.

    Attributes
    ----------
    u_V : float
        Command of the cascade law, saturated to ±u_max [V] (0 V on a fault).
    uc_V : float
        Command sent to the valve after dead-zone compensation and saturation [V].
    p_delta_d_Pa : float
        Desired load pressure pΔd of this step [Pa] (previous value on a fault).
    friction_estimate_N : float
        Friction estimate F̂A used in Eq. 7 [N] (0 without estimator, or if the estimator
        returned a non-finite value).
    fault : int
        0 healthy; 1 bad measurement (NaN/inf/out of range); 2 non-finite friction
        estimate. The command is 0 V whenever ``fault`` is non-zero.
    """

    u_V: float
    uc_V: float
    p_delta_d_Pa: float
    friction_estimate_N: float
    fault: int


_NAN = math.nan
#: ``ControlOutput(*values)`` without the generated ``__new__`` in between (the hot path)
_new_output = tuple.__new__


def _as_float(value: Any) -> float:
    """An estimator's return value as a Python float (NaN if it is not a number)."""
    try:
        return float(value)
    except Exception:  # noqa: BLE001 - anything that is not a number is a faulted estimate
        return _NAN


def _input_codes(estimator: Any) -> tuple[int, ...] | None:
    """The estimator's input codes (0 force, 1 velocity, 2 position), None if it names none."""
    codes = getattr(estimator, "input_codes", None)
    if codes is None:
        codes = getattr(getattr(estimator, "spec", None), "input_codes", None)
    return None if codes is None else tuple(int(c) for c in codes)


class CascadeController:
    """Cascade position controller of a hydraulic cylinder with friction feed-forward.

    Each `step` evaluates the desired trajectory, asks the estimator (if any) for F̂A from the
    measured hydraulic force A·pΔ and velocity (or, for an estimator whose ``input_codes`` /
    ``spec`` name other inputs, those inputs in the spec's order through
    ``estimate_vector``: force A·pΔ [N], velocity [m/s], position [m]), and runs the pure
    period `cascade_step` (law, fault rule, dead-zone compensation — the function the
    simulated rig compiles with numba). Plain Python floats throughout, NumPy is not
    touched. `kernel_spec` describes the controller for such a compiled loop.

    Parameters
    ----------
    trajectory : Trajectory
        Desired trajectory; ``trajectory(t_s)`` gives (yd [m], ẏd [m/s], ÿd [m/s²]).
    cylinder : CylinderParams
        Cylinder and valve-flow parameters the law inverts.
    valve : ValveParams
        Dead-zone edges and saturation of the valve card.
    gains : CascadeGains
        Gains, control period and guards.
    estimator : FrictionEstimator or None
        Friction feed-forward: None gives the plain cascade controller (CC, F̂A = 0); a
        `NetworkEstimator` gives CCNN; an `OracleEstimator` feeds the true friction.

    Notes
    -----
    State: pΔd of the previous step (for ṗΔd) and a first-step flag. ṗΔd is 0 on the first
    step after `reset` and on the first healthy step after a faulted one (a fault keeps the
    command at 0 V and the previous pΔd, so a difference across it would be meaningless).
    """

    def __init__(
        self,
        trajectory: Trajectory,
        *,
        cylinder: CylinderParams = CylinderParams(),  # noqa: B008 (frozen, immutable)
        valve: ValveParams = ValveParams(),  # noqa: B008
        gains: CascadeGains = CascadeGains(),  # noqa: B008
        estimator: FrictionEstimator | None = None,
    ) -> None:
        from ..errors import ParameterError

        if not callable(trajectory):
            raise ParameterError("trajectory", "must be callable as trajectory(t_s)")
        if estimator is not None and not callable(getattr(estimator, "estimate", None)):
            raise ParameterError("estimator", "must have estimate(force_N, velocity_m_per_s)")
        self._trajectory = trajectory
        self._cylinder = cylinder
        self._valve = valve
        self._gains = gains
        self._estimator = estimator
        self._params = _law_params(cylinder, valve, gains)
        self._deadzone = (float(valve.ce_V), float(valve.cd_V), float(gains.lc_V),
                          float(valve.u_max_V))
        self._area = float(cylinder.area_m2)
        self._estimate = None if estimator is None else estimator.estimate
        codes = _input_codes(estimator)
        # None: the two-argument call estimate(force_N, velocity_m_per_s) of the paper's net;
        # other inputs go in the spec's order to estimate_vector (or estimate(*x))
        self._codes = None if codes is None or codes == (0, 1) else codes
        if self._codes is not None:
            self._estimate = getattr(estimator, "estimate_vector", None)
            if not callable(self._estimate):
                est_fn = estimator.estimate
                self._estimate = lambda x: est_fn(*x)
        self._p_delta_d_prev = 0.0
        self._first = True

    # -- read-only views --------------------------------------------------------------
    @property
    def trajectory(self) -> Trajectory:
        """The desired trajectory."""
        return self._trajectory

    @property
    def estimator(self) -> FrictionEstimator | None:
        """The friction estimator (None for plain CC)."""
        return self._estimator

    @property
    def cylinder(self) -> CylinderParams:
        """Cylinder parameters used by the law."""
        return self._cylinder

    @property
    def valve(self) -> ValveParams:
        """Valve dead zone and saturation."""
        return self._valve

    @property
    def gains(self) -> CascadeGains:
        """Controller gains and guards."""
        return self._gains

    @property
    def law_params(self) -> tuple[float, ...]:
        """The ``params`` tuple of `cascade_law`, in ``LAW_PARAMS`` order."""
        return self._params

    @property
    def deadzone_params(self) -> tuple[float, float, float, float]:
        """(ce [V], cd [V], lc [V], u_max [V]) for `deadzone_compensation`."""
        return self._deadzone

    @property
    def estimator_kind(self) -> str:
        """"none" (CC), "oracle", "network" (has ``flat_weights``), or ``kind``/class name."""
        est = self._estimator
        if est is None:
            return "none"
        kind = getattr(est, "kind", None)
        if isinstance(kind, str):
            return kind
        if getattr(est, "flat_weights", None) is not None:
            return "network"
        return type(est).__name__

    # -- real-time interface -------------------------------------------------------------
    def reset(self) -> None:
        """Back to the initial state (and reset the estimator if it has ``reset()``)."""
        self._p_delta_d_prev = 0.0
        self._first = True
        reset = getattr(self._estimator, "reset", None)
        if callable(reset):
            reset()

    def step(self, t_s: float, y_m: float, v_m_per_s: float,
             p_delta_Pa: float) -> ControlOutput:
        """One control step.

        Parameters
        ----------
        t_s : float
            Time [s] (the trajectory is evaluated there).
        y_m : float
            Measured position [m] from mid-stroke.
        v_m_per_s : float
            Measured (or differentiated) velocity [m/s].
        p_delta_Pa : float
            Measured (filtered) load pressure pa − pb [Pa].

        Returns
        -------
        ControlOutput
            Always finite; u_V and uc_V within ±u_max. A bad input gives 0 V and a fault code;
            an estimator that raises (an overflow on a huge but finite input, say) or returns
            something that is not a finite number gives 0 V and `FAULT_ESTIMATE`. Never
            raises.
        """
        if t_s != t_s:  # NaN time: the trajectory cannot be evaluated
            self._first = True
            return _new_output(ControlOutput, (0.0, 0.0, self._p_delta_d_prev, 0.0,
                                               FAULT_MEASUREMENT))
        yd, vd, ad = self._trajectory(t_s)
        estimate = self._estimate
        if estimate is None:
            f_hat = 0.0
        else:
            try:
                if self._codes is None:
                    f_hat = estimate(self._area * p_delta_Pa, v_m_per_s)
                else:
                    signals = (self._area * p_delta_Pa, v_m_per_s, y_m)
                    f_hat = estimate([signals[c] for c in self._codes])
            except Exception:  # noqa: BLE001 - an estimator that fails is a faulted estimate
                f_hat = _NAN
            if f_hat.__class__ is not float:
                f_hat = _as_float(f_hat)
        u, uc, p_dd, self._first, fault = cascade_step(
            yd, vd, ad, y_m, v_m_per_s, p_delta_Pa, self._p_delta_d_prev, self._first, f_hat,
            self._params, self._deadzone)
        self._p_delta_d_prev = p_dd
        if fault and f_hat - f_hat != 0.0:     # not finite: reported as 0
            f_hat = 0.0
        return _new_output(ControlOutput, (u, uc, p_dd, f_hat, fault))

    def kernel_spec(self) -> KernelSpec | None:
        """Describe the controller for a compiled closed loop (None if it cannot be).

        None when the estimator is neither absent, the oracle (``kind == "oracle"`` with
        ``observe_truth``) nor a network (`network_description`): the caller then runs
        `step` in Python.
        """
        est = self._estimator
        common = {"trajectory": self._trajectory, "law_params": self._params,
                  "deadzone": self._deadzone}
        if est is None:
            return KernelSpec(**common, estimator="none")
        if getattr(est, "kind", None) == "oracle" and callable(getattr(est, "observe_truth",
                                                                        None)):
            return KernelSpec(**common, estimator="oracle")
        net = network_description(est)
        if net is None:
            return None
        w, arch, codes = net
        return KernelSpec(**common, estimator="network", weights=w, arch=arch,
                          input_codes=codes)

    def metadata(self) -> dict[str, Any]:
        """Settings for log metadata: type, gains, estimator, dead zone and law parameters."""
        est = self._estimator
        est_meta: dict[str, Any] = {"kind": self.estimator_kind}
        for attr in ("metadata", "to_dict"):  # an estimator's own description, if any
            fn = getattr(est, attr, None)
            if callable(fn):
                extra = fn()
                if isinstance(extra, dict):
                    est_meta.update(extra)
                break
        variant = {"none": "cc", "oracle": "oracle", "network": "ccnn"}.get(
            self.estimator_kind, "custom")
        ce, cd, lc, u_max = self._deadzone
        return {
            "type": "cascade",
            "variant": variant,
            "gains": self._gains.to_dict(),
            "estimator": est_meta,
            "deadzone": {"ce_V": ce, "cd_V": cd, "lc_V": lc, "u_max_V": u_max},
            "law_params": dict(zip(LAW_PARAMS, self._params, strict=True)),
            "trajectory": getattr(self._trajectory, "name", type(self._trajectory).__name__),
        }

    def __repr__(self) -> str:
        g = self._gains
        return (f"CascadeController(kp={g.kp_per_s} 1/s, kd={g.kd_N_s_per_m} N·s/m, "
                f"lambda={g.lambda_per_s} 1/s, ts={g.ts_s} s, estimator={self.estimator_kind})")
