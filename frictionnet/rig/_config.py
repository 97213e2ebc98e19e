"""`RigConfig`: one actuator, its sensors and its controller — the rig object that
`simulate`, the experiments, identification and the command line pass around.

Reading and writing it as a TOML rig file is `frictionnet.rig._rigfile`'s job.
"""

from __future__ import annotations

import dataclasses
import inspect
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from ..control import CascadeController, CascadeGains
from ..errors import ParameterError
from ..params import CylinderParams, ValveParams
from ._friction import LuGreFriction, StribeckFriction
from ._sensors import SensorParams

__all__ = ["RigConfig", "Provenance", "paper_rig", "RIG_FORMAT_VERSION", "FRICTION_MODELS",
           "MAX_DELAY_SAMPLES"]

#: Version of the rig-file layout (top-level key ``format_version``).
RIG_FORMAT_VERSION = 1
#: ``[friction] model`` value -> friction dataclass (the models a rig file can hold).
FRICTION_MODELS: dict[str, type] = {"lugre": LuGreFriction, "stribeck": StribeckFriction}
#: Largest accepted computation delay [control periods].
MAX_DELAY_SAMPLES = 1000


@dataclass(frozen=True)
class Provenance:
    """Where a rig file's values come from (the ``[identification]`` table).

    Parameters
    ----------
    identified : tuple of str
        Parameters estimated from data, as ``"table.key"`` (``"cylinder.mass_kg"``).
    assumed : tuple of str
        Parameters kept from the starting file or a datasheet (not estimated).
    source : str
        What they were identified from (a log file name, a note).
    std : mapping of str to float
        Standard deviation of identified parameters, ``"table.key"`` -> σ in the
        parameter's own unit.
    """

    identified: tuple[str, ...] = ()
    assumed: tuple[str, ...] = ()
    source: str = ""
    std: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "identified", tuple(str(v) for v in self.identified))
        object.__setattr__(self, "assumed", tuple(str(v) for v in self.assumed))
        object.__setattr__(self, "std", {str(k): float(v) for k, v in dict(self.std).items()})
        known = set(_parameter_names())
        for group in ("identified", "assumed"):
            for name in getattr(self, group):
                if name not in known:
                    raise ParameterError(f"identification.{group}",
                                         f"{name!r} is not a rig parameter (table.key)")
        both = set(self.identified) & set(self.assumed)
        if both:
            raise ParameterError("identification.assumed",
                                 f"{sorted(both)[0]!r} is also listed as identified")
        for name, sigma in self.std.items():
            if name not in known:
                raise ParameterError("identification.std",
                                     f"{name!r} is not a rig parameter (table.key)")
            if not (math.isfinite(sigma) and sigma >= 0):
                raise ParameterError(f"identification.std.{name}",
                                     f"must be finite and ≥ 0, got {sigma}")

    def to_dict(self) -> dict[str, Any]:
        """The ``[identification]`` table (empty entries left out)."""
        out: dict[str, Any] = {"identified": list(self.identified),
                               "assumed": list(self.assumed)}
        if self.source:
            out["source"] = self.source
        if self.std:
            out["std"] = dict(self.std)
        return out


