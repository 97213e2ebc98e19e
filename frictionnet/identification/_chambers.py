"""The chamber fit: bulk modulus, valve gain and leakage by stacked least squares on the two
chamber-pressure equations, the dead-zone edges by a bounded search of its residual.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError
from ..params import CylinderParams, ValveParams
from ..rig import spool_mean_opening
from ._mechanics import N_BLOCKS
from ._result import Findings, entry
from ._settings import IdentifySettings
from ._signals import Signals, dilate, lowpass
from ._stats import autocorr_time, jackknife_std, ls_std

__all__ = ["Chambers", "ChamberFit", "fit_chambers", "search_edges", "polish_edges",
           "profile_interval", "chamber_groups"]

_SQRT2 = math.sqrt(2.0)


def _signed_sqrt(d: np.ndarray) -> np.ndarray:
    return np.sign(d) * np.sqrt(np.abs(d))


class Chambers:
    """Stacked chamber regression for a given pair of dead-zone edges."""

    def __init__(self, sig: Signals, keep: np.ndarray, cylinder: CylinderParams,
                 valve: ValveParams, *, pre_cutoff_hz: float, cutoff_hz: float,
                 free: dict[str, bool]) -> None:
        ts = sig.ts
        c = cylinder
        pa = lowpass(sig.pa, pre_cutoff_hz, ts)
        pb = lowpass(sig.pb, pre_cutoff_hz, ts)
        y = lowpass(sig.y, pre_cutoff_hz, ts)
        # forward differences over [t_k, t_k+1], mid-interval states; command uc[k]
        dpa, dpb = np.diff(pa) / ts, np.diff(pb) / ts
        v = np.diff(y) / ts
        pam, pbm, ym = 0.5 * (pa[1:] + pa[:-1]), 0.5 * (pb[1:] + pb[:-1]), 0.5 * (y[1:] + y[:-1])
        ucs = np.clip(sig.uc_applied[:-1], -valve.u_max_V, valve.u_max_V)
        self.ucs = ucs
        # a valve with spool dynamics: the flows see the spool's mean opening over each
        # period, a linear filter of the held opening (applied after the dead zone)
        self.valve = valve
        va = 0.5 * c.volume_m3 + c.area_m2 * ym
        vb = 0.5 * c.volume_m3 - c.area_m2 * ym
        ps, p0 = c.supply_pressure_Pa, c.return_pressure_Pa
        # √Δp factors for an opening of each sign
        self.ga_pos, self.ga_neg = _signed_sqrt(ps - pam), _signed_sqrt(pam - p0)
        self.gb_pos, self.gb_neg = _signed_sqrt(pbm - p0), _signed_sqrt(ps - pbm)
        self.ts, self.cutoff_hz = ts, cutoff_hz
        self.free = free
        self.known = {"inv_beta": 1.0 / c.bulk_modulus_Pa, "ks": c.valve_gain,
                      "cl": c.leakage_m3_per_s_Pa}
        filt = self._filt
        target = filt(c.area_m2 * v)
        dp = pam - pbm
        # (column name, chamber a column, chamber b column), filtered
        self.cols_a = {"inv_beta": filt(-va * dpa), "cl": filt(-dp)}
        self.cols_b = {"inv_beta": filt(vb * dpb), "cl": filt(-dp)}
        self.target = target
        # rows used: the interval k is good when both ends are good, widened by the settling
        # of the parallel filter
        good = keep[:-1] & keep[1:]
        good &= ~dilate(~good, int(round(1.5 / (cutoff_hz * ts))))
        n_edge = int(round(3.0 / (cutoff_hz * ts)))
        good[:n_edge] = good[-n_edge:] = False
        # the filtered columns are band-limited: ~12 samples per period of the cut-off
        # carry all their information
        step = max(1, int(0.1 / (cutoff_hz * ts)))
        self.rows = np.flatnonzero(good)[::step]
        if self.rows.size < 100:
            raise InputError(f"log: only {self.rows.size} usable samples for the chamber "
                             "equations (stroke ends, saturation, faults left out)")
        self.names = [n for n in ("inv_beta", "ks", "cl") if free[n]]

    def _filt(self, x: np.ndarray) -> np.ndarray:
        return lowpass(x, self.cutoff_hz, self.ts)

    def _spool(self, x: np.ndarray) -> np.ndarray:
        return spool_mean_opening(x, self.valve, self.ts)

    def _flow_cols(self, ce: float, cd: float) -> tuple[np.ndarray, np.ndarray]:
        u = self.ucs
        ue = self._spool(np.where(u > cd, u - cd, np.where(u < ce, u - ce, 0.0)))
        pos = ue >= 0
        qa = _SQRT2 * ue * np.where(pos, self.ga_pos, self.ga_neg)
        qb = _SQRT2 * ue * np.where(pos, self.gb_pos, self.gb_neg)
        return self._filt(qa), self._filt(qb)

    def edge_cols(self, ce: float, cd: float) -> tuple[np.ndarray, ...]:
        """∂(flow column)/∂cd and ∂/∂ce (filtered), for the edges' covariance."""
        u = self.ucs
        above = self._spool((u > cd).astype(float))
        below = self._spool((u < ce).astype(float))
        out = []
        for ind, ga, gb in ((above, self.ga_pos, self.gb_pos), (below, self.ga_neg,
                                                                self.gb_neg)):
            out += [self._filt(-_SQRT2 * ind * ga), self._filt(-_SQRT2 * ind * gb)]
        return tuple(out)

    def system(self, ce: float, cd: float) -> tuple[np.ndarray, np.ndarray, list[str]]:
        qa, qb = self._flow_cols(ce, cd)
        r = self.rows
        cols_a = {**self.cols_a, "ks": qa}
        cols_b = {**self.cols_b, "ks": qb}
        ya, yb = self.target[r].copy(), self.target[r].copy()
        for name in ("inv_beta", "ks", "cl"):
            if not self.free[name]:  # known: move to the target side
                ya -= self.known[name] * cols_a[name][r]
                yb -= self.known[name] * cols_b[name][r]
        X = np.vstack([np.column_stack([cols_a[n][r] for n in self.names]),
                       np.column_stack([cols_b[n][r] for n in self.names])]) \
            if self.names else np.zeros((2 * r.size, 0))
        return X, np.concatenate([ya, yb]), self.names

    def solve(self, ce: float, cd: float) -> tuple[np.ndarray, float, np.ndarray, np.ndarray]:
        X, y, _ = self.system(ce, cd)
        if X.shape[1] == 0:
            return np.zeros(0), float(y @ y), X, y
        scale = np.linalg.norm(X, axis=0)
        scale[scale == 0] = 1.0
        theta, *_ = np.linalg.lstsq(X / scale, y, rcond=None)
        theta = theta / scale
        r = y - X @ theta
        return theta, float(r @ r), X, y

    def cost(self, ce: float, cd: float) -> float:
        """Stacked residual ‖y − Xθ‖² at the LS θ (normal equations: fast, for the search)."""
        X, y, _ = self.system(ce, cd)
        if X.shape[1] == 0:
            return float(y @ y)
        scale = np.linalg.norm(X, axis=0)
        scale[scale == 0] = 1.0
        Xs = X / scale
        g = Xs.T @ Xs
        b = Xs.T @ y
        try:
            theta = np.linalg.solve(g, b)
        except np.linalg.LinAlgError:
            theta = np.linalg.lstsq(Xs, y, rcond=None)[0]
        # edges whose fit needs 1/β ≤ 0 or Ks ≤ 0 are not physical: worse than no model
        for name in ("inv_beta", "ks"):
            if name in self.names and not theta[self.names.index(name)] > 0:
                return 10.0 * float(y @ y)
        return max(float(y @ y - b @ theta), 0.0)


