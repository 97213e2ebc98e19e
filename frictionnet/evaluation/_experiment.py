"""The paper's closed-loop experiment on a simulated rig: CC, CCNN and oracle runs of one
`RigConfig` on one trajectory with the same noise seed (docs/SPEC.md §3–4).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..control import OracleEstimator
from ..errors import ParameterError
from ..params import check_positive
from ..rig import RigConfig, SimulationLog, simulate
from ..trajectory import Trajectory, paper_trajectory
from ._metrics import tracking_metrics

__all__ = ["ExperimentSettings", "Comparison", "run_comparison", "run_one", "CONTROLLERS"]

#: The three controllers of every comparison: no compensation, network, true friction.
CONTROLLERS = ("cc", "ccnn", "oracle")


@dataclass(frozen=True)
class ExperimentSettings:
    """What an experiment runs on a rig: the desired trajectory and the noise seed.

    The rig itself (plant, sensors, gains, control period, beliefs, delay) is a
    `frictionnet.rig.RigConfig`, given beside these settings.

    Parameters
    ----------
    amplitude_m : float
        Paper-trajectory plateau Y [m] (0.3 default, 0.1 the printed polynomial); used when
        ``reference`` is None.
    seed : int
        Sensor-noise seed, shared by the CC, CCNN and oracle runs.
    reference : Trajectory or SampledTrajectory or None
        The desired trajectory (``None``: the paper trajectory with ``amplitude_m``); it
        sets the duration of the runs.
    """

    amplitude_m: float = 0.3
    seed: int = 0
    reference: Any = None

    def __post_init__(self) -> None:
        check_positive(self, "amplitude_m")
        s = self.seed
        if isinstance(s, bool) or not isinstance(s, int) or s < 0:
            raise ParameterError("ExperimentSettings.seed",
                                 f"must be a non-negative integer, got {s!r}")
        if self.reference is not None and not (callable(self.reference)
                                               and hasattr(self.reference, "sample")):
            raise ParameterError("ExperimentSettings.reference",
                                 "must be a Trajectory or SampledTrajectory")

    @property
    def trajectory(self) -> Trajectory:
        """The desired trajectory: ``reference``, else the paper trajectory with this amplitude."""
        if self.reference is not None:
            return self.reference
        return paper_trajectory(self.amplitude_m)

    @property
    def duration_s(self) -> float:
        """Length of each run [s] (the trajectory's)."""
        return float(self.trajectory.duration_s)

    def replace(self, **changes: Any) -> ExperimentSettings:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Settings for the JSON report."""
        return {"amplitude_m": self.amplitude_m, "seed": self.seed,
                "trajectory": self.trajectory.name, "duration_s": self.duration_s}


def _rig_summary(rig: RigConfig) -> dict[str, Any]:
    """The rig of an experiment for the JSON report: gains, plant, beliefs and the rig file
    layout (``rig_config``, None for a friction model a rig file cannot hold).
    """
    g, fr = rig.gains, rig.friction
    return {
        "lambda_per_s": g.lambda_per_s,
        "ts_s": g.ts_s,
        "kp_per_s": g.kp_per_s,
        "kd_N_s_per_m": g.kd_N_s_per_m,
        "rig": rig.cylinder.to_dict(),
        "controller_rig": rig.believed_cylinder.to_dict(),
        "valve": rig.valve.to_dict(),
        "friction": {"model": type(fr).__name__, **dataclasses.asdict(fr)}
        if dataclasses.is_dataclass(fr) else {"model": type(fr).__name__},
        "sensors": dataclasses.asdict(rig.sensors),
        "delay_samples": rig.delay_samples,
        "rig_config": rig.to_dict() if rig.savable else None,
    }


@dataclass(frozen=True)
class Comparison:
    """CC / CCNN / oracle runs of one experiment.

    Attributes
    ----------
    rig : RigConfig
        The rig the runs used.
    settings : ExperimentSettings
        The trajectory and seed.
    logs : Mapping[str, SimulationLog]
        One log per controller name in ``CONTROLLERS`` that was run.
    metrics : Mapping[str, dict]
        `tracking_metrics` of each log.
    """

    rig: RigConfig
    settings: ExperimentSettings
    logs: Mapping[str, SimulationLog]
    metrics: Mapping[str, dict]

    def ratio(self, num: str = "ccnn", den: str = "cc", key: str = "rms_error_m") -> float:
        """Ratio of one metric between two runs, e.g. CCNN RMS / CC RMS."""
        return self.metrics[num][key] / self.metrics[den][key]

    def to_dict(self) -> dict[str, Any]:
        """The ``evaluate --json`` layout: one entry per run plus ``settings`` (the
        experiment's and the rig's, `_rig_summary`).
        """
        out: dict[str, Any] = {name: dict(m) for name, m in self.metrics.items()}
        s = _rig_summary(self.rig)
        gains = {k: s.pop(k) for k in ("lambda_per_s", "ts_s", "kp_per_s", "kd_N_s_per_m")}
        out["settings"] = {**gains, **self.settings.to_dict(), **s}
        return out


def _estimator(kind: str, estimator: Any) -> Any:
    if kind == "cc":
        return None
    if kind == "ccnn":
        return estimator
    if kind == "oracle":
        return OracleEstimator()
    raise ParameterError("controller", f"expected one of {CONTROLLERS}, got {kind!r}")


def run_one(rig: RigConfig, kind: str, settings: ExperimentSettings | None = None,
            estimator: Any = None) -> SimulationLog:
    """Run one controller on ``rig`` along the settings' trajectory.

    Parameters
    ----------
    rig : RigConfig
        The rig and its controller (gains, beliefs, delay).
    kind : {"cc", "ccnn", "oracle"}
        No compensation, ``estimator``'s friction feed-forward, or the true friction.
    settings : ExperimentSettings, optional
        Trajectory and seed (default: the paper trajectory, seed 0).
    estimator : FrictionEstimator, optional
        The CCNN friction estimate.

    Returns
    -------
    SimulationLog
    """
    settings = settings or ExperimentSettings()
    return simulate(rig, settings.trajectory, estimator=_estimator(kind, estimator),
                    seed=settings.seed)


def run_comparison(
    rig: RigConfig,
    estimator: Any,
    settings: ExperimentSettings | None = None,
    *,
    controllers: tuple[str, ...] = CONTROLLERS,
) -> Comparison:
    """Run CC, CCNN (with ``estimator``) and the oracle on ``rig`` with the same noise seed.

    Parameters
    ----------
    rig : RigConfig
        The rig and its controller (`paper_rig` for the paper's first experiment; its
        second is ``paper_rig().with_gains(lambda_per_s=30.0, ts_s=5e-4)``).
    estimator : FrictionEstimator or None
        The friction estimate for CCNN (a `NetworkEstimator`, a baseline, ...). With ``None``
        the ``"ccnn"`` run is skipped.
    settings : ExperimentSettings, optional
        Trajectory and seed (default: the paper trajectory, Y = 0.3 m, seed 0).
    controllers : tuple of str
        Which runs to do.

    Returns
    -------
    Comparison
    """
    if not isinstance(rig, RigConfig):
        raise ParameterError("rig", f"expected RigConfig, got {type(rig).__name__}")
    settings = settings or ExperimentSettings()
    kinds = tuple(k for k in controllers if not (k == "ccnn" and estimator is None))
    logs = {k: run_one(rig, k, settings, estimator) for k in kinds}
    metrics = {k: tracking_metrics(log.frame, settings.trajectory) for k, log in logs.items()}
    return Comparison(rig=rig, settings=settings, logs=logs, metrics=metrics)
