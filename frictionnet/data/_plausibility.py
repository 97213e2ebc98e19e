"""Private: is a log physically plausible for a hydraulic (or electro-mechanical) axis?

Checked before any fit, on the log in SI units, against `frictionnet.bounds.AXIS_LIMITS`:
the sampling period, the stroke, peak speed and acceleration of the position (differences
over 10 ms, robust percentiles), the chamber pressures, and a logged velocity against the
position's derivative; `inertia_check` compares M·ÿ with the applied force once the mass is
known. An implausible value is refused in one line naming the column and the likely unit
mistake (``column 'y': a 307 m stroke at 730 m/s; is it in mm? (--unit y=mm)``); a
suspicious one is a warning.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from .._csv import column_label
from ..bounds import AXIS_LIMITS
from ..errors import InputError
from ._units import UNITS

__all__ = ["log_plausibility", "inertia_check"]

_WINDOW_S = 0.01       # differences over 10 ms: sensor noise does not make the peaks
_PERCENTILE = 99.9     # robust peak (a few spikes are not the motion)
_TYPICAL = {           # a value a hydraulic axis log typically holds, per check
    "length": (1e-3, 20.0), "time": (1e-5, 0.01), "pressure": (5e5, 7e7),
}


#: The likely units first (a hint names the first two that fit).
_PREFERRED = {"length": ("mm", "um", "cm", "in"), "time": ("ms", "us"),
              "pressure": ("bar", "MPa", "kPa", "psi", "mbar"),
              "velocity": ("mm/s", "um/s")}


def _units_of(dimension: str) -> dict[str, float]:
    seen: dict[float, str] = {}
    order = [*_PREFERRED.get(dimension, ()), *UNITS]
    for u in order:
        d, f = UNITS[u]
        if d == dimension and f not in seen:
            seen[f] = u
    return {u: f for f, u in seen.items()}


def _hint(names: tuple[str, ...], dimension: str, used_unit: str, ok) -> str:
    """`` is it in mm? (--unit y=mm)`` for the units of ``dimension`` under which ``ok(scale)``
    holds (scale = new factor / the factor used), or "" when none does.
    """
    f0 = UNITS.get(used_unit, (dimension, 1.0))[1]
    good = [u for u, f in _units_of(dimension).items() if u != used_unit and ok(f / f0)]
    if not good:
        return ""
    options = " ".join(f"--unit {n}={good[0]}" for n in names)
    alt = " or ".join(good[:2])
    return f"; is it in {alt}? ({options})"


def _diff(x: np.ndarray, m: int, dt: float) -> np.ndarray:
    return (x[2 * m:] - x[:-2 * m]) / (2 * m * dt)


def _peak(x: np.ndarray) -> float:
    return float(np.percentile(np.abs(x), _PERCENTILE)) if x.size else 0.0


def log_plausibility(frame, dt: float, *, label: str, used: Mapping[str, str],
                     units: Mapping[str, str]) -> list[str]:
    """Warnings about a log (SI columns ``frame``, sample period ``dt`` [s]); raises
    `InputError` for an implausible one.

    Parameters
    ----------
    frame : DataFrame
        Canonical SI columns (``t``, ``y``, ``pa``/``pb`` or ``force``, maybe ``v``).
    dt : float
        Sample period [s].
    label : str
        The log, named in messages.
    used, units : mapping
        Canonical column -> source column, and -> the unit it was read in.
    """
    warnings: list[str] = []

    def report(level: str | None, text: str) -> None:
        if level == "error":
            raise InputError(f"{label}: {text}")
        if level == "warn":
            warnings.append(text)

    # sampling period
    lim = AXIS_LIMITS["sample_period_s"]
    level = lim.level(dt)
    if level:
        lo, hi = _TYPICAL["time"]
        hint = _hint(("t",), "time", units.get("t", "s"), lambda s: lo <= dt * s <= hi)
        report(level, f"{column_label('t', used['t'])}: a sample period of {dt:.4g} s "
                      f"({1.0 / dt:.3g} Hz) is too slow for a servo axis log ({lim.why})"
                      f"{hint}")
    # position: stroke, speed, acceleration
    y = frame["y"].to_numpy()
    m = max(1, int(round(_WINDOW_S / dt)))
    if y.size > 4 * m + 1:
        v = _diff(y, m, dt)
        a = _diff(v, m, dt)
        lo_q, hi_q = np.percentile(y, [100 - _PERCENTILE, _PERCENTILE])
        stroke, speed, accel = float(hi_q - lo_q), _peak(v), _peak(a)
        levels = [AXIS_LIMITS[k].level(x) for k, x in (
            ("stroke_m", stroke), ("speed_m_per_s", speed), ("acceleration_m_per_s2", accel))]
        level = "error" if "error" in levels else "warn" if "warn" in levels else None
        if level:
            w = {k: AXIS_LIMITS[k].warn for k in ("stroke_m", "speed_m_per_s",
                                                  "acceleration_m_per_s2")}
            lo, _ = _TYPICAL["length"]

            def fits(s: float) -> bool:
                return (lo <= stroke * s <= w["stroke_m"] and speed * s <= w["speed_m_per_s"]
                        and accel * s <= w["acceleration_m_per_s2"])

            hint = _hint(("y",), "length", units.get("y", "m"), fits)
            report(level, f"{column_label('y', used['y'])}: a {stroke:.3g} m stroke at "
                          f"{speed:.3g} m/s (peak acceleration {accel:.3g} m/s²) is beyond "
                          f"what an actuator does (no cylinder or linear axis strokes 100 m "
                          f"or moves at 100 m/s){hint}")
        if "v" in frame.columns:   # averaged over the same window as the differences
            v_log = np.convolve(frame["v"].to_numpy(), np.full(2 * m + 1, 1.0 / (2 * m + 1)),
                                mode="valid")
            _velocity(v_log, v, label=label, used=used, units=units, report=report)
    # chamber pressures
    if "pa" in frame.columns:
        p_max = max(float(np.max(np.abs(frame["pa"].to_numpy()))),
                    float(np.max(np.abs(frame["pb"].to_numpy()))))
        lo, hi = _TYPICAL["pressure"]
        for key in ("chamber_pressure_Pa", "chamber_pressure_high_Pa"):
            lim = AXIS_LIMITS[key]
            level = lim.level(p_max)
            if level:
                hint = _hint(("pa", "pb"), "pressure", units.get("pa", "Pa"),
                             lambda s: lo <= p_max * s <= hi)
                report(level, f"{column_label('pa', used['pa'])} and "
                              f"{column_label('pb', used['pb'])}: chamber pressures up to "
                              f"{p_max:.4g} Pa ({p_max / 1e5:.4g} bar) ({lim.why}){hint}")
    return warnings


def _velocity(v_log: np.ndarray, v_pos: np.ndarray, *, label: str, used: Mapping[str, str],
              units: Mapping[str, str], report) -> None:
    """A logged velocity against the position's derivative (both over the same samples)."""
    n = min(v_log.size, v_pos.size)
    v_log, v_pos = v_log[:n], v_pos[:n]
    ss = float(v_pos @ v_pos)
    if not ss > 0 or not float(v_log @ v_log) > 0:
        return
    gain = float(v_log @ v_pos) / ss
    corr = float(np.corrcoef(v_log, v_pos)[0, 1]) if n > 2 else 1.0
    lim = AXIS_LIMITS["velocity_gain"]
    ratio = abs(gain)
    off = max(ratio, 1.0 / ratio) if ratio > 0 else math.inf
    col = column_label("v", used["v"])
    level = lim.level(off)
    if level:
        hint = _hint(("v",), "velocity", units.get("v", "m/s"),
                     lambda s: 1.0 / lim.warn <= ratio * s <= lim.warn)
        report(level, f"{col}: the logged velocity is {ratio:.3g}× the position's "
                      f"derivative ({lim.why}){hint}")
    elif gain < 0 and corr < -0.5:
        report("warn", f"{col}: the logged velocity has the opposite sign of the position's "
                       "derivative")
    elif corr < 0.5:
        report("warn", f"{col}: the logged velocity disagrees with the position's derivative "
                       f"(correlation {corr:.2f})")