def _edge_bounds(valve: ValveParams, span_V: float) -> dict[str, tuple[float, float]]:
    ce, cd = valve.ce_V, valve.cd_V
    lo_ce = max(min(ce - span_V, 2.0 * ce), -0.5 * valve.u_max_V)
    hi_cd = min(max(cd + span_V, 2.0 * cd), 0.5 * valve.u_max_V)
    return {"ce": (lo_ce, 0.0), "cd": (0.0, hi_cd)}


def polish_edges(ch: Chambers, valve: ValveParams, ce0: float, cd0: float, *, span_V: float,
                 step_V: float = 0.05, maxfev: int = 80) -> tuple[float, float, float]:
    """Nelder–Mead on the stacked residual from the edges (ce0, cd0) [V] within the bounds of
    `search_edges`; (ce, cd, residual ‖y − Xθ‖²). A local search: for a log whose edges
    are already known to lie near (ce0, cd0) (the delay search's other candidates).
    """
    from scipy.optimize import minimize

    b = _edge_bounds(valve, span_V)
    (lo_ce, hi_ce), (lo_cd, hi_cd) = b["ce"], b["cd"]
    x0 = np.array([min(max(ce0, lo_ce), hi_ce), min(max(cd0, lo_cd), hi_cd)])
    s_ref = max(ch.cost(x0[0], x0[1]), 1e-300)

    def f(x: np.ndarray) -> float:
        return ch.cost(min(max(x[0], lo_ce), hi_ce), min(max(x[1], lo_cd), hi_cd)) / s_ref

    simplex = np.array([x0, x0 + [-step_V, 0.0], x0 + [0.0, step_V]])
    res = minimize(f, x0, method="Nelder-Mead", bounds=[b["ce"], b["cd"]],
                   options={"initial_simplex": simplex, "xatol": 5e-4, "fatol": 1e-7,
                            "maxfev": maxfev})
    x = res.x if res.fun <= 1.0 else x0
    return float(x[0]), float(x[1]), float(min(res.fun, 1.0) * s_ref)


