"""Plausibility bounds of physical quantities: one table, `BOUNDS`, for every place where data
enters (a log column, a patterns file, a mass or area option, a rig-file value), checked by
`check_bounds`, which raises `frictionnet.errors.InputError` naming the source, the row and
the column of the first non-finite or implausible value. The bounds are wide: they refuse
what no actuator produces (unit mistakes by 10⁶ and beyond, corrupt files, sentinels such as
1e308, which parses and then overflows downstream), never an unusual but real machine.
NumPy only.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from .errors import InputError

__all__ = ["Bound", "BOUNDS", "check_bounds", "bound_of", "implausible", "AxisLimit",
           "AXIS_LIMITS"]


@dataclass(frozen=True)
class Bound:
    """Plausible range of one physical quantity.

    Attributes
    ----------
    low, high : float
        Smallest and largest plausible value, in SI units (``unit``).
    unit : str
        SI unit of the bounds.
    why : str
        The physical reason for the range (one short phrase, shown in error messages).
    low_inclusive : bool
        Whether ``low`` itself is allowed (False for quantities that must be > 0).
    """

    low: float
    high: float
    unit: str
    why: str
    low_inclusive: bool = True

    def contains(self, values: np.ndarray) -> np.ndarray:
        """Boolean mask of the values inside the range (NaN is outside)."""
        v = np.asarray(values, dtype=np.float64)
        above = v >= self.low if self.low_inclusive else v > self.low
        return above & (v <= self.high)

    def describe(self) -> str:
        """The range as text, e.g. ``"[-1e+09, 1e+09] Pa"``."""
        left = "[" if self.low_inclusive else "("
        return f"{left}{self.low:g}, {self.high:g}] {self.unit}"


_TABLE = {
    # Hydraulic chamber pressures: industrial hydraulics run below 70 MPa (700 bar), the
    # strongest intensifiers and water-jet pumps below 600 MPa; 1 GPa is above the yield
    # strength of common cylinder steels, so no cylinder holds it. Negative values are
    # allowed down to −1 GPa for differential or offset-corrected sensors.
    "pressure_Pa": Bound(-1e9, 1e9, "Pa",
                         "no cylinder holds more than 1 GPa, above steel's yield strength"),
    # Positions: the longest linear axes (gantries, stage machinery) travel tens of metres;
    # 1 km is beyond any stroke.
    "position_m": Bound(-1e3, 1e3, "m", "no linear actuator strokes a kilometre"),
    # Forces: the largest forging presses reach about 8e8 N (80 000 t); 1e9 N bounds that.
    "force_N": Bound(-1e9, 1e9, "N", "the largest presses make under 1e9 N"),
    # Velocities: linear drives move below 10 m/s, projectiles excluded; 1 km/s (≈ Mach 3)
    # is far above anything an actuator log holds.
    "velocity_m_per_s": Bound(-1e3, 1e3, "m/s", "no actuator moves at 1 km/s"),
    # Accelerations: the fastest linear motors reach ~100 g (1e3 m/s²); numerically
    # differentiated noise can be larger, 1e7 m/s² (a million g) is still refused.
    "acceleration_m_per_s2": Bound(-1e7, 1e7, "m/s²",
                                   "a million g is beyond any actuator or its noise"),
    # Moving masses: from grams (a voice coil) to a 10 000 t press ram.
    "mass_kg": Bound(0.0, 1e7, "kg", "a moving mass is > 0 and under 10 000 t",
                     low_inclusive=False),
    # Piston areas: a 10 m² piston is 3.6 m in diameter, larger than any press cylinder.
    "area_m2": Bound(0.0, 10.0, "m²", "a piston area is > 0 and under 10 m² (3.6 m bore)",
                     low_inclusive=False),
    # Chamber volumes: from 1 mm³ (micro-hydraulics) to 1000 m³, beyond any cylinder.
    "volume_m3": Bound(1e-9, 1e3, "m³", "a chamber volume lies between 1 mm³ and 1000 m³"),
    # Effective bulk moduli: oils and water are 1.4–2.2 GPa; entrained air and hoses lower
    # the effective value, to ~0.1 GPa in bad cases; 1 MPa and 10 GPa bound every fluid.
    "bulk_modulus_Pa": Bound(1e6, 1e10, "Pa",
                             "a fluid's effective bulk modulus lies between 1 MPa and 10 GPa"),
    # Valve flow gains Q = Ks·u·√Δp [m³/(s·V·√Pa)]: servo valves 1e-9–1e-6; 1e-3 would
    # pass 30 m³/s at 10 V and 100 bar.
    "valve_gain": Bound(0.0, 1e-3, "m³/(s·V·√Pa)",
                        "no valve passes 30 m³/s at 10 V and 100 bar", low_inclusive=False),
    # Leakage coefficients [m³/(s·Pa)]: 1e-6 would leak 10 m³/s at 100 bar.
    "leakage_m3_per_s_Pa": Bound(0.0, 1e-6, "m³/(s·Pa)", "no seal leaks 10 m³/s at 100 bar"),
    # Stiffnesses (LuGre bristles): 1e12 N/m is stiffer than a steel bar of 1 m² section.
    "stiffness_N_per_m": Bound(0.0, 1e12, "N/m", "a stiffness is > 0 and below 1e12 N/m",
                               low_inclusive=False),
    # Damping and viscous coefficients: 1e9 N·s/m would need 1e9 N at 1 m/s.
    "damping_N_s_per_m": Bound(0.0, 1e9, "N·s/m", "a damping is ≥ 0 and below 1e9 N·s/m"),
    # Rates and gains [1/s] (kp, λ): above 1e6 /s no sampled loop could realise them.
    "rate_per_s": Bound(0.0, 1e6, "1/s", "a loop rate is > 0 and below 1e6 /s",
                        low_inclusive=False),
    # Filter and spool bandwidths [rad/s]: up to 1e7 rad/s (1.6 MHz); 0 is off.
    "frequency_rad_per_s": Bound(0.0, 1e7, "rad/s", "a bandwidth lies between 0 and 1e7 rad/s"),
    # Damping ratios: 0 (undamped) to 100 (overdamped beyond any valve spool).
    "damping_ratio": Bound(0.0, 100.0, "1", "a damping ratio lies between 0 and 100"),
    # Sample periods: from 1 ns (GHz acquisition) to an hour per sample.
    "time_step_s": Bound(1e-9, 3600.0, "s", "a sample period lies between 1 ns and 1 h"),
    # Time stamps: up to ~3000 years, so Unix-epoch seconds (1.7e9 s) are accepted.
    "time_s": Bound(-1e11, 1e11, "s", "a time stamp within 3000 years (Unix time included)"),
    # Voltages: valve and drive commands are ±10 V; drives' bus voltages stay below 100 kV.
    "voltage_V": Bound(-1e5, 1e5, "V", "drive and valve voltages stay below 100 kV"),
}

_LABELS = {"pressure_Pa": "pressure", "position_m": "position", "force_N": "force",
           "velocity_m_per_s": "velocity", "acceleration_m_per_s2": "acceleration",
           "mass_kg": "mass", "area_m2": "area", "time_step_s": "time step",
           "time_s": "time stamp", "voltage_V": "voltage", "volume_m3": "volume",
           "bulk_modulus_Pa": "bulk modulus", "valve_gain": "valve gain",
           "leakage_m3_per_s_Pa": "leakage coefficient", "stiffness_N_per_m": "stiffness",
           "damping_N_s_per_m": "damping", "rate_per_s": "rate", "frequency_rad_per_s":
           "bandwidth", "damping_ratio": "damping ratio"}

#: Quantity name -> `Bound`; read-only.
BOUNDS: Mapping[str, Bound] = MappingProxyType(_TABLE)


def bound_of(quantity: str) -> Bound:
    """The `Bound` of ``quantity`` (a key of `BOUNDS`); KeyError names the known ones."""
    try:
        return BOUNDS[quantity]
    except KeyError:
        raise KeyError(f"unknown quantity {quantity!r} (known: {', '.join(BOUNDS)})") from None


def implausible(quantity: str, value: float) -> str | None:
    """Why ``value`` is not a plausible ``quantity`` (one phrase), or None if it is.

    ``"1e+300 kg is not a plausible mass (expected (0, 1e+07] kg: …)"``.
    """
    b = bound_of(quantity)
    v = float(value)
    if not math.isfinite(v):
        return f"{v!r} is not a finite number"
    if bool(b.contains(np.array([v]))[0]):
        return None
    name = _LABELS.get(quantity, quantity)
    return f"{v:g} {b.unit} is not a plausible {name} (expected {b.describe()}: {b.why})"


def check_bounds(quantity: str, values: float | np.ndarray, *, source: str,
                 column: str | None = None, first_row: int | None = None,
                 rows: np.ndarray | None = None, row_word: str = "line") -> None:
    """Raise `InputError` if any value is non-finite or outside the bounds of ``quantity``.

    Parameters
    ----------
    quantity : str
        A key of `BOUNDS`, e.g. ``"pressure_Pa"``.
    values : float or array_like
        The values, in SI units.
    source : str
        What the values came from: a file path, ``"--mass"``, ``"DataFrame"`` …
    column : str, optional
        The column (or key) inside the source, named in the message.
    first_row : int, optional
        Row number of ``values[0]`` (e.g. 2, the first data line of a CSV file).
    rows : array of int, optional
        Row number of every value (when rows are not contiguous); overrides ``first_row``.
    row_word : str
        How rows are called in the message (``"line"`` for text files, ``"row"`` otherwise).

    Raises
    ------
    InputError
        ``"{source}: line {row}: column {column!r}: 1e+308 Pa is not a plausible pressure
        (expected [-1e+09, 1e+09] Pa: …)"``.
    """
    b = bound_of(quantity)
    arr = np.asarray(values, dtype=np.float64)
    flat = arr.reshape(-1)
    ok = b.contains(flat)
    if bool(ok.all()):
        return
    i = int(np.argmin(ok))
    value = float(flat[i])
    parts = [source]
    if rows is not None:
        parts.append(f"{row_word} {int(np.asarray(rows).reshape(-1)[i])}")
    elif first_row is not None:
        parts.append(f"{row_word} {first_row + i}")
    if column is not None:
        parts.append(f"column {column!r}")
    raise InputError(f"{': '.join(parts)}: {implausible(quantity, value)}")


@dataclass(frozen=True)
class AxisLimit:
    """What a hydraulic (or electro-mechanical) axis can do, for one derived quantity.

    A value beyond ``warn`` is suspicious (a warning); beyond ``error`` it is implausible and
    refused (exit 2), with the likely unit mistake named. For a ``minimum`` the limits are
    lower ones (a value below them).

    Attributes
    ----------
    warn, error : float
        The two limits, in ``unit`` (SI).
    unit : str
        SI unit.
    why : str
        The physical reason (one short phrase, shown in messages).
    minimum : bool
        Whether the limits bound the quantity from below.
    """

    warn: float
    error: float
    unit: str
    why: str
    minimum: bool = False

    def level(self, value: float) -> str | None:
        """``"error"``, ``"warn"`` or None for ``value``."""
        if self.minimum:
            return "error" if value < self.error else "warn" if value < self.warn else None
        return "error" if value > self.error else "warn" if value > self.warn else None


_AXIS = {
    # Stroke (the range of the logged position): hydraulic cylinders reach ~20 m (telescopic
    # and dam-gate cylinders), linear-motor gantries tens of metres; 100 m is no stroke.
    "stroke_m": AxisLimit(20.0, 100.0, "m", "no cylinder or linear axis strokes 100 m"),
    # Peak speed (position differentiated over 10 ms, 99.9th percentile): industrial
    # cylinders and linear motors run below 5–10 m/s; 100 m/s is no actuator's.
    "speed_m_per_s": AxisLimit(10.0, 100.0, "m/s",
                               "cylinders and linear motors move below 10 m/s"),
    # Peak acceleration (the same differences twice): servo axes stay below ~100 g; shaker
    # tables reach 100 g, nothing carrying a friction seal 10 000 g.
    "acceleration_m_per_s2": AxisLimit(1e3, 1e5, "m/s²",
                                       "servo axes accelerate below 100 g"),
    # Sample period: a friction log needs the acceleration, so the motion's bandwidth
    # (a few Hz to a few 100 Hz); servo loops are logged at 0.1–10 kHz. Below 100 Hz is
    # suspicious, below 20 Hz cannot resolve it.
    "sample_period_s": AxisLimit(0.01, 0.05, "s",
                                 "a servo axis is logged at 100 Hz or faster"),
    # Chamber pressures (the largest |p| of both chambers over the record): a moving
    # hydraulic cylinder works at bars to hundreds of bars; 1 bar at most is suspicious,
    # 0.1 bar at most is no hydraulic drive.
    "chamber_pressure_Pa": AxisLimit(1e5, 1e4, "Pa",
                                     "a hydraulic chamber works at more than 1 bar",
                                     minimum=True),
    # Chamber pressures, upper side: industrial hydraulics stay below 700 bar.
    "chamber_pressure_high_Pa": AxisLimit(1e8, 1e9, "Pa",
                                          "industrial hydraulics run below 700 bar"),
    # Inertial force M·ÿ over the applied force (RMS of the filtered signals): Newton's law
    # makes the applied force carry the inertia plus friction, and friction, dissipative,
    # cannot drive the mass, so the ratio stays near or below 1; 3× is suspicious, 20× a
    # unit mistake (force, pressures, area or mass).
    "inertia_to_force": AxisLimit(3.0, 20.0, "1",
                                  "the applied force carries the inertial force M·ÿ"),
    # A logged velocity against the position's derivative (least-squares gain): 1 within
    # noise; off by 2× suspicious, by 30× a unit mistake.
    "velocity_gain": AxisLimit(2.0, 30.0, "1",
                               "a logged velocity is the position's derivative"),
    # Rig files: the hydraulic natural frequency at mid-stroke √(4βA²/(vM)); presses and
    # heavy axes sit at a few Hz, small servo cylinders at a few 100 Hz.
    "natural_frequency_Hz": AxisLimit(2e3, 2e4, "Hz",
                                      "hydraulic axes resonate between 1 Hz and 2 kHz"),
    "natural_frequency_low_Hz": AxisLimit(0.5, 0.01, "Hz",
                                          "hydraulic axes resonate between 1 Hz and 2 kHz",
                                          minimum=True),
}

#: Derived quantity -> `AxisLimit`, the plausibility table of logs and rig files; read-only.
AXIS_LIMITS: Mapping[str, AxisLimit] = MappingProxyType(_AXIS)
