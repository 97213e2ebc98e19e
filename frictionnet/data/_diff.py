"""Private: zero-phase smoothing and differentiation methods, in a small registry.

Every method turns a uniformly sampled position into filtered position, velocity and
acceleration with no phase lag (training is off-line, so non-causal filters are the right
tool, SPEC §5), offers the *same* zero-phase low-pass for the force/pressure channels (so that
``force − M·ÿ`` compares signals that went through identical filtering), and says how many
samples at each end its filter spoils.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any, Protocol

import numpy as np

from ..errors import ParameterError

__all__ = ["Differentiator", "register_differentiator", "get_differentiator",
           "differentiator_names", "noise_floor_cutoff_hz"]


class Differentiator(Protocol):
    """What a registered method provides (a frozen dataclass of its parameters)."""

    name: str

    def params(self) -> dict[str, Any]:
        """The method's parameters, for the patterns metadata."""
        ...

    def edge_samples(self, sample_period_s: float) -> int:
        """Samples spoiled by the filter at each end (dropped from the patterns)."""
        ...

    def differentiate(self, y: np.ndarray, sample_period_s: float
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Filtered position [m], velocity [m/s] and acceleration [m/s²]."""
        ...

    def smooth(self, x: np.ndarray, sample_period_s: float) -> np.ndarray:
        """The same zero-phase low-pass applied to a force or pressure channel."""
        ...

    # optional: ``fit_to(y, sample_period_s) -> Differentiator`` resolves parameters chosen
    # from the data (e.g. a cut-off); `make_patterns` calls it before differentiating.


_REGISTRY: dict[str, Callable[..., Differentiator]] = {}


def register_differentiator(name: str) -> Callable[[type], type]:
    """Class decorator adding a differentiation method under ``name``.

    The class is constructed with the method's keyword parameters and must implement the
    `Differentiator` protocol.
    """

    def deco(cls: type) -> type:
        cls.name = name
        _REGISTRY[name] = cls
        return cls

    return deco


def differentiator_names() -> list[str]:
    """Names of the registered methods."""
    return sorted(_REGISTRY)


def get_differentiator(name: str, **params: Any) -> Differentiator:
    """Build method ``name`` with ``params`` (unset ones take the method's defaults).

    Raises
    ------
    ParameterError
        Unknown method, unknown parameter or a value out of range.
    """
    if name not in _REGISTRY:
        raise ParameterError("method", f"unknown method {name!r} (known: "
                             f"{', '.join(differentiator_names())})")
    cls = _REGISTRY[name]
    try:
        return cls(**{k: v for k, v in params.items() if v is not None})
    except TypeError as exc:
        raise ParameterError("method", f"{name!r}: {exc}") from None


@register_differentiator("savgol")
@dataclass(frozen=True)
class SavgolDifferentiator:
    """Savitzky–Golay: local least-squares polynomial fits (scipy.signal.savgol_filter).

    Position, velocity and acceleration are the ``deriv=0, 1, 2`` outputs of one filter, so
    all three are consistent and centred; force channels get the ``deriv=0`` smoother.

    Parameters
    ----------
    window : int
        Window length [samples], odd (default 41: 41 ms at 1 kHz).
    polyorder : int
        Polynomial order, 2 ≤ polyorder < window (default 3).
    """

    window: int = 41
    polyorder: int = 3

    def __post_init__(self) -> None:
        if int(self.window) != self.window or self.window < 3 or self.window % 2 == 0:
            raise ParameterError("window", f"must be an odd integer ≥ 3, got {self.window}")
        if not 2 <= self.polyorder < self.window:
            raise ParameterError("polyorder", f"must be in [2, window), got {self.polyorder}")
        object.__setattr__(self, "window", int(self.window))
        object.__setattr__(self, "polyorder", int(self.polyorder))

    def params(self) -> dict[str, Any]:
        """The method's parameters."""
        return asdict(self)

    def edge_samples(self, sample_period_s: float) -> int:
        """Half a window at each end (there the fit is extrapolated)."""
        return self.window // 2

    def differentiate(self, y, sample_period_s):
        """Filtered position, velocity and acceleration."""
        from scipy.signal import savgol_filter

        kw = {"window_length": self.window, "polyorder": self.polyorder,
              "delta": sample_period_s, "mode": "interp"}
        return (savgol_filter(y, deriv=0, **kw), savgol_filter(y, deriv=1, **kw),
                savgol_filter(y, deriv=2, **kw))

    def smooth(self, x, sample_period_s):
        """The deriv=0 Savitzky–Golay smoother."""
        from scipy.signal import savgol_filter

        return savgol_filter(x, self.window, self.polyorder, mode="interp")


_MAX_SEGMENTS = 256  # spectrum segments averaged for the noise floor (long logs: a sample)


def _detrend_linear(x: np.ndarray) -> np.ndarray:
    """Remove the least-squares line from each segment (what ``detrend="linear"`` does, in
    closed form: scipy's per-segment lstsq costs ~0.6 s on a million samples).
    """
    n = x.shape[-1]
    t = np.arange(n) - 0.5 * (n - 1)
    slope = (x @ t) / float(t @ t)
    return x - x.mean(axis=-1, keepdims=True) - slope[..., None] * t


def noise_floor_cutoff_hz(y: np.ndarray, sample_period_s: float, *, factor: float = 10.0
                          ) -> float:
    """A low-pass cut-off [Hz] read off the position spectrum's noise floor (SPEC §5).

    The power spectral density of the (detrended) position is estimated by Welch's method
    (scipy.signal.welch; on very long logs, from 256 segments spread over the record); its
    upper half band (above fs/4) is taken as the measurement-noise floor (white noise is flat
    there, while motion has died out). The cut-off is the first
    frequency where the spectrum, smoothed by a running median over 5 bins, falls below
    ``factor`` × that floor: above it the signal is mostly noise. The result is clamped to
    [fs/2000, 0.4·fs/2].
    """
    from scipy.ndimage import median_filter
    from scipy.signal import welch

    fs = 1.0 / sample_period_s
    n = y.size
    nperseg = int(min(2048, max(64, n // 8)))
    nperseg = min(nperseg, n)
    if 2 * n // nperseg > 2 * _MAX_SEGMENTS:
        # a long log: the periodograms of _MAX_SEGMENTS segments spread evenly over it (the
        # estimate's variance is that of Welch's with as many segments, at a fraction of the
        # cost of the ~2n/nperseg overlapping ones)
        # (scipy.signal.periodogram's one-sided density of each segment, written out: one
        # batched FFT and in-place passes, ~40 % cheaper; equal to it within 1e-14)
        from scipy.fft import rfft, rfftfreq
        from scipy.signal import get_window

        starts = np.linspace(0, n - nperseg, _MAX_SEGMENTS).astype(np.int64)
        segments = _detrend_linear(y[starts[:, None] + np.arange(nperseg)])
        win = get_window("hann", nperseg)
        segments *= win
        spec = rfft(segments, axis=-1)
        pxx = np.einsum("ij,ij->j", spec.real, spec.real)
        pxx += np.einsum("ij,ij->j", spec.imag, spec.imag)
        pxx *= 1.0 / (_MAX_SEGMENTS * fs * float(win @ win))
        pxx[1:nperseg - nperseg // 2] *= 2.0  # one-sided: all but DC (and Nyquist, n even)
        f = rfftfreq(nperseg, 1.0 / fs)
    else:
        f, pxx = welch(y, fs=fs, nperseg=nperseg, detrend=_detrend_linear)
    pxx = median_filter(pxx, size=5, mode="nearest")
    top = f >= 0.25 * fs
    floor = float(np.median(pxx[top])) if np.any(top) else float(np.min(pxx))
    lo, hi = fs / 2000.0, 0.4 * 0.5 * fs
    below = np.flatnonzero((f > lo) & (pxx < factor * floor))
    cutoff = float(f[below[0]]) if below.size else hi
    return float(min(max(cutoff, lo), hi))


@register_differentiator("butter-central")
@dataclass(frozen=True)
class ButterCentralDifferentiator:
    """Butterworth low-pass run forward and backward (scipy.signal.sosfiltfilt) on position,
    then central differences (numpy.gradient) for velocity and acceleration — the IDIM-LS
    practice (Janot, Gautier et al.; the EMPS benchmark's processing, SPEC §7). The default
    method of `make_patterns`.

    Parameters
    ----------
    cutoff_hz : float, optional
        Cut-off frequency [Hz] of the low-pass; must be below Nyquist. Default (None): chosen
        from the data, where the position spectrum meets its noise floor
        (`noise_floor_cutoff_hz`; ~17 Hz on the simulated rig, ~110 Hz on EMPS).
    order : int
        Butterworth order (default 4; zero-phase filtering doubles it in effect).
    edge : int, optional
        Samples dropped at each end; default (None): 50 (as in the EMPS processing), or one
        period of the cut-off if that is longer.
    """

    cutoff_hz: float | None = None
    order: int = 4
    edge: int | None = None

    def __post_init__(self) -> None:
        if self.cutoff_hz is not None and not (math.isfinite(self.cutoff_hz)
                                               and self.cutoff_hz > 0):
            raise ParameterError("cutoff_hz", f"must be > 0, got {self.cutoff_hz}")
        if int(self.order) != self.order or not 1 <= self.order <= 12:
            raise ParameterError("order", f"must be an integer in 1…12, got {self.order}")
        if self.edge is not None and (int(self.edge) != self.edge or self.edge < 1):
            raise ParameterError("edge", f"must be an integer ≥ 1, got {self.edge}")
        if self.cutoff_hz is not None:
            object.__setattr__(self, "cutoff_hz", float(self.cutoff_hz))
        object.__setattr__(self, "order", int(self.order))
        if self.edge is not None:
            object.__setattr__(self, "edge", int(self.edge))

    def params(self) -> dict[str, Any]:
        """The method's parameters."""
        return asdict(self)

    def fit_to(self, y: np.ndarray, sample_period_s: float) -> ButterCentralDifferentiator:
        """The same method with every automatic parameter resolved on position ``y``."""
        cutoff = self.cutoff_hz
        if cutoff is None:
            cutoff = noise_floor_cutoff_hz(y, sample_period_s)
        edge = self.edge
        if edge is None:
            edge = max(50, int(math.ceil(1.0 / (cutoff * sample_period_s))))
        return ButterCentralDifferentiator(cutoff_hz=cutoff, order=self.order, edge=edge)

    def edge_samples(self, sample_period_s: float) -> int:
        """The ``edge`` parameter (50 while unresolved)."""
        return self.edge if self.edge is not None else 50

    def _sos(self, sample_period_s: float) -> np.ndarray:
        from scipy.signal import butter

        if self.cutoff_hz is None:
            raise ParameterError("cutoff_hz", "unresolved: call fit_to(y, dt) first")
        nyquist = 0.5 / sample_period_s
        if not self.cutoff_hz < nyquist:
            raise ParameterError("cutoff_hz", f"must be below the Nyquist frequency "
                                 f"{nyquist:g} Hz, got {self.cutoff_hz:g}")
        return butter(self.order, self.cutoff_hz, fs=1.0 / sample_period_s, output="sos")

    def differentiate(self, y, sample_period_s):
        """Filtered position, then its first and second central differences."""
        yf = self.smooth(y, sample_period_s)
        v = np.gradient(yf, sample_period_s)
        return yf, v, np.gradient(v, sample_period_s)

    def smooth(self, x, sample_period_s):
        """The zero-phase Butterworth low-pass."""
        from scipy.signal import sosfiltfilt

        return sosfiltfilt(self._sos(sample_period_s), x)