def search_edges(ch: Chambers, valve: ValveParams, *, free: bool, span_V: float
                  ) -> tuple[float, float, dict[str, Any]]:
    """Dead-zone edges minimising the stacked residual: a 2-D grid, then Nelder–Mead."""
    from scipy.optimize import minimize

    ce, cd = valve.ce_V, valve.cd_V
    if not free:
        return ce, cd, {}
    bounds = _edge_bounds(valve, span_V)
    lo_ce, hi_cd = bounds["ce"][0], bounds["cd"][1]
    n_eval = 0

    s_ref = [1.0]

    def f(x: np.ndarray) -> float:
        nonlocal n_eval
        n_eval += 1
        return ch.cost(min(max(x[0], lo_ce), 0.0), min(max(x[1], 0.0), hi_cd)) / s_ref[0]

    g_ce = np.linspace(lo_ce, 0.0, 13)
    g_cd = np.linspace(0.0, hi_cd, 13)
    costs = np.array([[f(np.array([a, b])) for b in g_cd] for a in g_ce])
    s_ref[0] = max(float(costs.min()), 1e-300)
    costs = costs / s_ref[0]
    step = max(g_ce[1] - g_ce[0], g_cd[1] - g_cd[0])
    # the residual's valley is narrow and not always convex: Nelder–Mead from the three
    # best grid points, the best result
    best = None
    for flat in np.argsort(costs, axis=None)[:3]:
        i, j = np.unravel_index(int(flat), costs.shape)
        x0 = np.array([g_ce[i], g_cd[j]])
        simplex = np.array([x0, x0 + [0.5 * step, 0.0], x0 + [0.0, 0.5 * step]])
        res = minimize(f, x0, method="Nelder-Mead", bounds=[bounds["ce"], bounds["cd"]],
                       options={"initial_simplex": simplex, "xatol": 5e-4, "fatol": 1e-7,
                                "maxfev": 200})
        if best is None or res.fun < best.fun:
            best = res
    ce, cd = float(best.x[0]), float(best.x[1])
    return ce, cd, {"evaluations": n_eval, "bounds_V": bounds}


