"""The parametric friction baselines (``family`` name, model F̂(ẏ) [N] of the velocity ẏ [m/s]):

- ``coulomb-viscous`` `CoulombViscousBaseline`: Fv·ẏ + Fc·sign(ẏ) + offset (linear LS);
- ``asymmetric`` `AsymmetricCoulombBaseline`: Fv·ẏ + Fc+·[ẏ>0] − Fc−·[ẏ<0] (linear LS);
- ``stribeck`` `StribeckBaseline`: (Fc + (Fs − Fc)·exp(−(ẏ/vs)²))·tanh(ẏ/ε) + Fv·ẏ + offset
  (scipy.optimize.least_squares from a Coulomb–viscous start; ε fixed);
- ``lugre-static`` `LuGreStaticBaseline`: the steady state of LuGre,
  (Fc + (Fs − Fc)·exp(−(ẏ/vs)²))·sign(ẏ) + σ2·ẏ + offset (nonlinear LS).

All are velocity-only static models: they cannot represent stick.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np

from ..errors import InputError, ParameterError
from ._parametric import VELOCITY_ONLY, ParametricBaseline, flag, parallel_decimate, undetermined

__all__ = ["CoulombViscousBaseline", "AsymmetricCoulombBaseline", "StribeckBaseline",
           "LuGreStaticBaseline", "BASELINE_FAMILIES", "baseline_from_dict"]


def _sign(v: float) -> float:
    return 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)


def _linear_design(v: np.ndarray, a: np.ndarray, y: np.ndarray, *, mass: bool,
                   asymmetric: bool, q: int, min_speed: float
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Regressors ([ÿ,] ẏ, the Coulomb columns) and target after parallel decimation and the
    speed mask.
    """
    coul = [(v > 0).astype(float), -(v < 0).astype(float)] if asymmetric \
        else [np.sign(v), np.ones_like(v)]
    cols = ([a] if mass else []) + [v, *coul]
    *cols, y = parallel_decimate([*cols, y], q)
    X = np.column_stack(cols)
    if min_speed > 0:
        keep = np.abs(X[:, 1 if mass else 0]) >= min_speed
        X, y = X[keep], y[keep]
    return X, y


