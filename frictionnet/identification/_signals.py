"""The logged run as identification uses it: read once (`frictionnet.data.read_log`), the
applied valve command, the zero-phase filters and the samples the fits may use.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import Any

import numpy as np

from ..control import apply_valve_deadzone
from ..data import EXTRA_COLUMNS, LogData, read_log
from ..errors import InputError, ParameterError
from ..params import CylinderParams, ValveParams

__all__ = ["Signals", "read_signals", "lowpass", "dilate", "usable_samples", "declared_delay"]

#: Fewest samples a log must have to be identified (a few seconds of motion).
MIN_SAMPLES = 2000


@dataclass(frozen=True)
class Signals:
    """The logged run in SI units.

    Attributes
    ----------
    t, y, pa, pb, uc : ndarray
        Time [s], position [m], chamber pressures [Pa], valve command [V] as logged.
    yd : ndarray or None
        The reference [m] (None: not logged).
    fault : ndarray of bool
        Controller fault rows (left out of the fits).
    ts : float
        Sample period [s].
    metadata : dict
        The log's metadata (``LOG.json``), ``{}`` when there is none.
    delay : int
        Computation delay of the logged rig [samples].
    source : str
        How messages name the log.
    file : str
        The log file's path ("" for a log given in memory).
    """

    t: np.ndarray
    y: np.ndarray
    pa: np.ndarray
    pb: np.ndarray
    uc: np.ndarray
    yd: np.ndarray | None
    fault: np.ndarray
    ts: float
    metadata: dict[str, Any]
    delay: int = 0
    source: str = "log"
    file: str = ""

    @property
    def uc_applied(self) -> np.ndarray:
        """The command that reaches the valve in each period: uc delayed by ``delay``
        samples (0 V before the first command arrives), as the rig's card applies it.
        """
        if self.delay == 0:
            return self.uc
        return np.concatenate([np.zeros(min(self.delay, self.uc.size)),
                               self.uc[: max(0, self.uc.size - self.delay)]])

    def valve_opening(self, valve: ValveParams) -> np.ndarray:
        """The opening ue [V] ``valve`` saw in each period: `uc_applied` saturated to
        ±u_max, dead zone removed (what the replays apply).
        """
        return apply_valve_deadzone(np.clip(self.uc_applied, -valve.u_max_V, valve.u_max_V),
                                    valve=valve)

    @cached_property
    def smooth_y(self) -> np.ndarray:
        """Y [m] through a zero-phase 50 Hz low-pass: the replays' start states."""
        return lowpass(self.y, 50.0, self.ts)

    @cached_property
    def smooth_velocity(self) -> np.ndarray:
        """ẏ [m/s], central differences of `smooth_y` (start states, window selection)."""
        return np.gradient(self.smooth_y, self.ts)


