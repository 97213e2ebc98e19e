"""Per actuator over dates: the trend of every identified parameter with its σ and a drift
flag; across the fleet: outliers by a robust score (``drift.json``).

A change of parameter p between two dates of one actuator, Δ = p₂ − p₁, is flagged when it
exceeds **both** its combined uncertainty, |Δ| > k·√(σ₁² + σ₂²) (k = 3 by default), and a
practical threshold, |Δ| > max(relative·|p₁|, absolute) (`DEFAULT_THRESHOLDS`): the first
says the change is real, the second that it matters to a maintenance engineer. Consecutive
dates are compared, and with three or more dates also the first with the last (slow wear).
A parameter the log does not determine (σ infinite) is never flagged. The trend is the
weighted (1/σ²) least-squares slope per day with its σ.

Fleet outliers: for each parameter, each actuator's latest complete log against the others,
robust z = (p − median) / (1.4826·MAD) (MAD: median absolute deviation; when it is zero,
1.2533·mean absolute deviation); |z| > 3.5 (Iglewicz & Hoaglin's modified z-score) is an
outlier when the distance to the median also exceeds k times the parameter's own σ and its
practical threshold (so a parameter the log barely determines, or a difference too small to
matter, is not one); computed when at least 5 actuators have a complete log. The CCNN/CC
ratio is scored too (robust z only: it has no σ).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from ..errors import ParameterError

__all__ = ["Threshold", "DriftSettings", "DEFAULT_THRESHOLDS", "analyse_drift",
           "parameters_of", "robust_z"]


@dataclass(frozen=True)
class Threshold:
    """A practical drift threshold: max(relative·|earlier value|, absolute), in the
    parameter's unit.
    """

    relative: float = 0.0
    absolute: float = 0.0
    why: str = ""

    def of(self, earlier: float) -> float:
        """The threshold for a change from ``earlier``."""
        return max(self.relative * abs(earlier), self.absolute)

    def text(self) -> str:
        """``"10 % (≥ 5)"`` etc."""
        parts = []
        if self.relative:
            parts.append(f"{100 * self.relative:g} %")
        if self.absolute:
            parts.append(f"{self.absolute:g}" if not parts else f"≥ {self.absolute:g}")
        return " ".join(parts) if len(parts) < 2 else f"{parts[0]} ({parts[1]})"


#: Practical thresholds per identified parameter (and why that much matters).
DEFAULT_THRESHOLDS: dict[str, Threshold] = {
    "mass_kg": Threshold(0.05, 0.0, "a load or fixture change; the controller's model "
                                    "mass (its Slotine-Li feed-forward)"),
    "coulomb_N": Threshold(0.10, 5.0, "seal wear and lubrication show here first; the "
                                      "compensation is off by the change"),
    "static_N": Threshold(0.10, 5.0, "breakaway: stick-slip at reversals"),
    "stribeck_velocity_m_per_s": Threshold(0.5, 0.002, "weakly determined by a log; only a "
                                                       "large change means anything"),
    "sigma2_N_s_per_m": Threshold(0.15, 20.0, "viscous friction: oil temperature, seals"),
    "viscous_N_s_per_m": Threshold(0.15, 20.0, "viscous friction: oil temperature, seals"),
    "load_force_N": Threshold(0.0, 20.0, "an external load or an offset in the force "
                                         "measurement"),
    "bulk_modulus_Pa": Threshold(0.15, 0.0, "air in the oil, hoses"),
    "valve_gain": Threshold(0.10, 0.0, "valve wear or supply pressure: the flow gain the "
                                       "controller inverts"),
    "leakage_m3_per_s_Pa": Threshold(0.0, 1e-12, "piston seal leakage: 1e-12 m³/(s·Pa) is "
                                                 "about 1 % of the valve's flow at half "
                                                 "supply pressure"),
    "ce_V": Threshold(0.0, 0.1, "dead-zone edge: the compensation's jump"),
    "cd_V": Threshold(0.0, 0.1, "dead-zone edge: the compensation's jump"),
}
#: Threshold of a parameter not in `DEFAULT_THRESHOLDS`.
FALLBACK_THRESHOLD = Threshold(0.10, 0.0, "default for other parameters")


@dataclass(frozen=True)
class DriftSettings:
    """How drift and outliers are decided.

    Parameters
    ----------
    k_sigma : float
        A change must exceed k·σ_combined (3).
    thresholds : mapping of str to Threshold
        Practical thresholds by parameter (default `DEFAULT_THRESHOLDS`; others use
        `FALLBACK_THRESHOLD`).
    outlier_z : float
        |robust z| above which an actuator is a fleet outlier for a parameter (3.5).
    min_fleet : int
        Fewest actuators with a complete log for the outlier score (5).
    """

    k_sigma: float = 3.0
    thresholds: Mapping[str, Threshold] = field(default_factory=lambda: dict(
        DEFAULT_THRESHOLDS))
    outlier_z: float = 3.5
    min_fleet: int = 5

    def __post_init__(self) -> None:
        for name in ("k_sigma", "outlier_z"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ParameterError(f"DriftSettings.{name}", f"must be > 0, got {v}")
        if not (isinstance(self.min_fleet, int) and self.min_fleet >= 3):
            raise ParameterError("DriftSettings.min_fleet", f"must be ≥ 3, got {self.min_fleet}")
        object.__setattr__(self, "thresholds", dict(self.thresholds))

    def threshold(self, name: str) -> Threshold:
        """The practical threshold of parameter ``name``."""
        return self.thresholds.get(name, FALLBACK_THRESHOLD)

    def to_dict(self, parameters: list[str]) -> dict[str, Any]:
        """JSON-ready, with the thresholds of ``parameters``."""
        return {"k_sigma": self.k_sigma, "outlier_z": self.outlier_z,
                "min_fleet": self.min_fleet,
                "thresholds": {p: {"relative": self.threshold(p).relative,
                                   "absolute": self.threshold(p).absolute,
                                   "why": self.threshold(p).why} for p in parameters}}


def parameters_of(table: pd.DataFrame) -> list[str]:
    """The identified parameters in a fleet table: columns with a ``NAME_std`` partner."""
    return [c for c in table.columns if f"{c}_std" in table.columns]


def robust_z(values: np.ndarray) -> tuple[np.ndarray, float, float]:
    """Robust z-scores of ``values``: (z, median, scale), scale = 1.4826·MAD (or
    1.2533·mean absolute deviation when the MAD is 0); z is NaN when the scale is 0.
    """
    x = np.asarray(values, dtype=float)
    med = float(np.median(x))
    dev = np.abs(x - med)
    scale = 1.4826 * float(np.median(dev))
    if scale == 0.0:
        scale = 1.2533 * float(np.mean(dev))
    if scale == 0.0 or not math.isfinite(scale):
        return np.full(x.shape, np.nan), med, 0.0
    return (x - med) / scale, med, scale


def _days(dates: list[str]) -> np.ndarray:
    t = pd.to_datetime(pd.Series(dates))
    return ((t - t.iloc[0]).dt.total_seconds() / 86400.0).to_numpy()


def _trend(days: np.ndarray, x: np.ndarray, s: np.ndarray) -> tuple[float, float]:
    """Weighted least-squares slope per day and its σ (NaN when undetermined)."""
    ok = np.isfinite(x) & np.isfinite(s) & (s > 0)
    if ok.sum() < 2 or np.ptp(days[ok]) == 0:
        return math.nan, math.nan
    w = 1.0 / s[ok] ** 2
    t, y = days[ok], x[ok]
    tm = float(np.sum(w * t) / np.sum(w))
    sxx = float(np.sum(w * (t - tm) ** 2))
    slope = float(np.sum(w * (t - tm) * (y - np.sum(w * y) / np.sum(w))) / sxx)
    return slope, math.sqrt(1.0 / sxx)


def _change(p: str, a: dict[str, Any], b: dict[str, Any], settings: DriftSettings
            ) -> dict[str, Any]:
    x1, x2 = float(a[p]), float(a[f"{p}_std"])
    y1, y2 = float(b[p]), float(b[f"{p}_std"])
    delta = y1 - x1
    sig = math.hypot(x2, y2) if math.isfinite(x2) and math.isfinite(y2) else math.inf
    thr = settings.threshold(p).of(x1)
    z = abs(delta) / sig if sig > 0 and math.isfinite(sig) else (math.inf if sig == 0 else 0.0)
    real = math.isfinite(sig) and abs(delta) > settings.k_sigma * sig
    large = abs(delta) > thr
    return {"parameter": p, "from": a["date"], "to": b["date"], "value_from": x1,
            "value_to": y1, "change": delta,
            "relative_change": delta / abs(x1) if x1 != 0 else math.nan,
            "sigma_combined": sig, "z": z, "threshold": thr,
            "exceeds_sigma": bool(real), "exceeds_threshold": bool(large),
            "flagged": bool(real and large),
            "undetermined": not math.isfinite(sig)}


def analyse_drift(table: pd.DataFrame, settings: DriftSettings | None = None) -> dict[str, Any]:
    """Trends, drift flags and fleet outliers of a fleet table.

    Parameters
    ----------
    table : DataFrame
        `fleet.parquet` rows (only ``status == "ok"`` rows are used).
    settings : DriftSettings, optional
        The rules (default `DriftSettings()`).

    Returns
    -------
    dict
        The ``drift.json`` document: ``settings``, ``parameters``, ``drifting_actuators``,
        ``flags`` (every flagged change), ``outliers``, ``actuators`` (per actuator: dates,
        and per parameter values, σ, trend per day ± σ and every change), ``fleet`` (median
        and robust scale per parameter) and ``not_analysed`` (actuators without two
        complete logs, with why).
    """
    settings = settings or DriftSettings()
    params = parameters_of(table)
    ok = table[table["status"] == "ok"].sort_values(["actuator", "date"], kind="stable")
    actuators: dict[str, Any] = {}
    flags: list[dict[str, Any]] = []
    not_analysed: dict[str, str] = {}
    for name in sorted(set(table["actuator"])):
        rows = ok[ok["actuator"] == name].to_dict("records")
        every = table[table["actuator"] == name]
        bad = every[every["status"] != "ok"]
        entry: dict[str, Any] = {
            "dates": [r["date"] for r in rows],
            "errors": [{"date": r["date"], "status": r["status"], "stage": r["stage"],
                        "error": r["error"]} for r in bad.to_dict("records")],
            "ccnn_cc_ratio": [r.get("ccnn_cc_ratio", math.nan) for r in rows],
            "cc_rms_error_m": [r.get("cc_rms_error_m", math.nan) for r in rows],
            "ccnn_rms_error_m": [r.get("ccnn_rms_error_m", math.nan) for r in rows],
            "selected_model": [r.get("selected_model", "") for r in rows],
            "trends": {}, "flagged": []}
        if len(rows) < 2:
            not_analysed[name] = ("no complete log" if not rows else
                                  "one complete log (a trend needs two dates)")
        days = _days(entry["dates"]) if rows else np.zeros(0)
        for p in params:
            have = [r for r in rows if p in r and np.isfinite(float(r[p]))]
            if not have:
                continue
            x = np.array([float(r[p]) for r in rows])
            s = np.array([float(r[f"{p}_std"]) for r in rows])
            slope, slope_std = _trend(days, x, s)
            pairs = list(zip(have, have[1:], strict=False))
            if len(have) > 2:
                pairs.append((have[0], have[-1]))
            changes = [_change(p, a, b, settings) for a, b in pairs]
            entry["trends"][p] = {"values": x.tolist(), "std": s.tolist(),
                                  "slope_per_day": slope, "slope_std_per_day": slope_std,
                                  "changes": changes}
            for c in changes:
                if c["flagged"]:
                    flags.append({"actuator": name, **c})
                    entry["flagged"].append(p)
        entry["flagged"] = sorted(set(entry["flagged"]))
        actuators[name] = entry
    outliers, fleet = _outliers(ok, [*params, "ccnn_cc_ratio"], settings)
    return {"format": "frictionnet-fleet-drift", "format_version": 1,
            "settings": settings.to_dict(params), "parameters": params,
            "drifting_actuators": sorted({f["actuator"] for f in flags}),
            "flags": flags, "outliers": outliers, "fleet": fleet, "actuators": actuators,
            "not_analysed": not_analysed}


def _outliers(ok: pd.DataFrame, params: list[str], settings: DriftSettings
              ) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    latest = ok.groupby("actuator", sort=True).tail(1)
    found: list[dict[str, Any]] = []
    fleet: dict[str, Any] = {}
    for p in params:
        if p not in latest.columns:
            continue
        sub = latest[np.isfinite(latest[p].to_numpy(dtype=float))]
        if len(sub) < settings.min_fleet:
            fleet[p] = {"n": int(len(sub)), "skipped": f"fewer than {settings.min_fleet} "
                                                       "actuators with a complete log"}
            continue
        z, med, scale = robust_z(sub[p].to_numpy(dtype=float))
        fleet[p] = {"n": int(len(sub)), "median": med, "robust_scale": scale}
        thr = settings.threshold(p).of(med) if p != "ccnn_cc_ratio" else 0.0
        for (_, r), zi in zip(sub.iterrows(), z, strict=True):
            dev = abs(float(r[p]) - med)
            sig = float(r.get(f"{p}_std", 0.0))
            sig = sig if math.isfinite(sig) else math.inf
            if np.isfinite(zi) and abs(zi) > settings.outlier_z and dev > thr \
                    and dev > settings.k_sigma * sig:
                found.append({"actuator": r["actuator"], "date": r["date"], "parameter": p,
                              "value": float(r[p]), "robust_z": float(zi), "median": med,
                              "robust_scale": scale, "std": sig})
    return found, fleet