def inertia_check(force: np.ndarray, acceleration: np.ndarray, mass_kg: float, *,
                  label: str, force_source: str, mass_source: str) -> list[str]:
    """Warnings (or `InputError`) when the inertial force M·ÿ dwarfs the applied force.

    Parameters
    ----------
    force, acceleration : ndarray
        The filtered applied force [N] and acceleration [m/s²] of the patterns.
    mass_kg : float
        The mass M [kg] of the target.
    label, force_source, mass_source : str
        For the message: the log, where the force and the mass come from.
    """
    lim = AXIS_LIMITS["inertia_to_force"]
    rms_f = float(np.sqrt(np.mean(force ** 2)))
    rms_i = float(np.sqrt(np.mean((mass_kg * acceleration) ** 2)))
    if not rms_i > 0:
        return []
    ratio = rms_i / rms_f if rms_f > 0 else math.inf
    level = lim.level(ratio)
    if level is None:
        return []
    text = (f"the inertial force M·ÿ (RMS {rms_i:.4g} N, M = {mass_kg:.6g} kg from "
            f"{mass_source}) is {ratio:.3g}× the applied force ({force_source}, RMS "
            f"{rms_f:.4g} N) ({lim.why}): is the force's unit (kN? --unit force=kN), the "
            "pressures' (bar? --unit pa=bar), the area or the mass wrong?")
    if level == "error":
        raise InputError(f"{label}: {text}")
    return [text]
