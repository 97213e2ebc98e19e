"""Physical parameters of the actuator (docs/SPEC.md §2), shared by the rig, the controller and the
pattern builder. Frozen dataclasses with the paper's values as defaults; NumPy only.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any

from .errors import ParameterError

__all__ = ["CylinderParams", "ValveParams", "check_finite", "check_positive", "finite_number",
           "positive_number"]


def check_finite(obj: Any) -> None:
    """Raise `ParameterError` naming the first field of dataclass ``obj`` that is NaN/inf."""
    for f in fields(obj):
        val = getattr(obj, f.name)
        if isinstance(val, float | int) and not isinstance(val, bool) and not math.isfinite(val):
            raise ParameterError(f"{type(obj).__name__}.{f.name}", f"must be finite, got {val}")


def check_positive(obj: Any, *names: str) -> None:
    """Raise `ParameterError` naming the first of ``names`` that is not > 0."""
    for name in names:
        val = getattr(obj, name)
        if not val > 0:
            raise ParameterError(f"{type(obj).__name__}.{name}", f"must be > 0, got {val}")


def finite_number(name: str, value: Any) -> float:
    """``value`` as a finite float; else `ParameterError` naming ``name``.

    The library's check of one scalar argument (`check_finite` / `check_positive` check the
    fields of a parameter dataclass); the command line has its own argparse types.
    """
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ParameterError(name, f"must be a number, got {value!r}") from None
    if not math.isfinite(out):
        raise ParameterError(name, f"must be finite, got {value!r}")
    return out


def positive_number(name: str, value: Any) -> float:
    """``value`` as a finite float > 0; else `ParameterError` naming ``name``."""
    out = finite_number(name, value)
    if not out > 0:
        raise ParameterError(name, f"must be > 0, got {value!r}")
    return out


@dataclass(frozen=True)
class CylinderParams:
    """Double-rod cylinder with a servo valve (the paper's test bench, docs/SPEC.md §2).

    Parameters
    ----------
    mass_kg : float
        Moving mass M [kg].
    area_m2 : float
        Piston area A [m²] (equal on both sides).
    volume_m3 : float
        Total oil volume v of both chambers and lines [m³].
    bulk_modulus_Pa : float
        Oil bulk modulus β [Pa].
    supply_pressure_Pa : float
        Supply pressure ps [Pa].
    return_pressure_Pa : float
        Return pressure p0 [Pa].
    valve_gain : float
        Valve flow gain Ks [m⁴ V⁻¹ s⁻¹ N^-1/2].
    leakage_m3_per_s_Pa : float
        Internal leakage coefficient Cl [m³/(s·Pa)], QL = Cl·(pa − pb).
    load_force_N : float
        Constant external load FL [N].
    """

    mass_kg: float = 20.66
    area_m2: float = 7.6576e-4
    volume_m3: float = 9.5583e-4
    bulk_modulus_Pa: float = 9e8
    supply_pressure_Pa: float = 10e6
    return_pressure_Pa: float = 0.0
    valve_gain: float = 6.55e-8
    leakage_m3_per_s_Pa: float = 0.0
    load_force_N: float = 0.0

    def __post_init__(self) -> None:
        check_finite(self)
        check_positive(self, "mass_kg", "area_m2", "volume_m3", "bulk_modulus_Pa",
                       "supply_pressure_Pa", "valve_gain")
        if self.leakage_m3_per_s_Pa < 0:
            raise ParameterError("CylinderParams.leakage_m3_per_s_Pa", "must be ≥ 0")
        if not self.return_pressure_Pa < self.supply_pressure_Pa:
            raise ParameterError("CylinderParams.return_pressure_Pa",
                                 "must be below supply_pressure_Pa")

    @property
    def singular_position_m(self) -> float:
        """|y| at which a chamber volume vanishes, v/(2A) [m] (≈ 0.624 m)."""
        return self.volume_m3 / (2.0 * self.area_m2)

    def stiffness_factor(self, y_m: float) -> float:
        """f(y) = β·v / ((v/2)² − (A·y)²) [Pa/m³] (docs/SPEC.md §2, corrected Eq. 3)."""
        h = 0.5 * self.volume_m3
        ay = self.area_m2 * y_m
        return self.bulk_modulus_Pa * self.volume_m3 / (h * h - ay * ay)

    @property
    def natural_frequency_rad_per_s(self) -> float:
        """Hydraulic natural frequency at mid-stroke ωh = √(A²·f(0)/M) [rad/s] (≈ 327)."""
        return math.sqrt(self.area_m2**2 * self.stiffness_factor(0.0) / self.mass_kg)

    @property
    def max_force_N(self) -> float:
        """A·(ps − p0) [N], the largest hydraulic force."""
        return self.area_m2 * (self.supply_pressure_Pa - self.return_pressure_Pa)

    def max_speed_m_per_s(self, opening_V: float) -> float:
        """No-load piston speed at valve opening ue [V]: Ks·ue·√(ps − p0)/A [m/s].

        With pΔ = 0 both chamber drops are (ps − p0)/2, so each valve flow is
        √2·Ks·ue·√((ps − p0)/2) = Ks·ue·√(ps − p0) (SPEC §2).
        """
        dp = self.supply_pressure_Pa - self.return_pressure_Pa
        return self.valve_gain * float(opening_V) * math.sqrt(dp) / self.area_m2

    def to_dict(self) -> dict[str, float]:
        """Field values, for metadata."""
        return asdict(self)


@dataclass(frozen=True)
class ValveParams:
    """Valve and electronic card: dead zone and command saturation (docs/SPEC.md §2).

    Parameters
    ----------
    ce_V : float
        Lower dead-zone edge ce [V] (< 0).
    cd_V : float
        Upper dead-zone edge cd [V] (> 0).
    u_max_V : float
        Command saturation [V].
    spool_order : int
        Spool dynamics between the effective command ue and the opening the flow sees:
        0 ideal (the paper's: the opening follows ue instantly), 1 first-order lag
        ``ẋv = ωv·(ue − xv)``, 2 second-order ``ẍv = ωv²·(ue − xv) − 2·ζ·ωv·ẋv``.
    spool_bandwidth_rad_per_s : float, optional
        ωv [rad/s]; required (> 0) when ``spool_order`` > 0, absent (None) otherwise.
    spool_damping : float, optional
        ζ [-]; required (> 0) when ``spool_order`` = 2, absent (None) otherwise.
    """

    ce_V: float = -0.5
    cd_V: float = 0.9
    u_max_V: float = 10.0
    spool_order: int = 0
    spool_bandwidth_rad_per_s: float | None = None
    spool_damping: float | None = None

    def __post_init__(self) -> None:
        check_finite(self)
        if not self.ce_V <= 0:
            raise ParameterError("ValveParams.ce_V", f"must be ≤ 0, got {self.ce_V}")
        if not self.cd_V >= 0:
            raise ParameterError("ValveParams.cd_V", f"must be ≥ 0, got {self.cd_V}")
        check_positive(self, "u_max_V")
        if isinstance(self.spool_order, bool) or self.spool_order not in (0, 1, 2):
            raise ParameterError("ValveParams.spool_order",
                                 f"must be 0, 1 or 2, got {self.spool_order!r}")
        if self.spool_order > 0:
            if self.spool_bandwidth_rad_per_s is None:
                raise ParameterError("ValveParams.spool_bandwidth_rad_per_s",
                                     f"required when spool_order = {self.spool_order}")
            check_positive(self, "spool_bandwidth_rad_per_s")
        if self.spool_order == 2:
            if self.spool_damping is None:
                raise ParameterError("ValveParams.spool_damping",
                                     "required when spool_order = 2")
            check_positive(self, "spool_damping")

    def to_dict(self) -> dict[str, float]:
        """Field values, for metadata (None fields left out)."""
        return {k: v for k, v in asdict(self).items() if v is not None}