def profile_interval(ch: Chambers, name: str, ce: float, cd: float, s_min: float,
                      threshold: float, bounds: tuple[float, float]) -> tuple[float, float]:
    """Edge values whose stacked residual stays within ``threshold``·s_min (the other fixed)."""
    from scipy.optimize import brentq

    best = ce if name == "ce" else cd

    def excess(x: float) -> float:
        c = ch.cost(x, cd) if name == "ce" else ch.cost(ce, x)
        return c - threshold * s_min

    out = []
    for direction, limit in ((-1, bounds[0]), (1, bounds[1])):
        step, x = 0.002, best
        found = None
        while (x - limit) * direction < 0:
            x_new = best + direction * step
            if (x_new - limit) * direction >= 0:
                x_new = limit
            if excess(x_new) > 0:
                found = brentq(excess, min(x, x_new), max(x, x_new), xtol=1e-4)
                break
            x, step = x_new, 2.0 * step
        out.append(limit if found is None else float(found))
    return out[0], out[1]


def chamber_groups(groups: set[str]) -> dict[str, bool]:
    """Which chamber unknowns (1/β, Ks, Cl) the free parameter groups leave free."""
    return {"inv_beta": "bulk_modulus" in groups, "ks": "valve_gain" in groups,
            "cl": "leakage" in groups}


@dataclass(frozen=True)
class ChamberFit:
    """The chamber step's changes of the twin's cylinder and valve fields."""

    cylinder: dict[str, float]
    valve: dict[str, float]


