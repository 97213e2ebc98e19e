"""Private: the low-pass cut-off of ``butter-central`` chosen on the friction target itself.

The friction target FAc = e1 − M·ÿ mixes two measured channels, and the noise of each reaches
it differently: force (pressure) noise flat, position noise rising as f⁴ through the double
differentiation. Its power spectrum (Welch; ÿ by the exact spectral second derivative, so the
differentiator's own bias is not mistaken for content) falls with frequency while friction
dominates and rises once noise does: the cut-off is the centre of the band where that
spectrum lies within 2× of its minimum. A minimum at either end of the search range means a
bound decided, and the choice says so: at the lower end the cut-off is that end, at the upper
end the band's lower edge (where friction sinks into the floor).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["CutoffChoice", "choose_cutoff", "CUTOFF_CRITERION"]

#: What `choose_cutoff` does, in one line (recorded in PATTERNS.json).
CUTOFF_CRITERION = ("centre of the band where the friction target's power spectrum "
                    "(force − M·ÿ, exact spectral ÿ) lies within 2× of its minimum")
_BANDS_PER_OCTAVE = 6
_MIN_BINS = 3          # spectral bins averaged per band, at least
_SMOOTH_BANDS = 3      # running mean over this many bands (half an octave)
_WITHIN = 2.0           # the floor band: levels within this factor of the minimum
_MAX_NPERSEG = 8192     # Welch segment length [samples] (0.12 Hz at 1 kHz)
_MAX_SEGMENTS = 256     # segments averaged on long logs (spread evenly over the record)
_UPPER_FRACTION = 0.2   # upper end of the search range, × fs (0.4 × Nyquist)


@dataclass(frozen=True)
class CutoffChoice:
    """A cut-off chosen from the data, with its evidence.

    Attributes
    ----------
    cutoff_hz : float
        The chosen cut-off [Hz].
    method : str
        ``"friction-target spectrum"``; ``"floor band's lower end"`` (the band reached the
        upper end of the search range), ``"bound"`` (the lower end decided) or ``"position
        noise floor"`` (a record too short to resolve the target's spectrum).
    reason : str
        One sentence: why this value.
    search_hz : (float, float)
        The search range [Hz]: from max(fs/2000, 4 × the spectral resolution) to 0.2·fs.
    floor_band_hz : (float, float) or None
        The band where the target's spectrum lies within 2× of its minimum.
    candidates : tuple of (float, float)
        (band centre [Hz], the target's power spectral density there [N²/Hz]).
    at_bound : {"lower", "upper"} or None
        Which end of the search range the floor band touched.
    warnings : tuple of str
        Set when a bound decided (or the fallback was used).
    """

    cutoff_hz: float
    method: str
    reason: str
    search_hz: tuple[float, float]
    floor_band_hz: tuple[float, float] | None = None
    candidates: tuple[tuple[float, float], ...] = ()
    at_bound: str | None = None
    mass_kg: float | None = None
    warnings: tuple[str, ...] = field(default=())

    def to_dict(self) -> dict[str, Any]:
        """The choice for PATTERNS.json (``cutoff_choice``)."""
        return {
            "method": self.method, "cutoff_hz": self.cutoff_hz, "criterion": CUTOFF_CRITERION,
            "reason": self.reason, "search_hz": list(self.search_hz),
            "floor_band_hz": list(self.floor_band_hz) if self.floor_band_hz else None,
            "at_bound": self.at_bound, "mass_kg": self.mass_kg,
            "candidates": [{"cutoff_hz": round(f, 6), "target_psd_N2_per_Hz": float(p)}
                           for f, p in self.candidates],
        }


def _detrend_linear(x: np.ndarray) -> np.ndarray:
    """Remove the least-squares line from each segment (closed form, last axis)."""
    n = x.shape[-1]
    t = np.arange(n) - 0.5 * (n - 1)
    slope = (x @ t) / float(t @ t)
    return x - x.mean(axis=-1, keepdims=True) - slope[..., None] * t


def _welch_spectra(x1: np.ndarray, x2: np.ndarray, fs: float, nperseg: int
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``welch(x1)``, ``welch(x2)`` and ``csd(x1, x2)`` (periodic Hann, half overlap,
    `_detrend_linear`) from one STFT of each signal: what `scipy.signal.csd` computes with
    `scipy.signal.ShortTimeFFT` — the same segments, scaling and averaging, value for
    value — without the three calls' four transforms. The two STFTs run concurrently on
    long logs (the FFTs release the GIL). SciPy without ShortTimeFFT: the three calls.
    """
    import scipy.signal as ss

    kw = {"fs": fs, "nperseg": nperseg, "detrend": _detrend_linear}
    if not hasattr(ss, "ShortTimeFFT"):
        f, p11 = ss.welch(x1, **kw)
        _, p22 = ss.welch(x2, **kw)
        _, p12 = ss.csd(x1, x2, **kw)
        return f, p11, p22, p12
    from concurrent.futures import ThreadPoolExecutor

    noverlap = nperseg // 2
    sft = ss.ShortTimeFFT(ss.get_window("hann", nperseg), nperseg - noverlap, fs,
                          fft_mode="onesided", mfft=nperseg, scale_to="psd", phase_shift=None)
    n = x1.size
    stft = {"detr": _detrend_linear, "p0": 0, "p1": (n - noverlap) // sft.hop,
            "k_offset": nperseg // 2}
    with ThreadPoolExecutor(max_workers=2 if n > 200_000 else 1) as pool:
        s2_job = pool.submit(sft.stft_detrend, x2, **stft)
        s1 = sft.stft_detrend(x1, **stft)
        s2 = s2_job.result()
    inner = slice(1, -1 if nperseg % 2 == 0 else None)   # one-sided: all but DC (and Nyquist)
    out = []
    for spec in (s1.real ** 2 + s1.imag ** 2, s2.real ** 2 + s2.imag ** 2, s2 * s1.conj()):
        spec[inner] *= 2
        out.append(spec.mean(axis=-1))
    return sft.f, out[0], out[1], out[2]


def _cross_spectra(x1: np.ndarray, x2: np.ndarray, fs: float, nperseg: int
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One-sided (f, P11, P22, P12) with P12 = E[conj(X1)·X2] (scipy.signal.csd's
    convention): Welch's estimate, or on long logs the periodograms of `_MAX_SEGMENTS`
    segments spread evenly over the record (the same estimator with fewer segments).
    """
    n = x1.size
    if 2 * n // nperseg <= 2 * _MAX_SEGMENTS:
        return _welch_spectra(x1, x2, fs, nperseg)
    from scipy.fft import rfft, rfftfreq
    from scipy.signal import get_window

    starts = np.linspace(0, n - nperseg, _MAX_SEGMENTS).astype(np.int64)
    idx = starts[:, None] + np.arange(nperseg)
    win = get_window("hann", nperseg)
    s1 = rfft(_detrend_linear(x1[idx]) * win, axis=-1)
    s2 = rfft(_detrend_linear(x2[idx]) * win, axis=-1)
    scale = 1.0 / (_MAX_SEGMENTS * fs * float(win @ win))
    p11 = np.einsum("ij,ij->j", s1.real, s1.real) + np.einsum("ij,ij->j", s1.imag, s1.imag)
    p22 = np.einsum("ij,ij->j", s2.real, s2.real) + np.einsum("ij,ij->j", s2.imag, s2.imag)
    p12 = np.einsum("ij,ij->j", np.conj(s1), s2)
    one_sided = slice(1, nperseg - nperseg // 2)
    out = []
    for p in (p11, p22, p12):
        p = p * scale
        p[one_sided] *= 2.0
        out.append(p)
    return rfftfreq(nperseg, 1.0 / fs), out[0], out[1], out[2]


def _target_spectrum(force: np.ndarray, signal: np.ndarray, dt: float, mass_kg: float,
                     kind: str, nperseg: int) -> tuple[np.ndarray, np.ndarray]:
    """(f, PSD of force − M·ÿ) with ÿ the exact spectral derivative of a compact difference:
    the second difference of position (``kind="position"``) or the forward difference of a
    measured velocity (``kind="velocity"``), corrected by their transfer functions.
    """
    fs = 1.0 / dt
    if kind == "position":
        acc = (signal[2:] - 2.0 * signal[1:-1] + signal[:-2]) / (dt * dt)
        f_in = force[1:-1]
    else:
        acc = (signal[1:] - signal[:-1]) / dt
        f_in = force[:-1]
    f, p11, p22, p12 = _cross_spectra(f_in, acc, fs, nperseg)
    half = np.pi * f * dt                                   # ω·dt/2
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(f > 0, half / np.sin(half), 1.0)   # exact / compact, magnitude
    if kind == "position":
        c = ratio ** 2                                      # −ω² / (−4 sin²(ωdt/2)/dt²)
    else:
        c = ratio * np.exp(-1j * half)                      # iω / ((e^{iωdt} − 1)/dt)
    psd = p11 + mass_kg ** 2 * np.abs(c) ** 2 * p22 - 2.0 * mass_kg * np.real(c * p12)
    return f, psd


def _band_levels(f: np.ndarray, psd: np.ndarray, lo: float, hi: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """The spectrum on log-spaced bands (`_BANDS_PER_OCTAVE` per octave over [lo, hi]): the
    mean of the bins within ±half a band of each centre (at least `_MIN_BINS` bins, the
    nearest ones), smoothed by a running mean over `_SMOOTH_BANDS` bands.
    """
    n_bands = max(2, int(math.ceil(math.log2(hi / lo) * _BANDS_PER_OCTAVE)))
    centres = np.geomspace(lo, hi, n_bands)
    half = 2.0 ** (0.5 / _BANDS_PER_OCTAVE)
    levels = np.empty(n_bands)
    for i, fc in enumerate(centres):
        sel = np.flatnonzero((f >= fc / half) & (f < fc * half))
        if sel.size < _MIN_BINS:
            sel = np.argsort(np.abs(f - fc))[:_MIN_BINS]
        levels[i] = float(np.mean(psd[sel]))
    if _SMOOTH_BANDS > 1:
        k = np.ones(_SMOOTH_BANDS) / _SMOOTH_BANDS
        pad = _SMOOTH_BANDS // 2
        levels = np.convolve(np.pad(levels, pad, mode="edge"), k, mode="valid")
    return centres, levels


def choose_cutoff(force: np.ndarray, position: np.ndarray, sample_period_s: float,
                  mass_kg: float, *, velocity: np.ndarray | None = None) -> CutoffChoice:
    """Choose the ``butter-central`` cut-off [Hz] from the friction target's spectrum.

    Parameters
    ----------
    force : ndarray
        The force e1 [N] (A·(pa − pb), pa·Aa − pb·Ab or the logged force), unfiltered.
    position : ndarray
        Position [m], unfiltered (differentiated twice for ÿ).
    sample_period_s : float
        Sampling period [s].
    mass_kg : float
        Moving mass M [kg] of the target force − M·ÿ.
    velocity : ndarray, optional
        A measured velocity [m/s]: ÿ is its derivative instead.

    Returns
    -------
    CutoffChoice
        Its ``warnings`` are set when an end of the search range decided.
    """
    dt = float(sample_period_s)
    fs = 1.0 / dt
    n = position.size
    nperseg = int(min(_MAX_NPERSEG, max(64, n // 4)))
    hi = _UPPER_FRACTION * fs
    lo = max(fs / 2000.0, 4.0 * fs / nperseg)
    signal, kind = (position, "position") if velocity is None else (velocity, "velocity")
    search = (float(lo), float(hi))
    if not hi > 4.0 * lo:
        from ._diff import noise_floor_cutoff_hz

        fc = noise_floor_cutoff_hz(position, dt)
        text = (f"the record ({n} samples) is too short to resolve the friction target's "
                f"spectrum below {hi:.4g} Hz; the cut-off {fc:.4g} Hz is read off the position "
                "spectrum's noise floor instead")
        return CutoffChoice(cutoff_hz=fc, method="position noise floor", reason=text,
                            search_hz=search, mass_kg=float(mass_kg), warnings=(text,))
    f, psd = _target_spectrum(force, signal, dt, mass_kg, kind, nperseg)
    c, lev = _band_levels(f, psd, lo, hi)
    j = int(np.argmin(lev))
    floor = max(lev[j], 0.0)
    a = j
    while a > 0 and lev[a - 1] <= _WITHIN * floor:
        a -= 1
    b = j
    while b + 1 < c.size and lev[b + 1] <= _WITHIN * floor:
        b += 1
    candidates = tuple(zip(c.tolist(), lev.tolist(), strict=True))
    band = (float(c[a]), float(c[b]))
    common = {"search_hz": search, "floor_band_hz": band, "candidates": candidates,
              "mass_kg": float(mass_kg)}
    floor_text = (f"the friction target's spectrum is within 2× of its minimum "
                  f"({floor:.3g} N²/Hz) over {band[0]:.4g}–{band[1]:.4g} Hz")
    if a == 0:
        text = (f"{floor_text}, down to the lowest frequency the record resolves "
                f"({lo:.4g} Hz): noise dominates the target everywhere above it; the cut-off "
                f"is that bound, {lo:.4g} Hz (a longer record or quieter sensors would "
                "resolve it; or set --cutoff-hz)")
        return CutoffChoice(cutoff_hz=float(lo), method="bound", reason=text,
                            at_bound="lower", warnings=(text,), **common)
    if b == c.size - 1:
        text = (f"{floor_text}, up to the search limit {hi:.4g} Hz (0.2·fs): the band's upper "
                "end is not seen, so the cut-off is its lower end, where friction sinks into "
                f"the floor: {band[0]:.4g} Hz (noise-free or already filtered data? set "
                "--cutoff-hz)")
        return CutoffChoice(cutoff_hz=band[0], method="floor band's lower end",
                            reason=text, at_bound="upper", warnings=(text,), **common)
    fc = float(math.sqrt(band[0] * band[1]))
    text = (f"{floor_text}: friction dominates below, noise above; the cut-off is the "
            f"band's centre, {fc:.4g} Hz")
    return CutoffChoice(cutoff_hz=fc, method="friction-target spectrum", reason=text,
                        **common)