@dataclass(frozen=True)
class RigConfig:
    """One actuator, its sensors and its controller: what a simulation runs on.

    The defaults are the paper's rig (`paper_rig`). A rig file (`load_rig`, `save_rig`)
    holds exactly these fields.

    Parameters
    ----------
    cylinder : CylinderParams
        The rig's true cylinder and valve-flow parameters.
    valve : ValveParams
        The rig's valve dead zone, saturation and (optional) spool dynamics.
    friction : LuGreFriction, StribeckFriction or FrictionModel
        The rig's friction. A rig file holds LuGre or Stribeck friction; a model of your
        own (`frictionnet.rig.FrictionModel`) simulates but cannot be saved.
    sensors : SensorParams
        Sensor noise, quantisation and filters.
    gains : CascadeGains
        The controller's gains, control period ts [s] (the simulation's sample period)
        and guards.
    delay_samples : int
        Computation delay of the controller [whole control periods, ≥ 0]: the command
        computed from sample k reaches the valve at sample k + delay_samples (paper: 0).
    controller_cylinder : CylinderParams or None
        What the controller believes about the cylinder, when it differs from ``cylinder``
        (None: the controller knows the rig; a value equal to ``cylinder`` becomes None).
    controller_valve : ValveParams or None
        The same for the valve (dead-zone edges and saturation the compensation uses).
    provenance : Provenance or None
        Which parameters were identified and which assumed (None: not recorded).

    Examples
    --------
    >>> rig = paper_rig()
    >>> rig.with_gains(lambda_per_s=30.0, ts_s=5e-4).ts_s    # the paper's second experiment
    0.0005
    """

    cylinder: CylinderParams = field(default_factory=CylinderParams)
    valve: ValveParams = field(default_factory=ValveParams)
    friction: Any = field(default_factory=LuGreFriction)
    sensors: SensorParams = field(default_factory=SensorParams)
    gains: CascadeGains = field(default_factory=CascadeGains)
    delay_samples: int = 0
    controller_cylinder: CylinderParams | None = None
    controller_valve: ValveParams | None = None
    provenance: Provenance | None = None

    def __post_init__(self) -> None:
        expected = (("cylinder", CylinderParams), ("valve", ValveParams),
                    ("sensors", SensorParams), ("gains", CascadeGains),
                    ("controller_cylinder", (CylinderParams, type(None))),
                    ("controller_valve", (ValveParams, type(None))),
                    ("provenance", (Provenance, type(None))))
        for name, cls in expected:
            if not isinstance(getattr(self, name), cls):
                raise ParameterError(f"RigConfig.{name}",
                                     f"wrong type {type(getattr(self, name)).__name__}")
        _check_friction(self.friction)
        d = self.delay_samples
        if isinstance(d, bool) or not isinstance(d, int | np.integer) \
                or not 0 <= d <= MAX_DELAY_SAMPLES:
            raise ParameterError("RigConfig.delay_samples",
                                 f"must be an integer in [0, {MAX_DELAY_SAMPLES}], got {d!r}")
        object.__setattr__(self, "delay_samples", int(d))
        if self.controller_cylinder == self.cylinder:
            object.__setattr__(self, "controller_cylinder", None)
        if self.controller_valve == self.valve:
            object.__setattr__(self, "controller_valve", None)

    # -- what the controller uses -------------------------------------------------------
    @property
    def believed_cylinder(self) -> CylinderParams:
        """The cylinder parameters the controller uses (``controller_cylinder`` or the rig's)."""
        return self.controller_cylinder or self.cylinder

    @property
    def believed_valve(self) -> ValveParams:
        """The valve parameters the controller uses (``controller_valve`` or the rig's)."""
        return self.controller_valve or self.valve

    @property
    def ts_s(self) -> float:
        """Control / sample period [s] (``gains.ts_s``)."""
        return self.gains.ts_s

    def controller(self, trajectory: Any, estimator: Any = None) -> CascadeController:
        """A `CascadeController` with this rig's gains and believed parameters.

        Parameters
        ----------
        trajectory : Trajectory or SampledTrajectory
            The desired trajectory.
        estimator : FrictionEstimator, optional
            The friction feed-forward (None: plain cascade control, CC).

        Returns
        -------
        CascadeController
        """
        return CascadeController(trajectory, cylinder=self.believed_cylinder,
                                 valve=self.believed_valve, gains=self.gains,
                                 estimator=estimator)

    def replace(self, **changes: Any) -> RigConfig:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def with_gains(self, **changes: float) -> RigConfig:
        """A copy with some `CascadeGains` fields changed."""
        return self.replace(gains=self.gains.with_(**changes))

    @property
    def savable(self) -> bool:
        """Whether a rig file can hold this rig (its friction is LuGre or Stribeck)."""
        return isinstance(self.friction, tuple(FRICTION_MODELS.values()))

    # -- serialisation -------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The rig file as nested dictionaries (the TOML layout; None fields left out).

        Raises
        ------
        ParameterError
            The friction is a model of your own, which a rig file cannot hold.
        """
        if not self.savable:
            raise ParameterError("RigConfig.friction",
                                 "a rig file holds LuGre or Stribeck friction, not "
                                 f"{type(self.friction).__name__}")
        controller: dict[str, Any] = {**_table(self.gains), "delay_samples": self.delay_samples}
        if self.controller_cylinder is not None:
            controller["cylinder"] = _diff(self.controller_cylinder, self.cylinder)
        if self.controller_valve is not None:
            controller["valve"] = _diff(self.controller_valve, self.valve)
        out: dict[str, Any] = {
            "format_version": RIG_FORMAT_VERSION,
            "cylinder": _table(self.cylinder),
            "valve": _table(self.valve),
            "friction": {"model": self.friction.name, **_table(self.friction)},
            "sensors": _table(self.sensors),
            "controller": controller,
        }
        if self.provenance is not None:
            out["identification"] = self.provenance.to_dict()
        return out

    def to_toml(self) -> str:
        """The rig file text: tomli-w values, one comment line per key."""
        from ._rigfile import dumps_rig

        return dumps_rig(self)


def paper_rig() -> RigConfig:
    """The paper's rig (SPEC §2–3): the defaults of every parameter dataclass, no delay."""
    return RigConfig()


def _check_friction(friction: Any) -> None:
    """A friction model the plant can run: ``rhs`` and a finite 1-D ``params_array()``."""
    # getattr_static: a model's rhs may compile on first access (numba), not here
    if not (callable(getattr(friction, "params_array", None))
            and inspect.getattr_static(friction, "rhs", None) is not None):
        raise ParameterError("RigConfig.friction",
                             f"{type(friction).__name__} is not a friction model (needs rhs, a "
                             "numba function, and params_array())")
    p = np.asarray(friction.params_array(), dtype=float)
    if p.ndim != 1 or not np.all(np.isfinite(p)):
        raise ParameterError("RigConfig.friction", "params_array() must be a finite 1-D array")


def _table(obj: Any) -> dict[str, Any]:
    """Dataclass fields as a TOML table (None left out)."""
    return {f.name: getattr(obj, f.name) for f in fields(obj) if getattr(obj, f.name) is not None}


def _diff(obj: Any, base: Any) -> dict[str, Any]:
    """The fields of ``obj`` that differ from ``base``."""
    return {k: v for k, v in _table(obj).items() if getattr(base, k) != v}


def _parameter_names() -> list[str]:
    """Every ``table.key`` a rig file can hold (for the provenance lists)."""
    names = [f"cylinder.{f.name}" for f in fields(CylinderParams)]
    names += [f"valve.{f.name}" for f in fields(ValveParams)]
    fr: list[str] = []
    for cls in FRICTION_MODELS.values():
        fr += [f"friction.{f.name}" for f in fields(cls) if f"friction.{f.name}" not in fr]
    names += fr
    names += [f"sensors.{f.name}" for f in fields(SensorParams)]
    names += [f"controller.{f.name}" for f in fields(CascadeGains)]
    names.append("controller.delay_samples")
    return names
