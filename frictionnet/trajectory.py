"""Desired trajectories (docs/SPEC.md §4): the paper's eight-segment profile, a training excitation
and a reference read from a CSV file.

One implementation serves both the simulated rig and the controller: a `Trajectory` is a
sequence of smooth 7th-order steps (zero velocity, acceleration and jerk at both ends) and
rests; a `SampledTrajectory` is a quintic interpolating spline through sampled positions (a
user's reference, ``t, yd`` in a CSV file). Both evaluate one instant at a time
(``traj(t)``, for a real-time loop) or on a whole time grid (``traj.sample(t)``) with NumPy
only; scipy is used once, to build the spline.
"""

from __future__ import annotations

import bisect
import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = [
    "Trajectory",
    "SampledTrajectory",
    "paper_trajectory",
    "excitation_trajectory",
    "reference_trajectory",
    "read_reference_csv",
    "smooth_step",
]

#: Smallest ``max_position_m`` of `excitation_trajectory` [m] (its moves are ≥ 0.1 mm).
_MIN_EXCITATION_M = 1e-3


def smooth_step(tau: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The paper's 7th-order step s7(τ) = 35τ⁴ − 84τ⁵ + 70τ⁶ − 20τ⁷ and its derivatives.

    Parameters
    ----------
    tau : array_like
        Normalised time, clipped to [0, 1].

    Returns
    -------
    s, ds, dds : ndarray
        s7(τ), ds7/dτ and d²s7/dτ².
    """
    x = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    x2 = x * x
    x3 = x2 * x
    s = x3 * x * (35.0 + x * (-84.0 + x * (70.0 - 20.0 * x)))
    ds = x3 * (140.0 + x * (-420.0 + x * (420.0 - 140.0 * x)))
    dds = x2 * (420.0 + x * (-1680.0 + x * (2100.0 - 840.0 * x)))
    return s, ds, dds


class _Knots:
    """Figures shared by the trajectories through knots ``t_knots_s`` [s], ``y_knots_m`` [m]."""

    t_knots_s: tuple[float, ...]
    y_knots_m: tuple[float, ...]

    @property
    def duration_s(self) -> float:
        """Time of the last knot (sample) [s]."""
        return self.t_knots_s[-1]

    @property
    def max_abs_position_m(self) -> float:
        """Largest |position| of the knots (samples) [m]."""
        return max(abs(v) for v in self.y_knots_m)


@dataclass(frozen=True)
class Trajectory(_Knots):
    """Piecewise trajectory of smooth steps between knots.

    Segment ``i`` runs from ``t_knots_s[i]`` to ``t_knots_s[i+1]`` and moves from
    ``y_knots_m[i]`` to ``y_knots_m[i+1]`` along s7 (a rest when both are equal). Before the
    first knot and after the last the position is held.

    Parameters
    ----------
    t_knots_s : sequence of float
        Strictly increasing knot times [s].
    y_knots_m : sequence of float
        Position at each knot [m].
    name : str
        Label written into log metadata.
    """

    t_knots_s: tuple[float, ...]
    y_knots_m: tuple[float, ...]
    name: str = "custom"

    def __post_init__(self) -> None:
        from .errors import ParameterError

        t = np.asarray(self.t_knots_s, dtype=float)
        y = np.asarray(self.y_knots_m, dtype=float)
        if t.ndim != 1 or t.size < 2 or t.shape != y.shape:
            raise ParameterError("Trajectory.t_knots_s", "need ≥ 2 knots, as many as y_knots_m")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
            raise ParameterError("Trajectory.y_knots_m", "knots must be finite")
        if np.any(np.diff(t) <= 0):
            raise ParameterError("Trajectory.t_knots_s", "knot times must strictly increase")
        object.__setattr__(self, "t_knots_s", tuple(float(v) for v in t))
        object.__setattr__(self, "y_knots_m", tuple(float(v) for v in y))

    def __call__(self, t_s: float) -> tuple[float, float, float]:
        """Evaluate at one instant: (yd [m], ẏd [m/s], ÿd [m/s²]). Pure Python, no arrays.

        A non-finite time gives NaN values (the controller then reports a fault).
        """
        tk, yk = self.t_knots_s, self.y_knots_m
        if not math.isfinite(t_s):
            return math.nan, math.nan, math.nan
        if t_s <= tk[0]:
            return yk[0], 0.0, 0.0
        if t_s >= tk[-1]:
            return yk[-1], 0.0, 0.0
        i = bisect.bisect_right(tk, t_s) - 1
        y0, y1 = yk[i], yk[i + 1]
        if y0 == y1:
            return y0, 0.0, 0.0
        dt = tk[i + 1] - tk[i]
        x = (t_s - tk[i]) / dt
        x2 = x * x
        x3 = x2 * x
        s = x3 * x * (35.0 + x * (-84.0 + x * (70.0 - 20.0 * x)))
        ds = x3 * (140.0 + x * (-420.0 + x * (420.0 - 140.0 * x)))
        dds = x2 * (420.0 + x * (-1680.0 + x * (2100.0 - 840.0 * x)))
        dy = y1 - y0
        return y0 + dy * s, dy * ds / dt, dy * dds / (dt * dt)

    def sample(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Evaluate on an array of times; returns (yd [m], ẏd [m/s], ÿd [m/s²]) arrays."""
        t = np.asarray(t_s, dtype=float)
        tk = np.asarray(self.t_knots_s)
        yk = np.asarray(self.y_knots_m)
        i = np.clip(np.searchsorted(tk, t, side="right") - 1, 0, tk.size - 2)
        dt = tk[i + 1] - tk[i]
        s, ds, dds = smooth_step((t - tk[i]) / dt)
        dy = yk[i + 1] - yk[i]
        return yk[i] + dy * s, dy * ds / dt, dy * dds / (dt * dt)


def paper_trajectory(amplitude_m: float = 0.3, ti_s: float = 1.0) -> Trajectory:
    """The paper's trajectory (Eq. 24–25): 0 → Y, hold, → 0, hold, → −Y, hold, → 0, hold.

    Parameters
    ----------
    amplitude_m : float
        Plateau height Y [m]. 0.3 m (default) matches the paper's plateaus; 0.1 m matches the
        printed polynomial (docs/SPEC.md §4).
    ti_s : float
        Duration of each of the eight segments [s]; 8·ti in all.
    """
    y = amplitude_m
    knots_y = (0.0, y, y, 0.0, 0.0, -y, -y, 0.0, 0.0)
    knots_t = tuple(ti_s * k for k in range(9))
    return Trajectory(knots_t, knots_y, name=f"paper(Y={amplitude_m:g} m)")


def excitation_trajectory(
    duration_s: float = 40.0,
    *,
    seed: int = 0,
    max_position_m: float = 0.32,
    speed_range_m_per_s: tuple[float, float] = (0.005, 0.75),
    rest_range_s: tuple[float, float] = (0.25, 1.2),
    min_move_s: float = 0.25,
    start_rest_s: float = 0.5,
    fast_every: int = 4,
) -> Trajectory:
    """A seedable training excitation: smooth moves of varied amplitude and speed with rests.

    Each move goes to a random position within ±``max_position_m`` with a peak speed drawn
    log-uniformly from ``speed_range_m_per_s`` (so slow, Stribeck-region motion is as well
    represented as fast motion), then rests for a random time long enough for the seal to
    stick. Moves alternate direction often but not always, and small moves are included
    so that presliding and breakaway appear in the log. Every ``fast_every``-th move is a
    long stroke to the other side at 90–100 % of the top speed, so that every excitation
    reaches the paper trajectory's speed (0.66 m/s) and friction range whatever the seed
    (log-uniform draws alone rarely do). It is not the paper trajectory.

    Parameters
    ----------
    duration_s : float
        Total length [s] (the last rest is stretched to end exactly there).
    seed : int
        Seed of the random generator.
    max_position_m : float
        Largest |position| of a knot [m] (≥ 1 mm).
    speed_range_m_per_s : (float, float)
        Range of peak speeds [m/s]; s7's peak speed is 2.1875·|Δy|/T.
    rest_range_s : (float, float)
        Range of rest durations [s].
    min_move_s : float
        Shortest move duration [s] (bounds the acceleration).
    start_rest_s : float
        Initial rest [s].
    fast_every : int
        Every ``fast_every``-th move (the 2nd, then every ``fast_every`` moves) is a fast
        long stroke: to 60–100 % of ``max_position_m`` on the other side at 90–100 % of the
        top of ``speed_range_m_per_s``. 0 disables these strokes.
    """
    from .errors import ParameterError

    # validated up front: a range that admits no move of ≥ 0.1 mm would make the draw loop
    # below spin forever
    if not (math.isfinite(max_position_m) and max_position_m >= _MIN_EXCITATION_M):
        raise ParameterError("max_position_m",
                             f"must be finite and ≥ {_MIN_EXCITATION_M} m, got {max_position_m}")
    v_lo, v_hi = speed_range_m_per_s
    if not (math.isfinite(v_hi) and 0.0 < v_lo <= v_hi):
        raise ParameterError("speed_range_m_per_s",
                             f"must satisfy 0 < low ≤ high < inf, got {speed_range_m_per_s}")
    r_lo, r_hi = rest_range_s
    if not (math.isfinite(r_hi) and 0.0 <= r_lo <= r_hi):
        raise ParameterError("rest_range_s",
                             f"must satisfy 0 ≤ low ≤ high < inf, got {rest_range_s}")
    if not (math.isfinite(min_move_s) and min_move_s > 0.0):
        raise ParameterError("min_move_s", f"must be finite and > 0, got {min_move_s}")
    if not (math.isfinite(start_rest_s) and start_rest_s > 0.0):
        raise ParameterError("start_rest_s", f"must be finite and > 0, got {start_rest_s}")
    if (isinstance(fast_every, bool) or not isinstance(fast_every, int | np.integer)
            or fast_every < 0):
        raise ParameterError("fast_every", f"must be an integer ≥ 0, got {fast_every!r}")
    if not duration_s > start_rest_s + min_move_s:
        raise ParameterError("duration_s", f"must exceed {start_rest_s + min_move_s} s")
    rng = np.random.default_rng(seed)
    t, y = [0.0, start_rest_s], [0.0, 0.0]
    lo, hi = np.log(speed_range_m_per_s[0]), np.log(speed_range_m_per_s[1])
    n_moves = 0
    while True:
        y_now = y[-1]
        fast = fast_every > 0 and n_moves % fast_every == 1 % fast_every
        if fast:
            # a long stroke to the other side at (nearly) the top speed
            side = -1.0 if y_now > 0 else 1.0
            target = side * rng.uniform(0.6, 1.0) * max_position_m
        # mostly long moves, sometimes short ones (presliding / breakaway / slow creep)
        elif rng.random() < 0.25:
            target = y_now + rng.uniform(-0.03, 0.03)
        else:
            target = rng.uniform(-max_position_m, max_position_m)
        target = float(np.clip(target, -max_position_m, max_position_m))
        dy = abs(target - y_now)
        if dy < 1e-4:
            continue
        if fast:
            v_peak = float(rng.uniform(0.9, 1.0) * speed_range_m_per_s[1])
        else:
            v_peak = float(np.exp(rng.uniform(lo, hi)))
        n_moves += 1
        t_move = max(min_move_s, 2.1875 * dy / v_peak)
        t_move = min(t_move, 6.0)
        t_rest = float(rng.uniform(*rest_range_s))
        if t[-1] + t_move + t_rest > duration_s:
            break
        t += [t[-1] + t_move, t[-1] + t_move + t_rest]
        y += [target, target]
    if t[-1] < duration_s:
        t.append(duration_s)
        y.append(y[-1])
    return Trajectory(tuple(t), tuple(y), name=f"excitation(seed={seed})")


# -- a sampled reference (CSV) -------------------------------------------------------------

#: Degree of the interpolating spline of a sampled reference (C⁴: smooth acceleration).
SPLINE_DEGREE = 5


@dataclass(frozen=True)
class SampledTrajectory(_Knots):
    """A desired trajectory through sampled positions: a quintic interpolating spline.

    Velocity and acceleration are the spline's first and second derivatives
    (``scipy.interpolate.make_interp_spline`` with k = 5, not-a-knot ends), so any sampling,
    regular or not, gives a smooth feed-forward. Before the first and after the last sample
    the position is held (velocity and acceleration 0). Evaluation is NumPy only (the spline
    is kept as piecewise-polynomial coefficients).

    Parameters
    ----------
    t_knots_s : sequence of float
        Strictly increasing sample times [s] (≥ 6 samples).
    y_knots_m : sequence of float
        Desired position at each sample [m].
    name : str
        Label written into log metadata.
    source : str
        Where the samples come from (a file name), for error messages.
    first_line : int
        File line of the first sample (header = line 1), for error messages.
    """

    t_knots_s: tuple[float, ...]
    y_knots_m: tuple[float, ...]
    name: str = "sampled"
    source: str = "<reference>"
    first_line: int = 1
    _x: np.ndarray = field(init=False, repr=False, compare=False)
    _c: np.ndarray = field(init=False, repr=False, compare=False)
    _pieces: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        from scipy.interpolate import PPoly, make_interp_spline

        from .errors import InputError

        t = np.asarray(self.t_knots_s, dtype=float)
        y = np.asarray(self.y_knots_m, dtype=float)
        where = self.source
        if t.ndim != 1 or t.shape != y.shape:
            raise InputError(f"{where}: t and yd must be 1-D and of equal length")
        if t.size < SPLINE_DEGREE + 1:
            raise InputError(f"{where}: too few rows ({t.size}); a reference needs at least "
                             f"{SPLINE_DEGREE + 1} samples")
        for values, col in ((t, "t"), (y, "yd")):
            bad = np.flatnonzero(~np.isfinite(values))
            if bad.size:
                raise InputError(f"{where}: row {self.first_line + bad[0]}: {col} is not a "
                                 f"finite number ({values[bad[0]]})")
        steps = np.diff(t)
        bad = np.flatnonzero(steps <= 0)
        if bad.size:
            i = bad[0] + 1
            raise InputError(f"{where}: row {self.first_line + i}: time {t[i]:.9g} s does not "
                             f"increase (previous row {t[i - 1]:.9g} s); t must be strictly "
                             f"increasing")
        if t[0] < 0:
            raise InputError(f"{where}: row {self.first_line}: time starts at {t[0]:g} s; "
                             f"it must start at ≥ 0 s")
        spline = make_interp_spline(t, y, k=SPLINE_DEGREE)
        pp = PPoly.from_spline(spline)
        x = np.ascontiguousarray(pp.x, dtype=float)
        c = np.ascontiguousarray(pp.c, dtype=float)  # (k+1, intervals), highest power first
        object.__setattr__(self, "t_knots_s", tuple(float(v) for v in t))
        object.__setattr__(self, "y_knots_m", tuple(float(v) for v in y))
        object.__setattr__(self, "_x", x)
        object.__setattr__(self, "_c", c)
        object.__setattr__(self, "_pieces", (tuple(x.tolist()), tuple(map(tuple, c.T.tolist()))))

    @classmethod
    def from_csv(cls, path: str | os.PathLike[str]) -> SampledTrajectory:
        """Read a reference from a CSV of ``t`` [s] and ``yd`` [m] (`read_reference_csv`)."""
        return read_reference_csv(path)

    def __call__(self, t_s: float) -> tuple[float, float, float]:
        """Evaluate at one instant: (yd [m], ẏd [m/s], ÿd [m/s²]). Pure Python, no arrays."""
        tk, yk = self.t_knots_s, self.y_knots_m
        if not math.isfinite(t_s):
            return math.nan, math.nan, math.nan
        if t_s <= tk[0]:
            return yk[0], 0.0, 0.0
        if t_s >= tk[-1]:
            return yk[-1], 0.0, 0.0
        x, coef = self._pieces
        i = min(max(bisect.bisect_right(x, t_s) - 1, 0), len(coef) - 1)
        h = t_s - x[i]
        y = v = a = 0.0
        for ck in coef[i]:  # Horner for the value and its first two derivatives
            a = a * h + 2.0 * v
            v = v * h + y
            y = y * h + ck
        return y, v, a

    def sample(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Evaluate on an array of times; returns (yd [m], ẏd [m/s], ÿd [m/s²]) arrays."""
        t = np.asarray(t_s, dtype=float)
        x, c = self._x, self._c
        i = np.clip(np.searchsorted(x, t, side="right") - 1, 0, c.shape[1] - 1)
        h = t - x[i]
        y = np.zeros_like(h)
        v = np.zeros_like(h)
        a = np.zeros_like(h)
        for k in range(c.shape[0]):
            a = a * h + 2.0 * v
            v = v * h + y
            y = y * h + c[k, i]
        t0, t1 = self.t_knots_s[0], self.t_knots_s[-1]
        before, after = t <= t0, t >= t1
        y = np.where(before, self.y_knots_m[0], np.where(after, self.y_knots_m[-1], y))
        v = np.where(before | after, 0.0, v)
        a = np.where(before | after, 0.0, a)
        return y, v, a

    def check_within(self, cylinder: Any, valve: Any, *, stroke_fraction: float = 0.9) -> None:
        """Raise `InputError` (file and row) if the rig cannot follow this reference.

        Checked at the samples (and between them): |yd| inside ``stroke_fraction``·v/(2A);
        |ẏd| below the no-load speed at full valve opening in that direction
        (`CylinderParams.max_speed_m_per_s` of u_max − cd extending, u_max + ce retracting);
        M·|ÿd| below the largest hydraulic force A·(ps − p0).

        Parameters
        ----------
        cylinder : CylinderParams
            The rig's cylinder.
        valve : ValveParams
            The rig's valve (saturation and dead zone set the largest opening).
        stroke_fraction : float
            Usable fraction of the stroke (the rig's `STROKE_FRACTION`).
        """
        from .errors import InputError

        t = np.asarray(self.t_knots_s)
        stroke = stroke_fraction * cylinder.singular_position_m
        f_max = cylinder.max_force_N

        def fail(row: int, message: str) -> None:
            raise InputError(f"{self.source}: row {self.first_line + row}: {message}")

        y = np.abs(np.asarray(self.y_knots_m))
        bad = np.flatnonzero(y >= stroke)
        if bad.size:
            fail(int(bad[0]), f"yd = {self.y_knots_m[bad[0]]:.6g} m is beyond the usable stroke "
                              f"±{stroke:.4g} m ({stroke_fraction:g}·v/(2A))")
        # derivatives at each sample's left limit and mid-interval (the ends are held at 0)
        eps = 1e-9 * np.maximum(np.abs(t[1:]), 1.0)
        at = np.concatenate([t[1:] - eps, 0.5 * (t[1:] + t[:-1])])
        row = np.concatenate([np.arange(1, t.size), np.arange(t.size - 1)])
        _, v, a = self.sample(at)
        # extending, the valve opens at most u_max − cd; retracting, u_max + ce (ce ≤ 0)
        v_limit = np.where(v >= 0.0, cylinder.max_speed_m_per_s(valve.u_max_V - valve.cd_V),
                           cylinder.max_speed_m_per_s(valve.u_max_V + valve.ce_V))
        force = cylinder.mass_kg * np.abs(a)
        for ratio, message in (
            (np.abs(v) / v_limit,
             lambda k: f"too fast for the rig: |dyd/dt| = {abs(v[k]):.4g} m/s exceeds the "
                       f"no-load speed at full valve opening {v_limit[k]:.4g} m/s"),
            (force / f_max,
             lambda k: f"too fast for the rig: M·|d²yd/dt²| = {force[k]:.4g} N exceeds the "
                       f"largest hydraulic force A·(ps − p0) = {f_max:.4g} N"),
        ):
            bad = np.flatnonzero(ratio >= 1.0)
            if bad.size:
                k = int(bad[np.argmin(row[bad])])
                fail(int(row[k]), message(k))


def reference_trajectory(t_s: Any, yd_m: Any, *, name: str = "reference",
                         source: str = "<reference>", first_line: int = 1) -> SampledTrajectory:
    """A `SampledTrajectory` through (t [s], yd [m]); the time is shifted to start at 0.

    Parameters
    ----------
    t_s, yd_m : array_like
        Strictly increasing sample times [s] and desired positions [m].
    name : str
        Label for log metadata.
    source, first_line : str, int
        For error messages: where the samples come from and the line of the first one.
    """
    t = np.asarray(t_s, dtype=float)
    if t.ndim == 1 and t.size and np.isfinite(t[0]):
        t = t - t[0]
    return SampledTrajectory(tuple(t.tolist()), tuple(np.asarray(yd_m, dtype=float).tolist()),
                             name=name, source=source, first_line=first_line)


def read_reference_csv(path: str | os.PathLike[str]) -> SampledTrajectory:
    """Read a reference trajectory from CSV: columns ``t`` [s] and ``yd`` [m].

    A header line naming ``t`` and ``yd`` is optional (without one the file has exactly two
    columns, t then yd); further columns are ignored. The time is shifted to start at 0 and
    the run lasts until the last sample. Sampling may be irregular.

    Raises
    ------
    InputError
        The message names the file and the row (file line): unreadable numbers, NaN,
        non-increasing time, fewer than 6 rows.
    """
    import csv

    from ._io import check_input_file
    from .errors import InputError

    p = check_input_file(path, what="reference file")
    try:
        with p.open(newline="", encoding="utf-8") as fh:
            rows = [(i, r) for i, r in enumerate(csv.reader(fh), start=1)
                    if r and any(c.strip() for c in r)]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise InputError(f"{p}: cannot read the reference CSV ({exc})") from None
    if not rows:
        raise InputError(f"{p}: empty reference file (expected columns t [s], yd [m])")
    head = [c.strip() for c in rows[0][1]]
    try:
        [float(c) for c in head[:2]]
        cols = (0, 1)
        if len(head) != 2:
            raise InputError(f"{p}: row {rows[0][0]}: without a header the file must have "
                             f"exactly two columns (t, yd), found {len(head)}")
    except ValueError:
        names = [c.lower() for c in head]
        missing = [c for c in ("t", "yd") if c not in names]
        if missing:
            raise InputError(f"{p}: row {rows[0][0]}: header {head} lacks column(s) "
                             f"{', '.join(missing)} (expected t [s], yd [m])") from None
        cols = (names.index("t"), names.index("yd"))
        rows = rows[1:]
    if rows and any(i != rows[0][0] + k for k, (i, _) in enumerate(rows)):
        first_blank = next(rows[0][0] + k for k, (i, _) in enumerate(rows)
                           if i != rows[0][0] + k)
        raise InputError(f"{p}: row {first_blank}: blank line inside the data")
    t = np.empty(len(rows))
    y = np.empty(len(rows))
    for k, (line, r) in enumerate(rows):
        for arr, col, label in ((t, cols[0], "t"), (y, cols[1], "yd")):
            try:
                arr[k] = float(r[col])
            except (ValueError, IndexError):
                cell = r[col] if col < len(r) else ""
                raise InputError(f"{p}: row {line}: {label} = {cell!r} is not a number") from None
    first = rows[0][0] if rows else 1
    return reference_trajectory(t, y, name=f"csv({p.name})", source=str(p), first_line=first)
