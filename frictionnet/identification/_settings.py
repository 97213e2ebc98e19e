"""The tuning of an identification (`IdentifySettings`) and the parameter groups it may free."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from ..errors import ParameterError
from ..params import check_finite, check_positive

__all__ = ["IdentifySettings", "FREE_GROUPS", "check_free"]

#: Parameter groups that `identify` can estimate (``free=``).
FREE_GROUPS = ("mass", "friction", "bulk_modulus", "valve_gain", "leakage", "deadzone",
               "sensor_noise")


@dataclass(frozen=True)
class IdentifySettings:
    """Filters, windows and steps of `identify` (docs/SPEC.md §9 explains each choice).

    Parameters
    ----------
    mech_cutoff_hz : float
        Zero-phase low-pass of the sliding-samples static fit that starts the friction fit
        [Hz].
    friction_cutoff_hz : float
        Zero-phase low-pass (parallel filter) of the mechanical fit [Hz].
    state_cutoff_hz : float
        Bandwidth of the velocity the friction model is run along [Hz] (the fit is repeated
        at 1.75× this bandwidth and the change enters the standard deviations).
    min_speed_m_per_s : float
        Samples slower than this are left out of the static start fit [m/s] (at least
        0.03 m/s is used).
    pre_cutoff_hz : float
        Zero-phase pre-filter of the pressures and position in the chamber fit [Hz].
    chamber_cutoff_hz : float
        Zero-phase low-pass (parallel filter) of the chamber fit [Hz].
    stroke_margin : float
        Samples with |y| above this fraction of v/(2A) are left out (0 < margin < 1).
    edge_span_V : float
        The dead-zone edges are searched within ±max(span, |edge|) of the start [V].
    window_s : float
        Window length of the open-loop validation replay [s].
    refine : bool
        Refine the free mass and bulk modulus by simulation error (the logged command
        replayed on the twin over short windows of fast sliding); kept only when it lowers
        the replay error. Default True: it removes the 1–5 % mass bias of the equation error.
    refine_window_s : float
        Length of the refinement's windows [s].
    refine_min_speed_m_per_s : float
        The refinement's windows slide at least this fast throughout [m/s].
    instrumental_variables : bool
        Re-solve the linear part of the mechanical fit (M, viscous coefficient, offset) by
        instrumental variables (IDIM-IV) from a noise-free closed-loop simulation of the
        twin (needs a reference; skipped otherwise). Default False: measured gain small.
    iv_iterations : int
        Simulate → re-solve iterations of the instrumental-variable step (≥ 0).
    max_delay_samples : int
        Longest computation delay the delay search considers [samples] (≥ 0): candidates
        0, 1, … are scanned up to two past the best or this bound.
    """

    mech_cutoff_hz: float = 15.0
    friction_cutoff_hz: float = 20.0
    state_cutoff_hz: float = 200.0
    min_speed_m_per_s: float = 3e-3
    pre_cutoff_hz: float = 300.0
    chamber_cutoff_hz: float = 8.0
    stroke_margin: float = 0.9
    edge_span_V: float = 1.5
    window_s: float = 1.0
    refine: bool = True
    refine_window_s: float = 0.1
    refine_min_speed_m_per_s: float = 0.05
    instrumental_variables: bool = False
    iv_iterations: int = 2
    max_delay_samples: int = 5

    def __post_init__(self) -> None:
        check_finite(self)
        check_positive(self, "mech_cutoff_hz", "friction_cutoff_hz", "state_cutoff_hz",
                       "pre_cutoff_hz", "chamber_cutoff_hz", "edge_span_V", "window_s",
                       "refine_window_s", "refine_min_speed_m_per_s")
        if not self.min_speed_m_per_s >= 0:
            raise ParameterError("IdentifySettings.min_speed_m_per_s",
                                 f"must be ≥ 0, got {self.min_speed_m_per_s!r}")
        if not 0 < self.stroke_margin < 1:
            raise ParameterError("IdentifySettings.stroke_margin",
                                 f"must be in (0, 1), got {self.stroke_margin!r}")
        for name in ("iv_iterations", "max_delay_samples"):
            n = getattr(self, name)
            if isinstance(n, bool) or not isinstance(n, int) or n < 0:
                raise ParameterError(f"IdentifySettings.{name}",
                                     f"must be an integer ≥ 0, got {n!r}")
        for name in ("refine", "instrumental_variables"):
            if not isinstance(getattr(self, name), bool):
                raise ParameterError(f"IdentifySettings.{name}",
                                     f"must be True or False, got {getattr(self, name)!r}")

    def check_sampling(self, ts_s: float) -> None:
        """Raise `ParameterError` when a cut-off is not below the log's Nyquist frequency."""
        nyq = 0.5 / ts_s
        for name in ("mech_cutoff_hz", "pre_cutoff_hz", "chamber_cutoff_hz"):
            if not getattr(self, name) < nyq:
                raise ParameterError(f"IdentifySettings.{name}",
                                     f"must be below the Nyquist frequency {nyq:g} Hz")

    def replace(self, **changes: Any) -> IdentifySettings:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Field values, for the report."""
        return dataclasses.asdict(self)


def check_free(free: Iterable[str] | str | None) -> set[str]:
    """The parameter groups of ``free`` (None: all of `FREE_GROUPS`; a str is split at
    commas); `ParameterError` naming an unknown one.
    """
    if free is None:
        return set(FREE_GROUPS)
    if isinstance(free, str):
        free = [s for s in free.split(",") if s.strip()]
    out = set()
    for name in free:
        name = name.strip()
        if name not in FREE_GROUPS:
            raise ParameterError("free", f"unknown parameter group {name!r} (known: "
                                         f"{', '.join(FREE_GROUPS)})")
        out.add(name)
    return out
