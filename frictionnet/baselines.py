"""Parametric friction baselines fitted by least squares (the reference every network is
compared with).

Two sklearn-like models, fitted on training patterns (`frictionnet.data.Patterns`):

- `CoulombViscousBaseline`: F = Fv·ẏ + Fc·sign(ẏ) + offset (linear least squares). With
  ``estimate_mass=True`` the inverse model τ = M·ÿ + Fv·ẏ + Fc·sign(ẏ) + offset is fitted to
  the force τ (the IDIM-LS form of the EMPS benchmark, docs/SPEC.md §7); ``asymmetric=True`` fits
  separate Coulomb levels for ẏ > 0 and ẏ < 0.
- `StribeckBaseline`: F = (Fc + (Fs − Fc)·exp(−(ẏ/vs)²))·tanh(ẏ/ε) + Fv·ẏ + offset
  (scipy.optimize.least_squares; ε fixed).

Both give parameter standard deviations (σ²·(XᵀX)⁻¹, or from the Jacobian for the nonlinear
fit), the relative error ‖τ − τ̂‖/‖τ‖ as a *fraction* (``relative_error``; also
``relative_error_percent``), and implement the controller's friction-estimator interface
(``estimate(force_N, velocity_m_per_s)``, ``estimate_array``); the force input is unused by
these static models. ``decimate`` applies IDIM-LS *parallel filtering* before the fit:
every regressor column and the target go through scipy.signal.decimate (zero-phase
Chebyshev anti-alias filter, keep one sample in ``decimate``), as in the published EMPS
identification.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import InputError, ParameterError

__all__ = ["CoulombViscousBaseline", "StribeckBaseline", "baseline_from_dict"]


def _columns(patterns: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float | None]:
    frame = getattr(patterns, "frame", patterns)
    try:
        f = np.asarray(frame["force"], dtype=float)
        v = np.asarray(frame["velocity"], dtype=float)
        a = np.asarray(frame["acceleration"], dtype=float)
        fr = np.asarray(frame["friction"], dtype=float)
    except KeyError as exc:
        raise InputError(f"patterns: missing column {exc.args[0]!r}") from None
    meta = getattr(patterns, "metadata", {}) or {}
    mass = meta.get("mass_kg")
    return f, v, a, fr, (float(mass) if mass is not None else None)


def _parallel_decimate(cols: list[np.ndarray], q: int) -> list[np.ndarray]:
    if q <= 1:
        return cols
    from scipy.signal import decimate

    if cols[0].size <= 27 * q:
        raise InputError(f"patterns: {cols[0].size} rows, too few to decimate by {q}")
    return [decimate(c, q, ftype="iir", zero_phase=True) for c in cols]


def _check_decimate(q: int) -> int:
    if int(q) != q or q < 1:
        raise ParameterError("decimate", f"must be an integer ≥ 1, got {q}")
    return int(q)


def _check_min_speed(value: float) -> None:
    if not (math.isfinite(value) and value >= 0):
        raise ParameterError("min_speed_m_per_s", f"must be ≥ 0, got {value}")


def _rel(target: np.ndarray, resid: np.ndarray) -> float:
    norm = float(np.linalg.norm(target))
    return float(np.linalg.norm(resid) / norm) if norm > 0 else math.nan


def _sign(v: float) -> float:
    return 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)


@dataclass
class CoulombViscousBaseline:
    """Viscous + Coulomb (+ offset) friction by linear least squares.

    Parameters
    ----------
    estimate_mass : bool
        Fit τ = M·ÿ + Fv·ẏ + Fc·sign(ẏ) + offset to the *force* column (M estimated) instead of
        F = Fv·ẏ + Fc·sign(ẏ) + offset to the *friction* column (M as in the patterns).
    asymmetric : bool
        Separate Coulomb levels Fc+ (ẏ > 0) and Fc− (ẏ < 0): F = Fv·ẏ + Fc+·[ẏ>0] −
        Fc−·[ẏ<0]. (With ẏ ≠ 0 this spans the same space as Fc·sign(ẏ) + offset, so no extra
        offset is fitted; ``coulomb_N`` = (Fc+ + Fc−)/2 and ``offset_N`` = (Fc+ − Fc−)/2 are
        reported as the equivalent symmetric form.)
    decimate : int
        IDIM-LS parallel decimation factor applied to regressors and target before the fit.
    min_speed_m_per_s : float
        Leave out samples with |ẏ| below this speed [m/s] (sticking and presliding, where
        friction is not a function of velocity); 0 keeps all.

    Attributes (after `fit`)
    ------------------------
    mass_kg, viscous_Ns_per_m, coulomb_N, offset_N : float
        M [kg] (estimated, or the patterns' M, or None), Fv [N·s/m], Fc [N], offset [N].
    coulomb_pos_N, coulomb_neg_N : float
        Fc+ and Fc− [N] (equal to coulomb_N when symmetric).
    std : dict
        Standard deviation of each fitted parameter (same keys).
    relative_error : float
        ‖τ − τ̂‖/‖τ‖ on the fitted data, a fraction.
    """

    estimate_mass: bool = False
    asymmetric: bool = False
    decimate: int = 1
    min_speed_m_per_s: float = 0.0
    mass_kg: float | None = None
    viscous_Ns_per_m: float = math.nan
    coulomb_N: float = math.nan
    coulomb_pos_N: float = math.nan
    coulomb_neg_N: float = math.nan
    offset_N: float = math.nan
    std: dict[str, float] = field(default_factory=dict)
    relative_error: float = math.nan
    n_samples: int = 0

    model = "coulomb-viscous"

    def __post_init__(self) -> None:
        _check_min_speed(self.min_speed_m_per_s)

    def _names(self) -> list[str]:
        names = ["mass_kg"] if self.estimate_mass else []
        names.append("viscous_Ns_per_m")
        if self.asymmetric:  # Fc+·[ẏ>0] − Fc−·[ẏ<0] already spans the offset
            return [*names, "coulomb_pos_N", "coulomb_neg_N"]
        return [*names, "coulomb_N", "offset_N"]

    def _design(self, patterns: Any) -> tuple[np.ndarray, np.ndarray]:
        f, v, a, fr, mass = _columns(patterns)
        cols = [a] if self.estimate_mass else []
        cols.append(v)
        if self.asymmetric:
            cols += [(v > 0).astype(float), -(v < 0).astype(float)]
        else:
            cols += [np.sign(v), np.ones_like(v)]
        target = f if self.estimate_mass else fr
        vel_col = 1 if self.estimate_mass else 0  # index of ẏ among the regressors
        *cols, target = _parallel_decimate([*cols, target], _check_decimate(self.decimate))
        if not self.estimate_mass:
            self.mass_kg = mass
        X = np.column_stack(cols)
        if self.min_speed_m_per_s > 0:
            keep = np.abs(X[:, vel_col]) >= self.min_speed_m_per_s
            X, target = X[keep], target[keep]
        return X, target

    def fit(self, patterns: Any) -> CoulombViscousBaseline:
        """Fit on patterns (a `Patterns` or a frame with force, velocity, acceleration,
        friction columns); returns self.
        """
        from scipy.linalg import lstsq

        X, y = self._design(patterns)
        names = self._names()
        if X.shape[0] <= X.shape[1]:
            raise InputError(f"patterns: {X.shape[0]} rows, too few to fit {len(names)} "
                             "parameters")
        if np.linalg.matrix_rank(X) < X.shape[1]:
            raise InputError("patterns: column 'velocity': the regressors are singular (the "
                             "velocity must take both signs and vary)")
        theta, *_ = lstsq(X, y)
        resid = y - X @ theta
        sigma2 = float(resid @ resid) / (X.shape[0] - X.shape[1])
        cov = sigma2 * np.linalg.inv(X.T @ X)
        std = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        for name, val, s in zip(names, theta, std, strict=True):
            setattr(self, name, float(val))
            self.std[name] = float(s)
        if self.asymmetric:  # the equivalent symmetric Coulomb level and offset
            i, j = len(names) - 2, len(names) - 1
            self.coulomb_N = 0.5 * (self.coulomb_pos_N + self.coulomb_neg_N)
            self.offset_N = 0.5 * (self.coulomb_pos_N - self.coulomb_neg_N)
            self.std["coulomb_N"] = 0.5 * math.sqrt(max(0.0, cov[i, i] + cov[j, j] + 2 * cov[i, j]))
            self.std["offset_N"] = 0.5 * math.sqrt(max(0.0, cov[i, i] + cov[j, j] - 2 * cov[i, j]))
        else:
            self.coulomb_pos_N = self.coulomb_neg_N = self.coulomb_N
        self.relative_error = _rel(y, resid)
        self.n_samples = int(X.shape[0])
        return self

    def predict(self, patterns: Any) -> np.ndarray:
        """τ̂ on patterns: the force (estimate_mass) or the friction, after ``decimate``."""
        return self._predict_pair(patterns)[0]

    def _predict_pair(self, patterns: Any) -> tuple[np.ndarray, np.ndarray]:
        mass = self.mass_kg
        X, y = self._design(patterns)
        self.mass_kg = mass
        theta = np.array([float(getattr(self, n)) for n in self._names()])
        return X @ theta, y

    def score(self, patterns: Any) -> float:
        """Relative error ‖τ − τ̂‖/‖τ‖ (fraction) on other patterns."""
        pred, y = self._predict_pair(patterns)
        return _rel(y, y - pred)

    def estimate(self, force_N: float, velocity_m_per_s: float) -> float:
        """Friction estimate F̂A [N] (the force input is unused)."""
        v = velocity_m_per_s
        if self.asymmetric:
            c = self.coulomb_pos_N if v > 0.0 else (-self.coulomb_neg_N if v < 0.0 else 0.0)
            return self.viscous_Ns_per_m * v + c
        return self.viscous_Ns_per_m * v + self.coulomb_N * _sign(v) + self.offset_N

    def estimate_array(self, force_N: np.ndarray, velocity_m_per_s: np.ndarray) -> np.ndarray:
        """Vectorised `estimate`."""
        v = np.asarray(velocity_m_per_s, dtype=float)
        if self.asymmetric:
            coul = np.where(v > 0, self.coulomb_pos_N, 0.0) - np.where(v < 0, self.coulomb_neg_N,
                                                                       0.0)
            return self.viscous_Ns_per_m * v + coul
        return self.viscous_Ns_per_m * v + self.coulomb_N * np.sign(v) + self.offset_N

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready parameters, standard deviations and fit quality."""
        d: dict[str, Any] = {
            "model": self.model, "estimate_mass": self.estimate_mass,
            "asymmetric": self.asymmetric, "decimate": self.decimate,
            "min_speed_m_per_s": self.min_speed_m_per_s,
            "mass_kg": self.mass_kg, "viscous_Ns_per_m": self.viscous_Ns_per_m,
            "coulomb_N": self.coulomb_N, "coulomb_pos_N": self.coulomb_pos_N,
            "coulomb_neg_N": self.coulomb_neg_N, "offset_N": self.offset_N,
            "relative_error": self.relative_error,
            "relative_error_percent": 100.0 * self.relative_error,
            "n_samples": self.n_samples,
        }
        d.update({f"{k}_std": v for k, v in self.std.items()})
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> CoulombViscousBaseline:
        """Inverse of `to_dict`."""
        obj = cls(estimate_mass=bool(d.get("estimate_mass", False)),
                  asymmetric=bool(d.get("asymmetric", False)),
                  decimate=int(d.get("decimate", 1)),
                  min_speed_m_per_s=float(d.get("min_speed_m_per_s", 0.0)))
        for k in ("mass_kg", "viscous_Ns_per_m", "coulomb_N", "coulomb_pos_N",
                  "coulomb_neg_N", "offset_N", "relative_error"):
            if d.get(k) is not None:
                setattr(obj, k, float(d[k]))
        obj.n_samples = int(d.get("n_samples", 0))
        obj.std = {k[:-4]: float(v) for k, v in d.items() if k.endswith("_std")}
        return obj


@dataclass
class StribeckBaseline:
    """Stribeck + Coulomb + viscous friction with a smooth sign, by nonlinear least squares.

    F = (Fc + (Fs − Fc)·exp(−(ẏ/vs)²))·tanh(ẏ/ε) + Fv·ẏ + offset, fitted with
    scipy.optimize.least_squares from a Coulomb–viscous start.

    Parameters
    ----------
    smooth_velocity_m_per_s : float
        ε [m/s] of the smooth sign tanh(ẏ/ε) (fixed, default 1e-3 m/s).
    estimate_mass : bool
        Fit τ = M·ÿ + F(ẏ) to the force column instead of F(ẏ) to the friction column.
    decimate : int
        IDIM-LS parallel decimation of the inputs and target before the fit.
    min_speed_m_per_s : float
        Leave out samples with |ẏ| below this speed [m/s]; 0 keeps all.

    Attributes (after `fit`)
    ------------------------
    mass_kg, viscous_Ns_per_m, coulomb_N, static_N, stribeck_velocity_m_per_s, offset_N
        M [kg], Fv [N·s/m], Fc [N], Fs [N] (breakaway level), vs [m/s], offset [N].
    std : dict
        Standard deviations from σ²·(JᵀJ)⁻¹ at the solution.
    relative_error : float
        ‖τ − τ̂‖/‖τ‖, a fraction.
    """

    smooth_velocity_m_per_s: float = 1e-3
    estimate_mass: bool = False
    decimate: int = 1
    min_speed_m_per_s: float = 0.0
    mass_kg: float | None = None
    viscous_Ns_per_m: float = math.nan
    coulomb_N: float = math.nan
    static_N: float = math.nan
    stribeck_velocity_m_per_s: float = math.nan
    offset_N: float = math.nan
    std: dict[str, float] = field(default_factory=dict)
    relative_error: float = math.nan
    n_samples: int = 0

    model = "stribeck"

    def __post_init__(self) -> None:
        _check_min_speed(self.min_speed_m_per_s)
        if not (math.isfinite(self.smooth_velocity_m_per_s) and self.smooth_velocity_m_per_s > 0):
            raise ParameterError("smooth_velocity_m_per_s",
                                 f"must be > 0, got {self.smooth_velocity_m_per_s}")

    def _names(self) -> list[str]:
        names = ["mass_kg"] if self.estimate_mass else []
        return [*names, "viscous_Ns_per_m", "coulomb_N", "static_N",
                "stribeck_velocity_m_per_s", "offset_N"]

    def _curve(self, v: np.ndarray, fv: float, fc: float, fs: float, vs: float, off: float
               ) -> np.ndarray:
        smooth_sign = np.tanh(v / self.smooth_velocity_m_per_s)
        return (fc + (fs - fc) * np.exp(-(v / vs) ** 2)) * smooth_sign + fv * v + off

    def fit(self, patterns: Any) -> StribeckBaseline:
        """Fit on patterns; returns self."""
        from scipy.optimize import least_squares

        f, v, a, fr, mass = _columns(patterns)
        q = _check_decimate(self.decimate)
        target = f if self.estimate_mass else fr
        if q > 1:  # nonlinear in v: decimate the inputs, evaluate the model on them
            v, a, target = _parallel_decimate([v, a, target], q)
        v, a, target = self._mask(v, a, target)
        if not self.estimate_mass:
            self.mass_kg = mass
        names = self._names()
        if v.size <= 2 * len(names):
            raise InputError(f"patterns: {v.size} rows, too few to fit {len(names)} parameters")
        cv = CoulombViscousBaseline(estimate_mass=self.estimate_mass).fit(
            {"force": target, "velocity": v, "acceleration": a, "friction": target})
        vscale = max(float(np.std(v)), 1e-9)
        x0 = ([cv.mass_kg] if self.estimate_mass else []) + [
            cv.viscous_Ns_per_m, cv.coulomb_N, 1.2 * cv.coulomb_N, 0.05 * vscale, cv.offset_N]
        lo = ([-np.inf] if self.estimate_mass else []) + [-np.inf, -np.inf, -np.inf, 1e-9 * vscale,
                                                          -np.inf]
        scale = np.abs(np.array(x0)) + 1e-12

        def resid(x: np.ndarray) -> np.ndarray:
            k = 1 if self.estimate_mass else 0
            model = self._curve(v, *x[k:])
            if self.estimate_mass:
                model = model + x[0] * a
            return model - target

        sol = least_squares(resid, np.array(x0, dtype=float), bounds=(lo, np.inf),
                            x_scale=scale, method="trf")
        r = sol.fun
        dof = max(1, r.size - sol.x.size)
        sigma2 = float(r @ r) / dof
        try:
            cov = sigma2 * np.linalg.pinv(sol.jac.T @ sol.jac)
            std = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        except np.linalg.LinAlgError:  # pragma: no cover
            std = np.full(sol.x.size, np.nan)
        for name, val, s in zip(names, sol.x, std, strict=True):
            setattr(self, name, float(val))
            self.std[name] = float(s)
        self.relative_error = _rel(target, r)
        self.n_samples = int(v.size)
        return self

    def _mask(self, v: np.ndarray, a: np.ndarray, target: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self.min_speed_m_per_s > 0:
            keep = np.abs(v) >= self.min_speed_m_per_s
            return v[keep], a[keep], target[keep]
        return v, a, target

    def _predict_pair(self, patterns: Any) -> tuple[np.ndarray, np.ndarray]:
        f, v, a, fr, _ = _columns(patterns)
        target = f if self.estimate_mass else fr
        v, a, target = _parallel_decimate([v, a, target], _check_decimate(self.decimate))
        v, a, target = self._mask(v, a, target)
        pred = self._curve(v, self.viscous_Ns_per_m, self.coulomb_N, self.static_N,
                           self.stribeck_velocity_m_per_s, self.offset_N)
        if self.estimate_mass:
            pred = pred + float(self.mass_kg) * a
        return pred, target

    def predict(self, patterns: Any) -> np.ndarray:
        """τ̂ on patterns (force with estimate_mass, else friction)."""
        return self._predict_pair(patterns)[0]

    def score(self, patterns: Any) -> float:
        """Relative error (fraction) on other patterns."""
        pred, y = self._predict_pair(patterns)
        return _rel(y, y - pred)

    def estimate(self, force_N: float, velocity_m_per_s: float) -> float:
        """Friction estimate F̂A [N] (the force input is unused)."""
        v = velocity_m_per_s
        g = self.coulomb_N + (self.static_N - self.coulomb_N) * math.exp(
            -(v / self.stribeck_velocity_m_per_s) ** 2)
        return g * math.tanh(v / self.smooth_velocity_m_per_s) + self.viscous_Ns_per_m * v \
            + self.offset_N

    def estimate_array(self, force_N: np.ndarray, velocity_m_per_s: np.ndarray) -> np.ndarray:
        """Vectorised `estimate`."""
        return self._curve(np.asarray(velocity_m_per_s, dtype=float), self.viscous_Ns_per_m,
                           self.coulomb_N, self.static_N, self.stribeck_velocity_m_per_s,
                           self.offset_N)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready parameters, standard deviations and fit quality."""
        d: dict[str, Any] = {
            "model": self.model, "estimate_mass": self.estimate_mass, "decimate": self.decimate,
            "min_speed_m_per_s": self.min_speed_m_per_s,
            "smooth_velocity_m_per_s": self.smooth_velocity_m_per_s,
            "mass_kg": self.mass_kg, "viscous_Ns_per_m": self.viscous_Ns_per_m,
            "coulomb_N": self.coulomb_N, "static_N": self.static_N,
            "stribeck_velocity_m_per_s": self.stribeck_velocity_m_per_s,
            "offset_N": self.offset_N, "relative_error": self.relative_error,
            "relative_error_percent": 100.0 * self.relative_error, "n_samples": self.n_samples,
        }
        d.update({f"{k}_std": v for k, v in self.std.items()})
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> StribeckBaseline:
        """Inverse of `to_dict`."""
        obj = cls(smooth_velocity_m_per_s=float(d.get("smooth_velocity_m_per_s", 1e-3)),
                  estimate_mass=bool(d.get("estimate_mass", False)),
                  decimate=int(d.get("decimate", 1)),
                  min_speed_m_per_s=float(d.get("min_speed_m_per_s", 0.0)))
        for k in ("mass_kg", "viscous_Ns_per_m", "coulomb_N", "static_N",
                  "stribeck_velocity_m_per_s", "offset_N", "relative_error"):
            if d.get(k) is not None:
                setattr(obj, k, float(d[k]))
        obj.n_samples = int(d.get("n_samples", 0))
        obj.std = {k[:-4]: float(v) for k, v in d.items() if k.endswith("_std")}
        return obj


def baseline_from_dict(d: dict[str, Any]) -> CoulombViscousBaseline | StribeckBaseline:
    """Rebuild a fitted baseline from its `to_dict` form (dispatching on ``"model"``)."""
    model = d.get("model")
    if model == CoulombViscousBaseline.model:
        return CoulombViscousBaseline.from_dict(d)
    if model == StribeckBaseline.model:
        return StribeckBaseline.from_dict(d)
    raise InputError(f"baseline: unknown model {model!r} (known: coulomb-viscous, stribeck)")
