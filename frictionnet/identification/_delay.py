"""The computation delay of the logged rig, found from the log: the chamber fit's residual at
whole-sample delays 0, 1, 2, … (the command logged at k reaching the valve at k + N), and
the check of a declared or forced delay against it.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..params import CylinderParams, ValveParams
from ._chambers import Chambers, chamber_groups, polish_edges, search_edges
from ._settings import IdentifySettings
from ._signals import Signals, usable_samples

__all__ = ["DelayChoice", "choose_delay", "check_delay_request", "CLEAR_RATIO"]

_log = logging.getLogger(__name__)

#: A delay's chamber-fit residual this many times the best one's is clearly worse.
CLEAR_RATIO = 1.25

_CRITERION = ("relative residual of the stacked chamber least squares at each whole-sample "
              "delay (1/β, Ks, Cl refitted; dead-zone edges searched at the reference "
              "delay, re-polished at the others)")


@dataclass(frozen=True)
class DelayChoice:
    """The delay `identify` uses and its evidence.

    Attributes
    ----------
    delay : int
        Computation delay [samples].
    info : dict
        The report's ``details["delay"]``: method, candidates and their residuals, margin,
        declared values.
    warnings : list of str
        Contradictions and limits (also logged).
    prepared : tuple or None
        (`Chambers`, (ce, cd, search info)) at the chosen delay, for `fit_chambers`.
    """

    delay: int
    info: dict[str, Any]
    warnings: list[str] = field(default_factory=list)
    prepared: Any = None


def check_delay_request(value: Any) -> str | int | None:
    """``"auto"``, None or an integer ≥ 0; `ParameterError` otherwise."""
    if value is None or (isinstance(value, str) and value == "auto"):
        return value
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 0:
        raise ParameterError("delay_samples",
                             f"must be 'auto', None or an integer ≥ 0, got {value!r}")
    return int(value)


def _samples(n: int) -> str:
    return f"{n} sample{'' if n == 1 else 's'}"


def _pct(x: float) -> str:
    return f"{100.0 * x:.3g} %"


class _Scan:
    """The chamber regression of one log at several delays."""

    def __init__(self, sig: Signals, cylinder: CylinderParams, valve: ValveParams,
                 groups: set[str], settings: IdentifySettings) -> None:
        self.sig, self.cylinder, self.valve, self.settings = sig, cylinder, valve, settings
        self.free = chamber_groups(groups)
        self.edges_free = "deadzone" in groups
        self.results: dict[int, dict[str, Any]] = {}
        self.ref_edges = (valve.ce_V, valve.cd_V)

    def run(self, d: int, *, full: bool) -> dict[str, Any]:
        s = self.settings
        sig = dataclasses.replace(self.sig, delay=int(d))
        keep, _ = usable_samples(sig, self.cylinder, self.valve, s.stroke_margin)
        ch = Chambers(sig, keep, self.cylinder, self.valve, pre_cutoff_hz=s.pre_cutoff_hz,
                      cutoff_hz=s.chamber_cutoff_hz, free=self.free)
        search = None
        if full:
            ce, cd, info = search_edges(ch, self.valve, free=self.edges_free,
                                        span_V=s.edge_span_V)
            cost = ch.cost(ce, cd)
            search = (ce, cd, info)
            self.ref_edges = (ce, cd)
        elif self.edges_free:
            ce, cd, cost = polish_edges(ch, self.valve, *self.ref_edges, span_V=s.edge_span_V)
        else:
            ce, cd = self.valve.ce_V, self.valve.cd_V
            cost = ch.cost(ce, cd)
        norm = math.sqrt(2.0) * float(np.linalg.norm(ch.target[ch.rows]))
        out = {"relative_residual": math.sqrt(cost) / max(norm, 1e-300),
               "edges_V": (ce, cd), "full": full, "prepared": (ch, search) if full else None}
        self.results[int(d)] = out
        return out

    def residual(self, d: int) -> float:
        return self.results[d]["relative_residual"]

    def best(self) -> int:
        return min(self.results, key=self.residual)


def choose_delay(sig: Signals, cylinder: CylinderParams, valve: ValveParams,
                 groups: set[str], settings: IdentifySettings, *, requested: Any,
                 declared: dict[str, int]) -> DelayChoice:
    """The computation delay for `identify` and its evidence.

    Parameters
    ----------
    sig : Signals
        The log (its ``delay`` is ignored).
    cylinder, valve : CylinderParams, ValveParams
        The starting rig's (the fixed chamber parameters, the edges' search bounds).
    groups : set of str
        The free parameter groups.
    settings : IdentifySettings
        Filters of the chamber fit, ``max_delay_samples``.
    requested : "auto", int or None
        ``"auto"``: the delay whose chamber fit leaves the smallest residual; an int: that
        delay (forced); None: the declared one (the first of ``declared``, else 0).
    declared : dict
        Source (``"LOG.json"``, ``"start rig"``) -> the delay it declares [samples].

    Returns
    -------
    DelayChoice
        Candidates 0, 1, … are scanned up to two past the best (or ``max_delay_samples``),
        plus the forced and declared values; a forced or declared delay whose residual is
        `CLEAR_RATIO` times the best one's or more is warned about, as is an automatic
        choice with a smaller margin or at the end of the scan.
    """
    requested = check_delay_request(requested)
    n_max = settings.max_delay_samples
    if isinstance(requested, int):
        method, ref = "forced", requested
    elif requested is None:
        method, ref = "declared", next(iter(declared.values()), 0)
    else:
        method, ref = "auto", next(iter(declared.values()), 0)
    scan = _Scan(sig, cylinder, valve, groups, settings)
    scan.run(ref, full=True)
    d = 0
    while d <= n_max and d <= scan.best() + 2:
        if d not in scan.results:
            scan.run(d, full=False)
        d += 1
    for value in declared.values():
        if value not in scan.results:
            scan.run(value, full=False)
    best = scan.best()
    chosen = best if method == "auto" else ref
    if not scan.results[chosen]["full"]:  # the full edge search at the delay used
        scan.run(chosen, full=True)
        best = scan.best()
        if method == "auto":
            chosen = best
            if not scan.results[chosen]["full"]:
                scan.run(chosen, full=True)
    cands = sorted(scan.results)
    r_best = scan.residual(best)
    others = [scan.residual(c) for c in cands if c != chosen]
    r_next = min(others) if others else math.nan
    next_best = min((c for c in cands if c != chosen), key=scan.residual, default=None)
    margin = r_next / max(scan.residual(chosen), 1e-300) if others else math.nan
    info: dict[str, Any] = {
        "method": method, "chosen": chosen, "candidates": cands,
        "relative_residual": [scan.residual(c) for c in cands],
        "margin": margin, "next_best": next_best, "declared": dict(declared),
        "scanned_up_to": max(cands), "max_delay_samples": n_max, "criterion": _CRITERION}
    warnings: list[str] = []
    evidence = (f"chamber-fit residual {_pct(scan.residual(chosen))} at {_samples(chosen)}"
                + (f" against {_pct(r_next)} at {_samples(next_best)}"
                   if next_best is not None else ""))
    if method == "auto":
        _log.info("identify: computation delay %s, found from the log (%s, ×%.3g)",
                  _samples(chosen), evidence, margin)
        if others and margin < CLEAR_RATIO:
            warnings.append(f"the log barely determines the computation delay: {evidence} "
                            f"(×{margin:.3g}); force it with --delay N (delay_samples=N) if "
                            "you know it")
        if chosen == max(cands) and chosen == n_max and n_max > 0:
            warnings.append(f"the computation delay {_samples(chosen)} is the longest the "
                            f"search tried (max_delay_samples = {n_max}); the rig's may be "
                            "longer")
    elif best != chosen and scan.residual(chosen) >= CLEAR_RATIO * r_best:
        how = "forced (--delay / delay_samples)" if method == "forced" else "declared"
        warnings.append(f"the computation delay {_samples(chosen)} is {how}, but the log's "
                        f"chamber fit is ×{scan.residual(chosen) / r_best:.3g} better at "
                        f"{_samples(best)} (residual {_pct(scan.residual(chosen))} against "
                        f"{_pct(r_best)}); the twin is identified with {_samples(chosen)}")
    for source, value in declared.items():
        if value != chosen and scan.residual(value) >= CLEAR_RATIO * scan.residual(chosen) \
                and method == "auto":
            warnings.append(f"the log contradicts the computation delay {source} declares "
                            f"({_samples(value)}): chamber-fit residual "
                            f"{_pct(scan.residual(value))} against "
                            f"{_pct(scan.residual(chosen))} at {_samples(chosen)}, the delay "
                            "used")
    for w in warnings:
        _log.warning("identify: %s", w)
    info["warnings"] = warnings
    ch, search = scan.results[chosen]["prepared"]
    return DelayChoice(delay=chosen, info=info, warnings=warnings, prepared=(ch, search))