def fit_chambers(sig: Signals, keep: np.ndarray, cylinder: CylinderParams, valve: ValveParams,
                 groups: set[str], settings: IdentifySettings, findings: Findings, *,
                 prepared: tuple[Chambers, tuple[float, float, dict[str, Any]]] | None = None
                 ) -> ChamberFit:
    """Step 2 of `identify`: 1/β, Ks, Cl for given edges, the edges by a bounded search, the
    σ of all from the Jacobian (autocorrelation-inflated) and a jackknife, the edges' 2σ
    interval from the residual's profile; records estimates, assumed parameters and
    ``details["chambers"]`` in ``findings``. ``prepared``: the regression of this log and
    the edge search's result (ce, cd, info), when the delay search already made them.
    """
    estimates, assumed = findings.estimates, findings.assumed
    free_ch = chamber_groups(groups)
    ce, cd = valve.ce_V, valve.cd_V
    new_cyl: dict[str, float] = {}
    if not (any(free_ch.values()) or "deadzone" in groups):
        for f in ("bulk_modulus_Pa", "valve_gain", "leakage_m3_per_s_Pa", "ce_V", "cd_V"):
            assumed[f] = "given (not free)"
        return ChamberFit(cylinder=new_cyl, valve={"ce_V": min(ce, 0.0), "cd_V": max(cd, 0.0)})
    cutoff = settings.chamber_cutoff_hz
    if prepared is not None:  # the delay search's regression and edges at this delay
        ch, (ce, cd, search) = prepared
    else:
        ch = Chambers(sig, keep, cylinder, valve, pre_cutoff_hz=settings.pre_cutoff_hz,
                      cutoff_hz=cutoff, free=free_ch)
        ce, cd, search = search_edges(ch, valve, free="deadzone" in groups,
                                      span_V=settings.edge_span_V)
    theta, s_min, X, y = ch.solve(ce, cd)
    resid = y - X @ theta if X.shape[1] else y
    n_rows = ch.rows.size
    # covariance: LS on (θ, edges) with the Jacobian, inflated by the autocorrelation
    tau = max(autocorr_time(resid[:n_rows], int(3.0 / (cutoff * sig.ts))),
              autocorr_time(resid[n_rows:], int(3.0 / (cutoff * sig.ts))))
    names = list(ch.names)
    J = X
    ks_hat = theta[names.index("ks")] if "ks" in names else cylinder.valve_gain
    if "deadzone" in groups:
        d_cd_a, d_cd_b, d_ce_a, d_ce_b = ch.edge_cols(ce, cd)
        r = ch.rows
        J = np.column_stack([X, ks_hat * np.concatenate([d_ce_a[r], d_ce_b[r]]),
                             ks_hat * np.concatenate([d_cd_a[r], d_cd_b[r]])])
        names = [*names, "ce", "cd"]
    ls = ls_std(J, resid, tau)
    block = np.concatenate([ch.rows, ch.rows]) * N_BLOCKS // sig.t.size
    jk = jackknife_std(J, resid, block, N_BLOCKS) if J.shape[1] else ls
    std = dict(zip(names, np.maximum(ls, jk), strict=True))
    val = dict(zip(ch.names, theta, strict=True))
    src = "chambers: (v/β)·ṗ = ±Q(ue) ∓ A·ẏ ∓ Cl·pΔ (stacked LS)"
    findings.details["chambers"] = {
        "samples": int(n_rows),
        "relative_error": float(math.sqrt(s_min) / max(np.linalg.norm(y), 1e-300)),
        "autocorrelation_time_samples": tau, **search}
    if free_ch["inv_beta"]:
        inv_b = val["inv_beta"]
        if not inv_b > 0:
            raise InputError(f"{sig.source}: the chamber regression gave a non-positive 1/β; "
                             "the pressures do not follow the valve command (check the "
                             "columns and their units, the computation delay delay_samples, "
                             "the valve's spool dynamics, and that the log moves with the "
                             "valve open beyond its dead zone)")
        beta = 1.0 / inv_b
        new_cyl["bulk_modulus_Pa"] = beta
        estimates["bulk_modulus_Pa"] = entry(beta, std["inv_beta"] * beta * beta,
                                             cylinder.bulk_modulus_Pa, "Pa", src,
                                             note="with the volume v given")
    else:
        assumed["bulk_modulus_Pa"] = "given (not free)"
    if free_ch["ks"]:
        if not val["ks"] > 0:
            raise InputError(f"{sig.source}: the chamber regression gave a non-positive valve "
                             "gain; check the command column 'uc' and its sign")
        new_cyl["valve_gain"] = val["ks"]
        estimates["valve_gain"] = entry(val["ks"], std["ks"], cylinder.valve_gain,
                                        "m⁴ V⁻¹ s⁻¹ N^-1/2", src)
    else:
        assumed["valve_gain"] = "given (not free)"
    if free_ch["cl"]:
        new_cyl["leakage_m3_per_s_Pa"] = max(val["cl"], 0.0)
        estimates["leakage_m3_per_s_Pa"] = entry(val["cl"], std["cl"],
                                                 cylinder.leakage_m3_per_s_Pa, "m³/(s·Pa)", src)
    else:
        assumed["leakage_m3_per_s_Pa"] = "given (not free)"
    if "deadzone" in groups:
        threshold = 1.0 + 4.0 * tau / max(1, y.size)
        for name, value, start in (("ce_V", ce, valve.ce_V), ("cd_V", cd, valve.cd_V)):
            key = name[:2]
            lo, hi = profile_interval(ch, key, ce, cd, s_min, threshold,
                                      search["bounds_V"][key])
            interval = (min(lo, value - 2.0 * std[key]), max(hi, value + 2.0 * std[key]))
            estimates[name] = entry(value, std[key], start, "V",
                                    "chambers: bounded search of the stacked residual",
                                    interval_2sigma=list(interval))
    else:
        assumed["ce_V"] = assumed["cd_V"] = "given (not free)"
    return ChamberFit(cylinder=new_cyl, valve={"ce_V": min(ce, 0.0), "cd_V": max(cd, 0.0)})
