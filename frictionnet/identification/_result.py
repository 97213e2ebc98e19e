"""`IdentificationResult`: the twin, its estimates with standard deviations, what was assumed,
the validation.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..control import CascadeGains
from ..params import CylinderParams, ValveParams
from ..rig import Provenance, RigConfig, SensorParams

__all__ = ["IdentificationResult", "Findings", "entry", "table_key", "provenance"]

_VALVE_FIELDS = ("ce_V", "cd_V", "u_max_V")


def table_key(name: str) -> str:
    """Rig-file ``table.key`` of a parameter name (``"cylinder.mass_kg"``)."""
    if name in {f.name for f in dataclasses.fields(CylinderParams)}:
        return f"cylinder.{name}"
    if name in _VALVE_FIELDS:
        return f"valve.{name}"
    if name in {f.name for f in dataclasses.fields(SensorParams)}:
        return f"sensors.{name}"
    if name in {f.name for f in dataclasses.fields(CascadeGains)} or name == "delay_samples":
        return f"controller.{name}"
    return f"friction.{name}"


def entry(value: float, std: float, start: float, unit: str, source: str,
          **extra: Any) -> dict[str, Any]:
    """One identified parameter: value, σ, start value, unit, the equation it came from."""
    return {"value": float(value), "std": float(std), "start": float(start), "unit": unit,
            "source": source, **{k: (list(map(float, v)) if isinstance(v, tuple | list)
                                     else v) for k, v in extra.items()}}


@dataclass
class Findings:
    """What the steps of `identify` fill in, in order: estimates, assumed parameters and the
    fit figures (``details``).
    """

    estimates: dict[str, dict[str, Any]] = field(default_factory=dict)
    assumed: dict[str, str] = field(default_factory=dict)
    details: dict[str, Any] = field(default_factory=dict)


def provenance(findings: Findings, source: str) -> Provenance:
    """The rig file's ``[identification]`` table of these findings."""
    est, assumed = findings.estimates, findings.assumed
    return Provenance(identified=tuple(table_key(k) for k in est),
                      assumed=tuple(table_key(k) for k in assumed if k not in est),
                      source=source,
                      std={table_key(k): abs(e["std"]) for k, e in est.items()
                           if math.isfinite(e["std"])})


@dataclass(frozen=True)
class IdentificationResult:
    """Parameters identified from a log (`identify`), with their standard deviations.

    Attributes
    ----------
    rig : RigConfig
        The twin: the starting rig with the identified parameters replaced, the computation
        delay the identification used, and a `Provenance` listing identified and assumed
        parameters (with σ) and the log they came from.
    estimates : dict
        Identified parameter -> ``{"value", "std", "start", "unit", "source"}`` (SI units;
        ``std`` a standard deviation, ``source`` the equation it came from). The dead-zone
        edges also carry ``"interval_2sigma"`` (the profile of the chamber residual).
    assumed : dict
        Parameter -> why it was kept from the starting parameters.
    validation : dict
        ``"open_loop"`` and ``"closed_loop"`` fit % and RMS figures (empty when not run).
    details : dict
        Fit settings and figures: samples used, relative errors, filter settings, run time.
    traces : dict
        The validation's signals, for `plot_identification` (not in `to_dict`):
        ``"open_loop"`` — ``t_s`` (n_windows, n_steps) and the compared log/twin velocity
        [m/s] and load pressure [Pa] (``v_log``, ``v_twin``, ``p_log``, ``p_twin``);
        ``"closed_loop"`` — ``t_s``, ``e_log_m``, ``e_twin_m`` (tracking errors y − yd).
    """

    rig: RigConfig
    estimates: dict[str, dict[str, Any]]
    assumed: dict[str, str]
    validation: dict[str, Any] = field(default_factory=dict)
    details: dict[str, Any] = field(default_factory=dict)
    traces: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @property
    def cylinder(self) -> CylinderParams:
        """The twin's cylinder (``rig.cylinder``)."""
        return self.rig.cylinder

    @property
    def valve(self) -> ValveParams:
        """The twin's valve (``rig.valve``)."""
        return self.rig.valve

    @property
    def friction(self) -> Any:
        """The twin's friction (``rig.friction``)."""
        return self.rig.friction

    @property
    def sensors(self) -> SensorParams:
        """The twin's sensors (``rig.sensors``): the noise measured from the log, the rest
        from the starting rig.
        """
        return self.rig.sensors

    @property
    def gains(self) -> CascadeGains:
        """The twin's controller gains (``rig.gains``): the logged run's controller's, see
        ``details["controller"]`` for where they came from.
        """
        return self.rig.gains

    def value(self, name: str) -> float:
        """Identified value of ``name`` (a key of `estimates`)."""
        return float(self.estimates[name]["value"])

    def std(self, name: str) -> float:
        """Standard deviation of ``name``."""
        return float(self.estimates[name]["std"])

    def to_rig(self, *, source: str | None = None) -> RigConfig:
        """The twin as a `RigConfig` (`rig`); ``source`` replaces the provenance's source.

        Parameters
        ----------
        source : str, optional
            What the parameters were identified from (default: the log file's name, empty
            for a log given in memory).

        Returns
        -------
        RigConfig
        """
        if source is None or self.rig.provenance is None:
            return self.rig
        return self.rig.replace(provenance=dataclasses.replace(self.rig.provenance,
                                                               source=source))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready report: twin parameters, estimates, assumed parameters, validation.

        Returns
        -------
        dict
            ``twin`` (the parameter tables), ``estimates``, ``assumed``, ``validation``,
            ``details``.
        """
        return {
            "twin": {"cylinder": self.cylinder.to_dict(), "valve": self.valve.to_dict(),
                     "friction": self.friction.to_dict(), "sensors": self.sensors.to_dict(),
                     "controller": {**self.gains.to_dict(),
                                    "delay_samples": self.rig.delay_samples}},
            "estimates": self.estimates,
            "assumed": self.assumed,
            "validation": self.validation,
            "details": self.details,
        }

    def write(self, rig_path: str | os.PathLike[str], *,
              json_path: str | os.PathLike[str] | None = None,
              plot_path: str | os.PathLike[str] | None = None,
              log: str | os.PathLike[str] | None = None, start_rig: str | None = None
              ) -> list[Path]:
        """Write the twin's rig file, the JSON report and the validation figure, all or none
        (what ``frictionnet identify --out --json --plot`` writes).

        Parameters
        ----------
        rig_path : path-like
            The twin's rig file (TOML, `to_rig`).
        json_path : path-like, optional
            The report: ``log``, ``start_rig``, ``twin_rig`` and `to_dict`.
        plot_path : path-like, optional
            The validation figure (`frictionnet.identification.plot_identification`; needs
            the validation).
        log, start_rig : optional
            What the report names as the log and the starting rig (default
            ``"paper preset"``).

        Returns
        -------
        list of Path
            The files written.
        """
        from .._io import atomic_paths
        from ._plot import plot_identification

        finals = [Path(p) for p in (rig_path, json_path, plot_path) if p is not None]
        report = {"log": None if log is None else str(log),
                  "start_rig": start_rig or "paper preset", "twin_rig": str(rig_path),
                  **self.to_dict()}
        with atomic_paths(*finals) as tmps:
            tmp = dict(zip(map(str, finals), tmps, strict=True))
            tmp[str(rig_path)].write_text(self.to_rig().to_toml(), encoding="utf-8")
            if json_path is not None:
                tmp[str(json_path)].write_text(json.dumps(report, indent=2, default=float)
                                               + "\n")
            if plot_path is not None:
                plot_identification(self, tmp[str(plot_path)])
        return finals
