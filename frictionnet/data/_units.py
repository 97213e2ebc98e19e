"""Private: units of log columns and their factors to SI."""

from __future__ import annotations

__all__ = ["DIMENSIONS", "QUANTITIES", "UNITS", "to_si_factor"]

_PSI_PA = 6894.757293168361  # 1 lbf/in² [Pa]

# unit spelling -> (dimension, factor to SI)
UNITS: dict[str, tuple[str, float]] = {
    # length
    "m": ("length", 1.0), "cm": ("length", 1e-2), "mm": ("length", 1e-3),
    "um": ("length", 1e-6), "µm": ("length", 1e-6), "μm": ("length", 1e-6),
    "in": ("length", 0.0254),
    # pressure
    "Pa": ("pressure", 1.0), "kPa": ("pressure", 1e3), "MPa": ("pressure", 1e6),
    "mbar": ("pressure", 1e2), "bar": ("pressure", 1e5), "psi": ("pressure", _PSI_PA),
    # force
    "N": ("force", 1.0), "kN": ("force", 1e3),
    # time
    "s": ("time", 1.0), "ms": ("time", 1e-3), "us": ("time", 1e-6), "µs": ("time", 1e-6),
    "μs": ("time", 1e-6),
    # velocity
    "m/s": ("velocity", 1.0), "mm/s": ("velocity", 1e-3), "um/s": ("velocity", 1e-6),
    "µm/s": ("velocity", 1e-6),
    # voltage
    "V": ("voltage", 1.0), "mV": ("voltage", 1e-3),
    # a flag or a count
    "1": ("dimensionless", 1.0),
}

# canonical log column -> dimension
DIMENSIONS: dict[str, str] = {
    "t": "time", "y": "length", "pa": "pressure", "pb": "pressure", "force": "force",
    "v": "velocity", "true_friction": "force", "true_v": "velocity",
    "u": "voltage", "uc": "voltage", "yd": "length", "fault": "dimensionless",
}

# canonical log column -> quantity of `frictionnet.bounds.BOUNDS` (a column without one, the
# fault flag, needs only be finite)
QUANTITIES: dict[str, str] = {
    "t": "time_s", "y": "position_m", "pa": "pressure_Pa", "pb": "pressure_Pa",
    "force": "force_N", "v": "velocity_m_per_s", "true_friction": "force_N",
    "true_v": "velocity_m_per_s", "u": "voltage_V", "uc": "voltage_V", "yd": "position_m",
}


def to_si_factor(column: str, unit: str) -> float:
    """Factor turning values of canonical ``column`` in ``unit`` into SI.

    Raises
    ------
    KeyError
        With a one-line explanation when the unit is unknown or of the wrong dimension.
    """
    dim = DIMENSIONS[column]
    known = [u for u, (d, _) in UNITS.items() if d == dim]
    if unit not in UNITS:
        raise KeyError(f"unknown unit {unit!r} for column {column!r} "
                       f"(a {dim}: {', '.join(known)})")
    udim, factor = UNITS[unit]
    if udim != dim:
        raise KeyError(f"unit {unit!r} is a {udim}, column {column!r} needs a {dim} "
                       f"({', '.join(known)})")
    return factor
