"""Desired trajectories (docs/SPEC.md §4): the paper's eight-segment profile, a training excitation.

One implementation serves both the simulated rig and the controller: a trajectory is a
sequence of smooth 7th-order steps (zero velocity, acceleration and jerk at both ends) and
rests. It evaluates analytically, one instant at a time (``traj(t)``, for a real-time loop)
or on a whole time grid (``traj.sample(t)``). NumPy only.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "Trajectory",
    "paper_trajectory",
    "excitation_trajectory",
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


@dataclass(frozen=True)
class Trajectory:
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

    @property
    def duration_s(self) -> float:
        """Time of the last knot [s]."""
        return self.t_knots_s[-1]

    @property
    def max_abs_position_m(self) -> float:
        """Largest |position| reached [m]."""
        return max(abs(v) for v in self.y_knots_m)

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