def _linear_solve(X: np.ndarray, y: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(θ, σ, residual, covariance) of ordinary least squares."""
    from scipy.linalg import lstsq

    if np.linalg.matrix_rank(X) < X.shape[1]:
        raise InputError("patterns: column 'velocity': the regressors are singular (the "
                         "velocity must take both signs and vary)")
    theta, *_ = lstsq(X, y)
    resid = y - X @ theta
    sigma2 = float(resid @ resid) / (X.shape[0] - X.shape[1])
    cov = sigma2 * np.linalg.inv(X.T @ X)
    return theta, np.sqrt(np.clip(np.diag(cov), 0.0, None)), resid, cov


# ------------------------------------------------------------------ linear families
class CoulombViscousBaseline(ParametricBaseline):
    """Viscous + Coulomb (+ offset) friction by linear least squares:
    F̂ = Fv·ẏ + Fc·sign(ẏ) + offset. A velocity-only static model: it cannot represent
    stick.

    Parameters
    ----------
    estimate_mass, decimate, min_speed_m_per_s
        See `ParametricBaseline`.

    Attributes
    ----------
    params_ : dict
        ``viscous_Ns_per_m`` Fv [N·s/m], ``coulomb_N`` Fc [N], ``offset_N`` [N] (and
        ``mass_kg`` with ``estimate_mass``); ``std_``, ``mass_kg_``, ``relative_error_``…
        as in `ParametricBaseline`.
    """

    family: ClassVar[str] = "coulomb-viscous"
    description: ClassVar[str] = "Fv·ẏ + Fc·sign(ẏ) + offset; " + VELOCITY_ONLY
    curve_params: ClassVar[tuple[str, ...]] = ("viscous_Ns_per_m", "coulomb_N", "offset_N")
    _asymmetric: ClassVar[bool] = False

    def _design(self, v: np.ndarray, a: np.ndarray, y: np.ndarray, q: int
                ) -> tuple[Any, np.ndarray]:
        return _linear_design(v, a, y, mass=self.estimate_mass, asymmetric=self._asymmetric,
                              q=q, min_speed=self.min_speed_m_per_s)

    def _solve(self, X: Any, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        theta, std, resid, self._cov = _linear_solve(X, y)
        self._sensitivity = np.sqrt(np.mean(np.asarray(X, float) ** 2, axis=0))
        return theta, std, resid

    def _curve(self, v: np.ndarray) -> np.ndarray:
        fv, fc, off = self._theta
        return fv * v + fc * np.sign(v) + off

    def _scalar_curve(self, v: float) -> float:
        fv, fc, off = self._theta
        return fv * v + fc * _sign(v) + off


class AsymmetricCoulombBaseline(CoulombViscousBaseline):
    """Viscous friction with separate Coulomb levels per direction, by linear least squares:
    F̂ = Fv·ẏ + Fc+·[ẏ>0] − Fc−·[ẏ<0]. With ẏ ≠ 0 this spans the same space as
    Fc·sign(ẏ) + offset, so no extra offset is fitted; ``coulomb_N`` = (Fc+ + Fc−)/2 and
    ``offset_N`` = (Fc+ − Fc−)/2 are reported as the equivalent symmetric form. A
    velocity-only static model: it cannot represent stick.

    Parameters
    ----------
    estimate_mass, decimate, min_speed_m_per_s
        See `ParametricBaseline`.

    Attributes
    ----------
    params_ : dict
        ``viscous_Ns_per_m``, ``coulomb_pos_N`` Fc+ and ``coulomb_neg_N`` Fc− [N] (fitted),
        ``coulomb_N`` and ``offset_N`` (derived, with their standard deviations).
    """

    family: ClassVar[str] = "asymmetric"
    description: ClassVar[str] = "Fv·ẏ + Fc+·[ẏ>0] − Fc−·[ẏ<0]; " + VELOCITY_ONLY
    curve_params: ClassVar[tuple[str, ...]] = ("viscous_Ns_per_m", "coulomb_pos_N",
                                               "coulomb_neg_N")
    _asymmetric: ClassVar[bool] = True

    def _all_params(self) -> tuple[str, ...]:
        return ("viscous_Ns_per_m", "coulomb_N", "offset_N", "coulomb_pos_N", "coulomb_neg_N")

    def _coulomb_levels(self) -> tuple[str, ...]:
        return ("coulomb_pos_N", "coulomb_neg_N")

    def _derived(self, values: dict[str, float], std: dict[str, float]) -> None:
        pos, neg = values["coulomb_pos_N"], values["coulomb_neg_N"]
        values["coulomb_N"] = 0.5 * (pos + neg)
        values["offset_N"] = 0.5 * (pos - neg)
        cov = self._cov
        i, j = cov.shape[0] - 2, cov.shape[0] - 1
        std["coulomb_N"] = 0.5 * math.sqrt(max(0.0, cov[i, i] + cov[j, j] + 2 * cov[i, j]))
        std["offset_N"] = 0.5 * math.sqrt(max(0.0, cov[i, i] + cov[j, j] - 2 * cov[i, j]))

    def _curve(self, v: np.ndarray) -> np.ndarray:
        fv, pos, neg = self._theta
        return fv * v + np.where(v > 0, pos, 0.0) - np.where(v < 0, neg, 0.0)

    def _scalar_curve(self, v: float) -> float:
        fv, pos, neg = self._theta
        return fv * v + (pos if v > 0.0 else (-neg if v < 0.0 else 0.0))


# ------------------------------------------------------------------ nonlinear families
class _StribeckCurveBaseline(ParametricBaseline):
    """Shared fit of the Stribeck-curve families (Fv, Fc, Fs, vs, offset) by
    scipy.optimize.least_squares from a Coulomb–viscous start.
    """

    curve_params: ClassVar[tuple[str, ...]] = ("viscous_Ns_per_m", "coulomb_N", "static_N",
                                               "stribeck_velocity_m_per_s", "offset_N")

    def _positive(self) -> tuple[str, ...]:
        return ("stribeck_velocity_m_per_s",)

    def _checks(self, v: np.ndarray) -> list[dict[str, Any]]:
        """Besides the viscous and Coulomb signs: a static level below the Coulomb level, a
        breakaway speed below the velocity resolution, and a Stribeck region the data do not
        reach (fewer than 1 % of the fit rows, or 20, slower than 2·vs).
        """
        out = super()._checks(v)
        fc, fs = self.params_["coulomb_N"], self.params_["static_N"]
        vs = self.params_["stribeck_velocity_m_per_s"]
        if self._significantly_below("static_N", fc, self.std_.get("coulomb_N", 0.0)):
            out.append(flag("static_N", fs, "non-physical",
                            f"non-physical fit: static level Fs = {fs:.4g} N below the Coulomb "
                            f"level Fc = {fc:.4g} N (a breakaway lower than the sliding "
                            "friction)"))
        res = self.velocity_resolution_m_per_s_
        if vs < res:
            out.append(flag("stribeck_velocity_m_per_s", vs, "non-physical",
                            f"non-physical fit: breakaway speed vs = {1e3 * vs:.3g} mm/s below "
                            f"the velocity resolution {1e3 * res:.3g} mm/s "
                            f"({self._resolution_name()}): its {fs:.4g} N breakaway level on a "
                            f"{fc:.4g} N Coulomb level is not a Stribeck effect the data "
                            "resolve"))
        slow = int(np.count_nonzero(np.abs(v) < 2.0 * vs))
        if v.size and slow < max(20, 0.01 * v.size):
            for name, val in (("static_N", fs), ("stribeck_velocity_m_per_s", vs)):
                out.append(flag(name, val, "undetermined",
                                f"parameter {name} = {val:.4g} is not determined by these "
                                f"data: only {slow} of the {v.size} fit samples are slower "
                                f"than 2·vs = {2e3 * vs:.3g} mm/s, where it acts"))
        return out

    def _resolution_name(self) -> str:
        return "the patterns' recorded velocity resolution"

    def _sign_array(self, v: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def _curve_theta(self, v: np.ndarray, fv: float, fc: float, fs: float, vs: float,
                     off: float) -> np.ndarray:
        return (fc + (fs - fc) * np.exp(-(v / vs) ** 2)) * self._sign_array(v) + fv * v + off

    def _curve(self, v: np.ndarray) -> np.ndarray:
        return self._curve_theta(v, *self._theta)

    def _scalar_sign(self, v: float) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    def _scalar_curve(self, v: float) -> float:
        fv, fc, fs, vs, off = self._theta
        r = v / vs          # r * r, not r ** 2: inf (exp → 0) instead of OverflowError
        g = fc + (fs - fc) * math.exp(-(r * r))
        return g * self._scalar_sign(v) + fv * v + off

    def _design(self, v: np.ndarray, a: np.ndarray, y: np.ndarray, q: int
                ) -> tuple[Any, np.ndarray]:
        # nonlinear in ẏ: decimate the inputs, evaluate the model on them
        v, a, y = parallel_decimate([v, a, y], q)
        if self.min_speed_m_per_s > 0:
            keep = np.abs(v) >= self.min_speed_m_per_s
            v, a, y = v[keep], a[keep], y[keep]
        return (v, a), y

    def _solve(self, design: Any, target: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        from scipy.optimize import least_squares

        v, a = design
        m = self.estimate_mass
        X, y = _linear_design(v, a, target, mass=m, asymmetric=False, q=1, min_speed=0.0)
        start = _linear_solve(X, y)[0]                            # the linear start
        vscale = max(float(np.std(v)), 1e-9)
        fv, fc, off = (float(x) for x in start[-3:])
        x0 = ([float(start[0])] if m else []) + [fv, fc, 1.2 * fc, 0.05 * vscale, off]
        lo = ([-np.inf] if m else []) + [-np.inf, -np.inf, -np.inf, 1e-9 * vscale, -np.inf]
        scale = np.abs(np.array(x0, dtype=float)) + 1e-12

        def resid(x: np.ndarray) -> np.ndarray:
            k = 1 if m else 0
            model = self._curve_theta(v, *x[k:])
            if m:
                model = model + x[0] * a
            return model - target

        sol = least_squares(resid, np.array(x0, dtype=float), bounds=(lo, np.inf),
                            x_scale=scale, method="trf")
        r = sol.fun
        self._sensitivity = np.sqrt(np.mean(np.asarray(sol.jac, float) ** 2, axis=0))
        dof = max(1, r.size - sol.x.size)
        sigma2 = float(r @ r) / dof
        try:
            cov = sigma2 * np.linalg.pinv(sol.jac.T @ sol.jac)
            std = np.sqrt(np.clip(np.diag(cov), 0.0, None))
            # the pseudo-inverse gives 0 variance to a direction the data do not see: such
            # parameters are undetermined (infinite σ), not exact
            std[undetermined(np.asarray(sol.jac))] = math.inf
        except np.linalg.LinAlgError:  # pragma: no cover
            std = np.full(sol.x.size, np.nan)
        return sol.x, std, r


class StribeckBaseline(_StribeckCurveBaseline):
    """Stribeck + Coulomb + viscous friction with a smooth sign, by nonlinear least squares:
    F̂ = (Fc + (Fs − Fc)·exp(−(ẏ/vs)²))·tanh(ẏ/ε) + Fv·ẏ + offset. A velocity-only static
    model: it cannot represent stick.

    Parameters
    ----------
    estimate_mass, decimate, min_speed_m_per_s
        See `ParametricBaseline`.
    smooth_velocity_m_per_s : float
        ε [m/s] of the smooth sign tanh(ẏ/ε) (fixed, default 1e-3 m/s).

    Attributes
    ----------
    params_ : dict
        ``viscous_Ns_per_m`` Fv [N·s/m], ``coulomb_N`` Fc [N], ``static_N`` Fs [N]
        (breakaway level), ``stribeck_velocity_m_per_s`` vs [m/s], ``offset_N`` [N].
    """

    family: ClassVar[str] = "stribeck"
    description: ClassVar[str] = ("(Fc + (Fs − Fc)·exp(−(ẏ/vs)²))·tanh(ẏ/ε) + Fv·ẏ + offset; "
                                  + VELOCITY_ONLY)
    _params: ClassVar[tuple[str, ...]] = (*ParametricBaseline._params,
                                          "smooth_velocity_m_per_s")

    def __init__(self, *, estimate_mass: bool = False, decimate: int | str = "auto",
                 min_speed_m_per_s: float = 0.0, smooth_velocity_m_per_s: float = 1e-3
                 ) -> None:
        super().__init__(estimate_mass=estimate_mass, decimate=decimate,
                         min_speed_m_per_s=min_speed_m_per_s)
        eps = smooth_velocity_m_per_s
        if not (isinstance(eps, int | float) and not isinstance(eps, bool)
                and math.isfinite(eps) and eps > 0):
            raise ParameterError("smooth_velocity_m_per_s", f"must be > 0, got {eps}")
        self.smooth_velocity_m_per_s = eps

    def _sign_array(self, v: np.ndarray) -> np.ndarray:
        return np.tanh(v / self.smooth_velocity_m_per_s)

    def _model_resolution(self) -> float:
        return float(self.smooth_velocity_m_per_s)

    def _resolution_name(self) -> str:
        res = getattr(self, "velocity_resolution_m_per_s_", 0.0)
        return ("the smooth-sign width ε of this model"
                if res <= self.smooth_velocity_m_per_s else
                "the patterns' recorded velocity resolution")

    def _scalar_sign(self, v: float) -> float:
        return math.tanh(v / self.smooth_velocity_m_per_s)


class LuGreStaticBaseline(_StribeckCurveBaseline):
    """The static (steady-state) part of the LuGre model, by nonlinear least squares:
    F̂ = gs(ẏ)·sign(ẏ) + σ2·ẏ + offset, gs(ẏ) = Fc + (Fs − Fc)·exp(−(ẏ/vs)²) — what LuGre
    friction settles to at constant velocity (its bristle state z = gs(ẏ)·sign(ẏ)/σ0). A
    velocity-only static model: it cannot represent stick, nor LuGre's presliding
    (bristle) dynamics.

    Parameters
    ----------
    estimate_mass, decimate, min_speed_m_per_s
        See `ParametricBaseline`.

    Attributes
    ----------
    params_ : dict
        ``viscous_Ns_per_m`` σ2 [N·s/m], ``coulomb_N`` Fc [N], ``static_N`` Fs [N],
        ``stribeck_velocity_m_per_s`` vs [m/s], ``offset_N`` [N].
    """

    family: ClassVar[str] = "lugre-static"
    description: ClassVar[str] = ("steady-state LuGre: (Fc + (Fs − Fc)·exp(−(ẏ/vs)²))·sign(ẏ) "
                                  "+ σ2·ẏ + offset; " + VELOCITY_ONLY)

    def _sign_array(self, v: np.ndarray) -> np.ndarray:
        return np.sign(v)

    def _scalar_sign(self, v: float) -> float:
        return _sign(v)


#: Family name -> class.
BASELINE_FAMILIES: dict[str, type[ParametricBaseline]] = {
    "coulomb-viscous": CoulombViscousBaseline,
    "asymmetric": AsymmetricCoulombBaseline,
    "stribeck": StribeckBaseline,
    "lugre-static": LuGreStaticBaseline,
}


def baseline_from_dict(d: dict[str, Any], *, source: str = "baseline") -> ParametricBaseline:
    """Rebuild a fitted baseline from its `ParametricBaseline.to_dict` form (dispatching on
    ``"family"``), validating every key.

    Parameters
    ----------
    d : dict
        The parametric estimator file's object.
    source : str
        Its name, in error messages.
    """
    from ._parametric import FILE_VERSION

    if not isinstance(d, dict):
        raise InputError(f"{source}: expected a JSON object at top level")
    family = d.get("family")
    cls = BASELINE_FAMILIES.get(family) if isinstance(family, str) else None
    if cls is None:
        raise InputError(f"{source}: key 'family': unknown family {family!r} (known: "
                         f"{', '.join(BASELINE_FAMILIES)})")
    if "format_version" in d and d["format_version"] != FILE_VERSION:
        raise InputError(f"{source}: key 'format_version': unsupported version "
                         f"{d['format_version']!r} (this frictionnet reads [{FILE_VERSION}])")
    return cls.from_dict(d, source=source)