def read_signals(log: Any, *, delay_samples: int = 0) -> Signals:
    """The signals of ``log``, read once.

    Parameters
    ----------
    log : path-like, LogData, SimulationLog or pandas.DataFrame
        A log file (read by `frictionnet.data.read_log` with its defaults and
        ``extra=EXTRA_COLUMNS``), a log already read (a `LogData`, e.g. with a column mapping
        and units, read with ``extra=EXTRA_COLUMNS``), or a log in memory.
        Columns ``t``, ``y``, ``pa``, ``pb``, ``uc`` (or ``u``), optionally ``yd`` and
        ``fault``; uniform sampling.
    delay_samples : int
        Computation delay of the logged rig [samples] (`identify` finds it: see
        `frictionnet.identification._delay`).

    Returns
    -------
    Signals

    Raises
    ------
    InputError
        Unreadable log, missing or bad columns (the message names the file, row and column),
        a force column instead of the pressures, fewer than 2000 samples.
    ParameterError
        A bad ``delay_samples``.
    """
    if isinstance(log, LogData):
        data = log
    elif isinstance(log, str | os.PathLike) or hasattr(log, "frame") or hasattr(log, "columns"):
        data = read_log(log, extra=EXTRA_COLUMNS)
    else:
        raise ParameterError("log", "expected a log file, LogData, SimulationLog or DataFrame, "
                                    f"got {type(log).__name__}")
    frame, where = data.frame, data.source
    if data.input_kind != "pressures":
        raise InputError(f"{where}: identification needs the chamber pressures pa and pb, not "
                         "a force column")
    command = "uc" if "uc" in frame.columns else "u" if "u" in frame.columns else None
    if command is None:
        raise InputError(f"{where}: missing column 'uc' (or 'u'), the valve command (map it "
                         "with --column uc=SOURCE)")
    if len(frame) < MIN_SAMPLES:
        raise InputError(f"{where}: {len(frame)} samples, too few to identify (need ≥ "
                         f"{MIN_SAMPLES}, a few seconds of motion)")
    metadata = dict(data.metadata or {})
    if isinstance(delay_samples, bool) or not isinstance(delay_samples, int | np.integer) \
            or delay_samples < 0:
        raise ParameterError("delay_samples", f"must be an integer ≥ 0, got {delay_samples!r}")

    def col(name: str) -> np.ndarray | None:
        return frame[name].to_numpy(dtype=float) if name in frame.columns else None

    fault = col("fault")
    return Signals(t=col("t"), y=col("y"), pa=col("pa"), pb=col("pb"), uc=col(command),
                   yd=col("yd"), fault=np.zeros(len(frame), bool) if fault is None else fault != 0,
                   ts=float(data.sample_period_s), metadata=metadata, delay=int(delay_samples),
                   source=where, file="" if data.path is None else str(data.path))


def lowpass(x: np.ndarray, cutoff_hz: float, ts: float, order: int = 4) -> np.ndarray:
    """Zero-phase Butterworth low-pass (`scipy.signal.sosfiltfilt`) along axis 0."""
    from scipy.signal import sosfiltfilt

    return sosfiltfilt(_butter_sos(int(order), float(cutoff_hz), float(ts)), x, axis=0)


@lru_cache(maxsize=64)
def _butter_sos(order: int, cutoff_hz: float, ts: float) -> np.ndarray:
    """`scipy.signal.butter` sections, designed once per (order, cut-off, period)."""
    from scipy.signal import butter

    return butter(order, cutoff_hz, fs=1.0 / ts, output="sos")  # (scipy only reads it)


def dilate(bad: np.ndarray, n: int) -> np.ndarray:
    """Widen every True sample by ``n`` samples on both sides."""
    if n <= 0 or not bad.any():
        return bad
    kernel = np.ones(2 * n + 1)
    return np.convolve(bad.astype(float), kernel, mode="same") > 0.5


def usable_samples(sig: Signals, cylinder: CylinderParams, valve: ValveParams,
                   stroke_margin: float) -> tuple[np.ndarray, dict[str, int]]:
    """Samples the fits may use, and how many were left out for each reason.

    Left out: |y| beyond ``stroke_margin``·v/(2A), the applied command at saturation
    (|uc| ≥ u_max), controller faults; each widened by 50 ms (the filters' settling).
    """
    stroke = stroke_margin * cylinder.singular_position_m
    bad = (np.abs(sig.y) >= stroke) | (np.abs(sig.uc_applied) >= valve.u_max_V) | sig.fault
    keep = ~dilate(bad, int(round(0.05 / sig.ts)))
    left_out = {"stroke_end": int(np.count_nonzero(np.abs(sig.y) >= stroke)),
                "saturation": int(np.count_nonzero(np.abs(sig.uc) >= valve.u_max_V)),
                "fault": int(np.count_nonzero(sig.fault))}
    return keep, left_out


def declared_delay(metadata: dict[str, Any]) -> int | None:
    """The computation delay a log's metadata declares (``rig.delay_samples``), or None."""
    value = (metadata.get("rig") or {}).get("delay_samples") if isinstance(
        metadata.get("rig"), dict) else None
    if isinstance(value, bool) or not isinstance(value, int | float) or not value >= 0 \
            or int(value) != value:
        return None
    return int(value)
