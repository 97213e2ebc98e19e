"""Plausibility bounds of physical quantities, one table for every place where data enters.

A finite number is not yet a plausible one: a pressure of 1e308 Pa parses, but it overflows
the first square or product downstream (training, the baseline fit). Every value that enters
the toolkit — a log column (CSV, Parquet or an in-memory frame), a patterns file, a mass or
area option, a rig-file value — is checked against the table `BOUNDS` below with
`check_bounds`, which raises `frictionnet.errors.InputError` naming the source, the row and
the column of the first offending value.

The bounds are deliberately wide: they refuse values that no actuator this toolkit could be
used on produces (unit mistakes by a factor 10⁶ and beyond, corrupt files, sentinel values
such as 1e308 or −9.99e37), never an unusual but real machine. Each entry says why::

    from frictionnet.bounds import check_bounds
    check_bounds("pressure_Pa", pa, source="LOG.csv", column="pa", first_row=2)

NumPy only (the rig file, the CLI and the data package share it).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from .errors import InputError

__all__ = ["Bound", "BOUNDS", "check_bounds", "bound_of", "implausible"]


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
           "bulk_modulus_Pa": "bulk modulus"}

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
