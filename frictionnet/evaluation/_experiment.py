"""The paper's closed-loop experiments on the simulated rig: CC, CCNN and oracle runs on the
paper trajectory (or a user's reference) with the same noise seed (docs/SPEC.md §3–4), on the
paper's rig or on one described by a rig file (`ExperimentSettings.from_rig`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from ..control import CascadeController, CascadeGains, OracleEstimator
from ..errors import ParameterError
from ..params import CylinderParams, ValveParams, check_positive
from ..rig import (
    LuGreFriction,
    Provenance,
    RigConfig,
    SensorParams,
    SimulationLog,
    StribeckFriction,
    simulate,
)
from ..trajectory import Trajectory, paper_trajectory
from ._metrics import tracking_metrics

__all__ = ["ExperimentSettings", "Comparison", "run_comparison", "run_one", "CONTROLLERS"]

#: The three controllers of every comparison: no compensation, network, true friction.
CONTROLLERS = ("cc", "ccnn", "oracle")


@dataclass(frozen=True)
class ExperimentSettings:
    """One closed-loop experiment on the simulated rig.

    Parameters
    ----------
    lambda_per_s : float
        Slotine–Li gain λ [1/s] (paper: 25, second experiment 30).
    ts_s : float
        Control (sample) period [s] (paper: 1e-3, second experiment 5e-4).
    kp_per_s : float
        Pressure-loop gain KP [1/s].
    kd_N_s_per_m : float
        Mechanical gain KD [N·s/m].
    amplitude_m : float
        Paper-trajectory plateau Y [m] (0.3 default, 0.1 the printed polynomial).
    seed : int
        Sensor-noise seed, shared by the CC, CCNN and oracle runs.
    cylinder : CylinderParams
        The rig's true parameters.
    controller_cylinder : CylinderParams or None
        The parameters the controller believes (``None``: the rig's; differ for a mismatch study).
    valve : ValveParams
        The rig's valve: dead zone, saturation and spool dynamics (``spool_order`` 0, the
        paper's ideal valve, by default). The controller compensates this valve's dead zone.
    friction : object
        The rig's friction model (LuGre with the defaults of docs/SPEC.md §2).
    sensors : SensorParams
        Sensor noise and filters.
    delay_samples : int
        Computation delay of the rig in whole samples (`frictionnet.rig.simulate`); 0, the
        paper's, by default.
    controller_valve : ValveParams or None
        The valve the controller believes (``None``: the rig's).
    guards : CascadeGains
        Where the controller's other `CascadeGains` fields come from (lc_V, eps_p_Pa, the
        fault guards); its KP, KD, λ and ts are replaced by the fields above.
    reference : Trajectory or SampledTrajectory or None
        The desired trajectory (``None``: the paper trajectory with ``amplitude_m``).
    provenance : Provenance or None
        Which rig parameters were identified and which assumed (for the report).
    rig_source : str or None
        The rig file these settings came from (for the report; None: built in code).
    """

    lambda_per_s: float = 25.0
    ts_s: float = 1e-3
    kp_per_s: float = 500.0
    kd_N_s_per_m: float = 11000.0
    amplitude_m: float = 0.3
    seed: int = 0
    cylinder: CylinderParams = field(default_factory=CylinderParams)
    controller_cylinder: CylinderParams | None = None
    valve: ValveParams = field(default_factory=ValveParams)
    friction: Any = field(default_factory=LuGreFriction)
    sensors: SensorParams = field(default_factory=SensorParams)
    delay_samples: int = 0
    controller_valve: ValveParams | None = None
    guards: CascadeGains = field(default_factory=CascadeGains)
    reference: Any = None
    provenance: Provenance | None = None
    rig_source: str | None = None

    def __post_init__(self) -> None:
        d = self.delay_samples
        if isinstance(d, bool) or not isinstance(d, int) or d < 0:
            raise ParameterError("ExperimentSettings.delay_samples",
                                 f"must be an integer ≥ 0, got {d!r}")
        check_positive(self, "lambda_per_s", "ts_s", "kp_per_s", "kd_N_s_per_m", "amplitude_m")
        if self.reference is not None and not (callable(self.reference)
                                               and hasattr(self.reference, "sample")):
            raise ParameterError("ExperimentSettings.reference",
                                 "must be a Trajectory or SampledTrajectory")

    @classmethod
    def from_rig(cls, rig: RigConfig, *, amplitude_m: float = 0.3, seed: int = 0,
                 reference: Any = None, rig_source: str | None = None) -> ExperimentSettings:
        """The experiment on the rig of a rig file (its gains, beliefs, delay and sensors).

        ``ExperimentSettings.from_rig(paper_rig())`` equals ``ExperimentSettings()``.

        Parameters
        ----------
        rig : RigConfig
            The actuator, its sensors and its controller.
        amplitude_m : float
            Paper-trajectory plateau Y [m] (used when ``reference`` is None).
        seed : int
            Sensor-noise seed.
        reference : Trajectory or SampledTrajectory, optional
            The desired trajectory (default: the paper trajectory).
        rig_source : str, optional
            The rig file's name, for the report.
        """
        if not isinstance(rig, RigConfig):
            raise ParameterError("rig", f"expected RigConfig, got {type(rig).__name__}")
        g = rig.gains
        return cls(lambda_per_s=g.lambda_per_s, ts_s=g.ts_s, kp_per_s=g.kp_per_s,
                   kd_N_s_per_m=g.kd_N_s_per_m, amplitude_m=amplitude_m, seed=seed,
                   cylinder=rig.cylinder, controller_cylinder=rig.controller_cylinder,
                   valve=rig.valve, friction=rig.friction, sensors=rig.sensors,
                   controller_valve=rig.controller_valve, delay_samples=rig.delay_samples,
                   guards=g, reference=reference, provenance=rig.provenance,
                   rig_source=rig_source)

    @property
    def rig(self) -> RigConfig:
        """These settings as a `RigConfig` (friction must be LuGre or Stribeck)."""
        if not isinstance(self.friction, LuGreFriction | StribeckFriction):
            raise ParameterError("ExperimentSettings.friction",
                                 f"a rig file holds LuGre or Stribeck friction, not "
                                 f"{type(self.friction).__name__}")
        return RigConfig(cylinder=self.cylinder, valve=self.valve, friction=self.friction,
                         sensors=self.sensors, gains=self.gains,
                         delay_samples=self.delay_samples,
                         controller_cylinder=self.controller_cylinder,
                         controller_valve=self.controller_valve, provenance=self.provenance)

    @property
    def trajectory(self) -> Trajectory:
        """The desired trajectory: ``reference``, else the paper trajectory with this amplitude."""
        if self.reference is not None:
            return self.reference
        return paper_trajectory(self.amplitude_m)

    @property
    def gains(self) -> CascadeGains:
        """The controller gains of this experiment (``guards`` with KP, KD, λ, ts set)."""
        return self.guards.with_(kp_per_s=self.kp_per_s, kd_N_s_per_m=self.kd_N_s_per_m,
                                 lambda_per_s=self.lambda_per_s, ts_s=self.ts_s)

    def replace(self, **changes: Any) -> ExperimentSettings:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Settings for the JSON report."""
        fr = self.friction
        return {
            "lambda_per_s": self.lambda_per_s,
            "ts_s": self.ts_s,
            "kp_per_s": self.kp_per_s,
            "kd_N_s_per_m": self.kd_N_s_per_m,
            "amplitude_m": self.amplitude_m,
            "seed": self.seed,
            "trajectory": self.trajectory.name,
            "rig": self.cylinder.to_dict(),
            "controller_rig": (self.controller_cylinder or self.cylinder).to_dict(),
            "valve": self.valve.to_dict(),
            "friction": {"model": type(fr).__name__, **dataclasses.asdict(fr)}
            if dataclasses.is_dataclass(fr) else {"model": type(fr).__name__},
            "sensors": dataclasses.asdict(self.sensors),
            "delay_samples": self.delay_samples,
            "rig_file": self.rig_source,
            "rig_config": self.rig.to_dict()
            if isinstance(fr, LuGreFriction | StribeckFriction) else None,
        }


@dataclass(frozen=True)
class Comparison:
    """CC / CCNN / oracle runs of one experiment.

    Attributes
    ----------
    settings : ExperimentSettings
    logs : Mapping[str, SimulationLog]
        One log per controller name in ``CONTROLLERS`` that was run.
    metrics : Mapping[str, dict]
        `tracking_metrics` of each log.
    """

    settings: ExperimentSettings
    logs: Mapping[str, SimulationLog]
    metrics: Mapping[str, dict]

    def ratio(self, num: str = "ccnn", den: str = "cc", key: str = "rms_error_m") -> float:
        """Ratio of one metric between two runs, e.g. CCNN RMS / CC RMS."""
        return self.metrics[num][key] / self.metrics[den][key]

    def to_dict(self) -> dict[str, Any]:
        """The ``evaluate --json`` layout: one entry per run plus ``settings``."""
        out: dict[str, Any] = {name: dict(m) for name, m in self.metrics.items()}
        out["settings"] = self.settings.to_dict()
        return out


def _controller(kind: str, settings: ExperimentSettings, estimator: Any) -> CascadeController:
    if kind == "cc":
        est = None
    elif kind == "ccnn":
        est = estimator
    elif kind == "oracle":
        est = OracleEstimator()
    else:
        raise ParameterError("controller", f"expected one of {CONTROLLERS}, got {kind!r}")
    return CascadeController(
        settings.trajectory,
        cylinder=settings.controller_cylinder or settings.cylinder,
        valve=settings.controller_valve or settings.valve,
        gains=settings.gains,
        estimator=est,
    )


def run_one(kind: str, settings: ExperimentSettings, estimator: Any = None) -> SimulationLog:
    """Run one controller (``"cc"``, ``"ccnn"`` or ``"oracle"``) on the settings' trajectory."""
    controller = _controller(kind, settings, estimator)
    return simulate(
        controller,
        settings.trajectory,
        cylinder=settings.cylinder,
        valve=settings.valve,
        friction=settings.friction,
        sensors=settings.sensors,
        ts_s=settings.ts_s,
        seed=settings.seed,
        delay_samples=settings.delay_samples,
    )


def run_comparison(
    estimator: Any,
    settings: ExperimentSettings | None = None,
    *,
    controllers: tuple[str, ...] = CONTROLLERS,
) -> Comparison:
    """Run CC, CCNN (with ``estimator``) and the oracle with the same noise seed.

    Parameters
    ----------
    estimator : FrictionEstimator or None
        The friction estimate for CCNN (a `NetworkEstimator`, a baseline, ...). With ``None``
        the ``"ccnn"`` run is skipped.
    settings : ExperimentSettings, optional
        Defaults to the paper's first experiment (λ = 25 1/s, ts = 1 ms).
    controllers : tuple of str
        Which runs to do.

    Returns
    -------
    Comparison
    """
    settings = settings or ExperimentSettings()
    kinds = tuple(k for k in controllers if not (k == "ccnn" and estimator is None))
    logs = {k: run_one(k, settings, estimator) for k in kinds}
    metrics = {k: tracking_metrics(log.frame, settings.trajectory) for k, log in logs.items()}
    return Comparison(settings=settings, logs=logs, metrics=metrics)
