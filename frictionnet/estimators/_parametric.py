"""Parametric friction baselines fitted by least squares (the reference every network is
compared with), behind one base class, `ParametricBaseline`.

Families (``family`` name, model F̂(ẏ) [N] of the velocity ẏ [m/s]):

- ``coulomb-viscous`` `CoulombViscousBaseline`: Fv·ẏ + Fc·sign(ẏ) + offset (linear LS).
- ``asymmetric`` `AsymmetricCoulombBaseline`: Fv·ẏ + Fc+·[ẏ>0] − Fc−·[ẏ<0] (linear LS).
- ``stribeck`` `StribeckBaseline`: (Fc + (Fs − Fc)·exp(−(ẏ/vs)²))·tanh(ẏ/ε) + Fv·ẏ + offset
  (scipy.optimize.least_squares from a Coulomb–viscous start; ε fixed).
- ``lugre-static`` `LuGreStaticBaseline`: the steady state of the LuGre model,
  gs(ẏ)·sign(ẏ) + σ2·ẏ + offset with gs(ẏ) = Fc + (Fs − Fc)·exp(−(ẏ/vs)²) (nonlinear LS).

All are velocity-only static models (``inputs = ("velocity",)``): they cannot represent
stick — at rest the real friction balances whatever force is applied, which they do not
read. With ``estimate_mass=True`` the inverse model τ = M·ÿ + F̂(ẏ) is fitted to the force
τ (the IDIM-LS form of the EMPS benchmark, docs/SPEC.md §7); otherwise F̂(ẏ) is fitted to
the friction target FAc = e1 − M·ÿ of the patterns. Each fit gives standard deviations
(σ²·(XᵀX)⁻¹, or σ²·(JᵀJ)⁻¹ at the solution), the relative error on its target
(``relative_error``, a fraction, named by ``error_name``), and ``warnings`` (a parameter
whose standard deviation exceeds its value, or that the data do not determine at all — a
direction of (JᵀJ) the pseudo-inverse would call exact gets σ = inf instead: logged and
listed).

sklearn-like: ``fit(patterns)``, ``predict(patterns)`` (the target per row),
``error(patterns)`` (relative error — lower is better; ``score`` is a deprecated alias).
Each implements the estimator protocol (``estimate``, ``estimate_array``…).

Parallel decimation (IDIM-LS)
-----------------------------
``decimate=q`` passes every regressor column and the target through
scipy.signal.decimate (Chebyshev anti-alias filter, zero phase, keep one sample in q)
before the fit, as in the published EMPS identification. ``decimate="auto"`` (the default)
takes ``q = floor(fs / fc)`` from the patterns' metadata (sample rate fs = 1/
``sample_period_s``, the differentiation filter's ``params.cutoff_hz`` fc): the IDIM-LS rule
of a data filter at ≈ 5× the dynamics' bandwidth and a parallel filter (cutoff 0.8·fs/(2q)
= 0.4·fc) at ≈ 2×; 1 kHz data filtered at 100 Hz gives q = 10, the EMPS recipe. Patterns
without a recorded cutoff (Savitzky–Golay, or a bare DataFrame) are not decimated, and q is
lowered so that at least 100 samples remain. ``decimate=1`` turns it off.

Parametric estimator file
-------------------------
`ParametricBaseline.save` writes JSON: the `to_dict` form — ``"format":
"frictionnet-estimator"``, ``"format_version": 1``, ``"family"``, ``"inputs"``, the
settings (``estimate_mass``, ``decimate``, ``min_speed_m_per_s``, ``smooth_velocity_m_per_s``
for stribeck), each parameter by its name with units (``viscous_Ns_per_m``, ``coulomb_N``…)
and its standard deviation as ``<name>_std``, the fit quality (``relative_error``,
``error_name``, ``target``, ``n_samples``, ``decimate_used``, ``warnings``). `load_estimator`
reads it (and ``fit-baseline --json`` output, which is the same object plus the patterns'
names).

NumPy only at import; the fits import scipy.
"""

from __future__ import annotations

import json
import logging
import math
import numbers
import os
import warnings as _warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from .._io import atomic_path
from .._version import __version__
from ..errors import InputError, ParameterError
from ._base import EstimatorBase

__all__ = ["ParametricBaseline", "CoulombViscousBaseline", "AsymmetricCoulombBaseline",
           "StribeckBaseline", "LuGreStaticBaseline", "BASELINE_FAMILIES", "ESTIMATOR_FORMAT",
           "baseline_from_dict"]

_log = logging.getLogger(__name__)

#: Value of the ``format`` key of a parametric estimator file.
ESTIMATOR_FORMAT = "frictionnet-estimator"
_FILE_VERSION = 1
_MAX_ABS = 1e12
_MIN_SAMPLES_AFTER_DECIMATION = 100

_VELOCITY_ONLY = ("velocity-only static model: F̂ depends on ẏ alone, so it cannot represent "
                  "stick (at rest the friction balances the applied force, which it does not "
                  "read)")


def _pattern_columns(patterns: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                     float | None]:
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


def auto_decimation(patterns: Any, n_rows: int) -> int:
    """The ``decimate="auto"`` factor for these patterns (module docstring)."""
    meta = getattr(patterns, "metadata", None) or {}
    params = meta.get("params") if isinstance(meta, dict) else None
    cutoff = params.get("cutoff_hz") if isinstance(params, dict) else None
    dt = meta.get("sample_period_s") if isinstance(meta, dict) else None
    try:
        q = int(math.floor(1.0 / (float(dt) * float(cutoff)) + 1e-9))
    except (TypeError, ValueError, ZeroDivisionError, OverflowError):
        return 1
    q = min(q, n_rows // _MIN_SAMPLES_AFTER_DECIMATION)
    return max(1, q)


def _check_decimate(q: Any) -> int | str:
    if q == "auto":
        return "auto"
    if isinstance(q, bool) or not isinstance(q, numbers.Real) or int(q) != q or q < 1:
        raise ParameterError("decimate", f"must be an integer ≥ 1 or 'auto', got {q!r}")
    return int(q)


def _rel(target: np.ndarray, resid: np.ndarray) -> float:
    norm = float(np.linalg.norm(target))
    return float(np.linalg.norm(resid) / norm) if norm > 0 else math.nan


def _sign(v: float) -> float:
    return 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)


def _undetermined(jac: np.ndarray, rel_tol: float = 1e-8) -> np.ndarray:
    """Parameters (columns of the residual's Jacobian) the data do not determine: a column
    of zeros, or a share > 10 % in a direction of the column-scaled Jacobian whose singular
    value is below ``rel_tol`` of the largest.
    """
    norms = np.linalg.norm(jac, axis=0)
    out = ~(norms > 0)
    if jac.size == 0 or out.all():
        return out
    scaled = jac[:, ~out] / norms[~out]
    _, sv, vt = np.linalg.svd(scaled, full_matrices=False)
    null = vt[sv <= rel_tol * sv.max()]
    if null.size:
        out[np.flatnonzero(~out)[np.abs(null).max(axis=0) > 0.1]] = True
    return out


@dataclass
class ParametricBaseline(EstimatorBase):
    """Base class of the parametric friction baselines (module docstring).

    Parameters
    ----------
    estimate_mass : bool
        Fit τ = M·ÿ + F̂(ẏ) to the *force* column (M estimated) instead of F̂(ẏ) to the
        *friction* column (M as in the patterns).
    decimate : int or "auto"
        IDIM-LS parallel decimation factor applied to regressors and target before the fit;
        ``"auto"`` (default) chooses it from the patterns' sample rate and filter cutoff;
        1 = none.
    min_speed_m_per_s : float
        Leave out samples with |ẏ| below this speed [m/s] (sticking and presliding, where
        friction is not a function of velocity); 0 keeps all.

    Attributes (after `fit`)
    ------------------------
    mass_kg : float or None
        M [kg]: estimated, or the patterns' (None if unknown).
    std : dict
        Standard deviation of each fitted parameter, keyed by parameter name.
    relative_error : float
        ‖y − ŷ‖/‖y‖ on the fitted (decimated) data, a fraction; ``y`` is the target
        (`error_name` says which).
    n_samples, decimate_used : int
        Samples in the fit, decimation factor applied.
    warnings : list of str
        Doubts about the fit (parameters whose standard deviation exceeds their value, or
        that the data do not determine: σ = inf).
    """

    estimate_mass: bool = False
    decimate: int | str = "auto"
    min_speed_m_per_s: float = 0.0
    mass_kg: float | None = None
    offset_N: float = math.nan
    std: dict[str, float] = field(default_factory=dict)
    relative_error: float = math.nan
    n_samples: int = 0
    decimate_used: int = 0
    warnings: list[str] = field(default_factory=list)

    family: ClassVar[str] = ""
    description: ClassVar[str] = ""
    kind: ClassVar[str] = "parametric"
    inputs: ClassVar[tuple[str, ...]] = ("velocity",)
    #: Parameters of the friction curve F̂(ẏ) (attribute names, with units).
    curve_params: ClassVar[tuple[str, ...]] = ()
    #: Settings saved with the parameters (besides the common ones).
    _settings: ClassVar[tuple[str, ...]] = ()

    def __post_init__(self) -> None:
        if not (isinstance(self.min_speed_m_per_s, int | float)
                and math.isfinite(self.min_speed_m_per_s) and self.min_speed_m_per_s >= 0):
            raise ParameterError("min_speed_m_per_s", f"must be ≥ 0, got "
                                                      f"{self.min_speed_m_per_s}")
        self.decimate = _check_decimate(self.decimate)

    # ---------------------------------------------------------------- description
    @property
    def model(self) -> str:
        """The family name (the version-0.1 name of this attribute)."""
        return self.family

    @property
    def target(self) -> str:
        """``"force"`` (τ, with ``estimate_mass``) or ``"friction"`` (FAc)."""
        return "force" if self.estimate_mass else "friction"

    @property
    def error_name(self) -> str:
        """What `relative_error` measures, e.g. ``"‖τ − τ̂‖/‖τ‖ (force τ)"``."""
        if self.estimate_mass:
            return "‖τ − τ̂‖/‖τ‖ (force τ = M·ÿ + F)"
        return "‖F − F̂‖/‖F‖ (friction target FAc)"

    def fitted_params(self) -> tuple[str, ...]:
        """Names of the parameters `fit` estimates (mass first with ``estimate_mass``)."""
        return (("mass_kg",) if self.estimate_mass else ()) + self._fit_names()

    def _fit_names(self) -> tuple[str, ...]:
        return self.curve_params

    # ---------------------------------------------------------------- the model
    def _curve(self, v: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def _columns(self, cols: list[np.ndarray]) -> np.ndarray:
        self._check_fitted()
        return self._curve(cols[0])

    def _check_fitted(self) -> None:
        if any(not math.isfinite(float(getattr(self, k))) for k in self.curve_params):
            raise InputError(f"{type(self).__name__}: not fitted (call fit(patterns) or "
                             "load a parametric estimator file)")

    # ---------------------------------------------------------------- fitting
    def _factor(self, patterns: Any, n_rows: int) -> int:
        if self.decimate == "auto":
            return auto_decimation(patterns, n_rows)
        return int(self.decimate)

    def _design(self, patterns: Any, q: int) -> tuple[Any, np.ndarray]:
        """(model inputs, target) after decimation and the speed mask."""
        raise NotImplementedError  # pragma: no cover

    def _predict_design(self, design: Any) -> np.ndarray:
        raise NotImplementedError  # pragma: no cover

    def fit(self, patterns: Any) -> ParametricBaseline:
        """Fit on patterns (a `Patterns` or a frame/mapping with force, velocity,
        acceleration and friction columns); returns self.
        """
        f, *_rest, mass = _pattern_columns(patterns)
        q = self._factor(patterns, f.size)
        design, y = self._design(patterns, q)
        names = self.fitted_params()
        if y.size <= 2 * len(names):
            raise InputError(f"patterns: {y.size} rows, too few to fit {len(names)} "
                             "parameters")
        if not self.estimate_mass:
            self.mass_kg = mass
        theta, std, resid = self._solve(design, y)
        self.std = {}
        for name, val, s in zip(names, theta, std, strict=True):
            setattr(self, name, float(val))
            self.std[name] = float(s)
        self._after_fit()
        self.relative_error = _rel(y, resid)
        self.n_samples = int(y.size)
        self.decimate_used = q
        self.warnings = self._doubts()
        for w in self.warnings:
            _log.warning("%s fit: %s", self.family, w)
        return self

    def _solve(self, design: Any, y: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover
        raise NotImplementedError

    def _after_fit(self) -> None:
        """Derived quantities after `fit` (none by default)."""

    def _doubts(self) -> list[str]:
        out = []
        for name in self.fitted_params():
            val, s = float(getattr(self, name)), self.std.get(name, math.nan)
            if s == math.inf:
                out.append(f"parameter {name} = {val:.4g} is not determined by these data "
                           "(the fit is insensitive to it: infinite standard deviation); its "
                           "value is the starting guess or a bound")
            elif math.isfinite(s) and s > abs(val):
                out.append(f"parameter {name} = {val:.4g} has a standard deviation {s:.3g} "
                           "larger than its value (not identifiable from these data)")
        return out

    def predict(self, patterns: Any) -> np.ndarray:
        """The model's target for every row of ``patterns`` (no decimation): the friction
        F̂(ẏ) [N], or with ``estimate_mass`` the force τ̂ = M·ÿ + F̂(ẏ) [N].
        """
        self._check_fitted()
        _, v, a, _, _ = _pattern_columns(patterns)
        pred = self._curve(v)
        if self.estimate_mass:
            pred = pred + float(self.mass_kg) * a  # type: ignore[arg-type]
        return pred

    def error(self, patterns: Any) -> float:
        """Relative error ‖y − ŷ‖/‖y‖ (fraction; lower is better) on other patterns, on
        the same target and with the same decimation and speed mask as the fit, so it is
        comparable with `relative_error` (`error_name` says what y is).
        """
        self._check_fitted()
        q = self.decimate_used or self._factor(patterns, _pattern_columns(patterns)[0].size)
        design, y = self._design(patterns, q)
        return _rel(y, y - self._predict_design(design))

    def score(self, patterns: Any) -> float:
        """Deprecated alias of `error` (it returns an error, not a scikit-learn score)."""
        _warnings.warn("score() returns an error (lower is better); use error()",
                       DeprecationWarning, stacklevel=2)
        return self.error(patterns)

    # ---------------------------------------------------------------- files
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready parameters, standard deviations and fit quality (the parametric
        estimator file; module docstring).
        """
        d: dict[str, Any] = {
            "format": ESTIMATOR_FORMAT, "format_version": _FILE_VERSION,
            "family": self.family, "model": self.family, "inputs": list(self.inputs),
            "description": self.description, "estimate_mass": self.estimate_mass,
            "decimate": self.decimate, "min_speed_m_per_s": self.min_speed_m_per_s,
        }
        d.update({k: getattr(self, k) for k in self._settings})
        d["mass_kg"] = self.mass_kg
        d.update({k: float(getattr(self, k)) for k in self._all_params()})
        d.update({"relative_error": self.relative_error,
                  "relative_error_percent": 100.0 * self.relative_error,
                  "error_name": self.error_name, "target": self.target,
                  "n_samples": self.n_samples, "decimate_used": self.decimate_used,
                  "warnings": list(self.warnings), "software_version": __version__})
        d.update({f"{k}_std": v for k, v in self.std.items()})
        return d

    def _all_params(self) -> tuple[str, ...]:
        return self.curve_params

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the fitted model as a parametric estimator file (``.json``), atomically."""
        self._check_fitted()
        p = Path(path)
        if p.suffix.lower() != ".json":
            raise InputError(f"{p}: a parametric estimator file must end in .json")
        d = {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
             for k, v in self.to_dict().items()}
        with atomic_path(p) as tmp:
            tmp.write_text(json.dumps(d, indent=2, allow_nan=False) + "\n")
        return p

    @classmethod
    def from_dict(cls, d: dict[str, Any], *, source: str = "<memory>") -> ParametricBaseline:
        """Rebuild a fitted baseline from its `to_dict` form, validating every key."""
        if not isinstance(d, dict):
            raise InputError(f"{source}: expected a JSON object at top level")

        def number(key: str, *, positive: bool = False, optional: bool = False) -> Any:
            val = d.get(key)
            if val is None and optional:
                return None
            if isinstance(val, bool) or not isinstance(val, int | float) \
                    or not math.isfinite(val) or abs(val) > _MAX_ABS \
                    or (positive and not val > 0):
                want = "a positive finite number" if positive else "a finite number"
                raise InputError(f"{source}: key '{key}': expected {want}, got {val!r}")
            return float(val)

        kwargs: dict[str, Any] = {}
        for key in ("estimate_mass",):
            if not isinstance(d.get(key, False), bool):
                raise InputError(f"{source}: key '{key}': expected true or false")
            kwargs[key] = d.get(key, False)
        try:
            kwargs["decimate"] = _check_decimate(d.get("decimate", "auto"))
        except ParameterError as exc:
            raise InputError(f"{source}: key 'decimate': {exc}") from None
        kwargs["min_speed_m_per_s"] = number("min_speed_m_per_s", optional=True) or 0.0
        if kwargs["min_speed_m_per_s"] < 0:
            raise InputError(f"{source}: key 'min_speed_m_per_s': must be ≥ 0")
        for key in cls._settings:
            if key in d:
                kwargs[key] = number(key, positive=True)
        if "asymmetric" in d and cls is CoulombViscousBaseline:
            kwargs["asymmetric"] = bool(d["asymmetric"])
        try:
            obj = cls(**kwargs)
        except ParameterError as exc:
            raise InputError(f"{source}: {exc}") from None
        for key in obj._all_params():
            if key not in d:
                raise InputError(f"{source}: missing key '{key}'")
            setattr(obj, key, number(key, positive=key in obj._positive()))
        obj.mass_kg = number("mass_kg", positive=True, optional=True)
        if obj.estimate_mass and obj.mass_kg is None:
            raise InputError(f"{source}: key 'mass_kg': needed with estimate_mass")
        obj.std = {}
        for k, v in d.items():
            if k.endswith("_std") and isinstance(v, int | float) and not isinstance(v, bool):
                obj.std[k[:-4]] = float(v)
        rel = d.get("relative_error")
        obj.relative_error = float(rel) if isinstance(rel, int | float) \
            and not isinstance(rel, bool) else math.nan
        n = d.get("n_samples", 0)
        obj.n_samples = int(n) if isinstance(n, int) and not isinstance(n, bool) else 0
        q = d.get("decimate_used", 0)
        obj.decimate_used = int(q) if isinstance(q, int) and not isinstance(q, bool) else 0
        w = d.get("warnings", [])
        obj.warnings = [str(x) for x in w] if isinstance(w, list) else []
        obj._after_fit()
        return obj

    def _positive(self) -> tuple[str, ...]:
        return ()

    def metadata(self) -> dict[str, Any]:
        """Description for log metadata."""
        return {"kind": self.kind, "family": self.family,
                **{k: float(getattr(self, k)) for k in self._all_params()}}


# ------------------------------------------------------------------ linear families
@dataclass
class CoulombViscousBaseline(ParametricBaseline):
    """Viscous + Coulomb (+ offset) friction by linear least squares:
    F̂ = Fv·ẏ + Fc·sign(ẏ) + offset. A velocity-only static model: it cannot represent
    stick.

    Parameters
    ----------
    estimate_mass, decimate, min_speed_m_per_s
        See `ParametricBaseline`.
    asymmetric : bool
        Fit the ``asymmetric`` family instead (separate Coulomb levels, see
        `AsymmetricCoulombBaseline`); kept for compatibility.

    Attributes (after `fit`)
    ------------------------
    viscous_Ns_per_m, coulomb_N, offset_N : float
        Fv [N·s/m], Fc [N], offset [N].
    coulomb_pos_N, coulomb_neg_N : float
        Fc+ and Fc− [N] (equal to coulomb_N when symmetric).
    """

    asymmetric: bool = False
    viscous_Ns_per_m: float = math.nan
    coulomb_N: float = math.nan
    coulomb_pos_N: float = math.nan
    coulomb_neg_N: float = math.nan

    family: ClassVar[str] = "coulomb-viscous"
    description: ClassVar[str] = "Fv·ẏ + Fc·sign(ẏ) + offset; " + _VELOCITY_ONLY
    curve_params: ClassVar[tuple[str, ...]] = ("viscous_Ns_per_m", "coulomb_N", "offset_N")

    @property
    def family_name(self) -> str:
        """``"asymmetric"`` when fitted with asymmetric Coulomb levels."""
        return "asymmetric" if self.asymmetric else self.family

    def _fit_names(self) -> tuple[str, ...]:
        if self.asymmetric:  # Fc+·[ẏ>0] − Fc−·[ẏ<0] already spans the offset
            return ("viscous_Ns_per_m", "coulomb_pos_N", "coulomb_neg_N")
        return self.curve_params

    def _all_params(self) -> tuple[str, ...]:
        return ("viscous_Ns_per_m", "coulomb_N", "offset_N", "coulomb_pos_N",
                "coulomb_neg_N") if self.asymmetric else self.curve_params

    def _regressors(self, v: np.ndarray) -> list[np.ndarray]:
        if self.asymmetric:
            return [v, (v > 0).astype(float), -(v < 0).astype(float)]
        return [v, np.sign(v), np.ones_like(v)]

    def _design(self, patterns: Any, q: int) -> tuple[Any, np.ndarray]:
        f, v, a, fr, _ = _pattern_columns(patterns)
        cols = ([a] if self.estimate_mass else []) + self._regressors(v)
        target = f if self.estimate_mass else fr
        vel_col = 1 if self.estimate_mass else 0  # index of ẏ among the regressors
        *cols, target = _parallel_decimate([*cols, target], q)
        X = np.column_stack(cols)
        if self.min_speed_m_per_s > 0:
            keep = np.abs(X[:, vel_col]) >= self.min_speed_m_per_s
            X, target = X[keep], target[keep]
        return X, target

    def _predict_design(self, design: Any) -> np.ndarray:
        theta = np.array([float(getattr(self, n)) for n in self.fitted_params()])
        return design @ theta

    def _solve(self, X: Any, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        from scipy.linalg import lstsq

        if np.linalg.matrix_rank(X) < X.shape[1]:
            raise InputError("patterns: column 'velocity': the regressors are singular (the "
                             "velocity must take both signs and vary)")
        theta, *_ = lstsq(X, y)
        resid = y - X @ theta
        sigma2 = float(resid @ resid) / (X.shape[0] - X.shape[1])
        cov = sigma2 * np.linalg.inv(X.T @ X)
        self._cov = cov
        return theta, np.sqrt(np.clip(np.diag(cov), 0.0, None)), resid

    def _after_fit(self) -> None:
        if self.asymmetric:  # the equivalent symmetric Coulomb level and offset
            self.coulomb_N = 0.5 * (self.coulomb_pos_N + self.coulomb_neg_N)
            self.offset_N = 0.5 * (self.coulomb_pos_N - self.coulomb_neg_N)
            cov = getattr(self, "_cov", None)
            if cov is not None:
                n = cov.shape[0]
                i, j = n - 2, n - 1
                self.std["coulomb_N"] = 0.5 * math.sqrt(max(0.0, cov[i, i] + cov[j, j]
                                                             + 2 * cov[i, j]))
                self.std["offset_N"] = 0.5 * math.sqrt(max(0.0, cov[i, i] + cov[j, j]
                                                            - 2 * cov[i, j]))
        else:
            self.coulomb_pos_N = self.coulomb_neg_N = self.coulomb_N

    def to_dict(self) -> dict[str, Any]:  # noqa: D102
        d = super().to_dict()
        d["family"] = self.family_name
        d["asymmetric"] = self.asymmetric
        d["coulomb_pos_N"], d["coulomb_neg_N"] = self.coulomb_pos_N, self.coulomb_neg_N
        return d

    def _curve(self, v: np.ndarray) -> np.ndarray:
        if self.asymmetric:
            coul = np.where(v > 0, self.coulomb_pos_N, 0.0) - np.where(v < 0,
                                                                       self.coulomb_neg_N, 0.0)
            return self.viscous_Ns_per_m * v + coul
        return self.viscous_Ns_per_m * v + self.coulomb_N * np.sign(v) + self.offset_N

    def _scalar(self, v: float) -> float:  # type: ignore[override]
        if self.asymmetric:
            c = self.coulomb_pos_N if v > 0.0 else (-self.coulomb_neg_N if v < 0.0 else 0.0)
            return self.viscous_Ns_per_m * v + c
        return self.viscous_Ns_per_m * v + self.coulomb_N * _sign(v) + self.offset_N


@dataclass
class AsymmetricCoulombBaseline(CoulombViscousBaseline):
    """Viscous friction with separate Coulomb levels per direction, by linear least squares:
    F̂ = Fv·ẏ + Fc+·[ẏ>0] − Fc−·[ẏ<0]. With ẏ ≠ 0 this spans the same space as
    Fc·sign(ẏ) + offset, so no extra offset is fitted; ``coulomb_N`` = (Fc+ + Fc−)/2 and
    ``offset_N`` = (Fc+ − Fc−)/2 are reported as the equivalent symmetric form. A
    velocity-only static model: it cannot represent stick.
    """

    asymmetric: bool = True

    family: ClassVar[str] = "asymmetric"
    description: ClassVar[str] = "Fv·ẏ + Fc+·[ẏ>0] − Fc−·[ẏ<0]; " + _VELOCITY_ONLY

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.asymmetric:
            raise ParameterError("asymmetric", "AsymmetricCoulombBaseline is asymmetric")

    @property
    def family_name(self) -> str:  # noqa: D102
        return "asymmetric"


# ------------------------------------------------------------------ nonlinear families
@dataclass
class _StribeckCurveBaseline(ParametricBaseline):
    """Shared fit of the Stribeck-curve families (Fc, Fs, vs, Fv, offset) by
    scipy.optimize.least_squares from a Coulomb–viscous start.
    """

    viscous_Ns_per_m: float = math.nan
    coulomb_N: float = math.nan
    static_N: float = math.nan
    stribeck_velocity_m_per_s: float = math.nan

    curve_params: ClassVar[tuple[str, ...]] = ("viscous_Ns_per_m", "coulomb_N", "static_N",
                                               "stribeck_velocity_m_per_s", "offset_N")

    def _positive(self) -> tuple[str, ...]:
        return ("stribeck_velocity_m_per_s",)

    def _sign_array(self, v: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def _curve_theta(self, v: np.ndarray, fv: float, fc: float, fs: float, vs: float,
                     off: float) -> np.ndarray:
        return (fc + (fs - fc) * np.exp(-(v / vs) ** 2)) * self._sign_array(v) + fv * v + off

    def _curve(self, v: np.ndarray) -> np.ndarray:
        return self._curve_theta(v, self.viscous_Ns_per_m, self.coulomb_N, self.static_N,
                                 self.stribeck_velocity_m_per_s, self.offset_N)

    def _design(self, patterns: Any, q: int) -> tuple[Any, np.ndarray]:
        f, v, a, fr, _ = _pattern_columns(patterns)
        target = f if self.estimate_mass else fr
        # nonlinear in ẏ: decimate the inputs, evaluate the model on them
        v, a, target = _parallel_decimate([v, a, target], q)
        if self.min_speed_m_per_s > 0:
            keep = np.abs(v) >= self.min_speed_m_per_s
            v, a, target = v[keep], a[keep], target[keep]
        return (v, a), target

    def _predict_design(self, design: Any) -> np.ndarray:
        v, a = design
        pred = self._curve(v)
        if self.estimate_mass:
            pred = pred + float(self.mass_kg) * a  # type: ignore[arg-type]
        return pred

    def _solve(self, design: Any, target: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        from scipy.optimize import least_squares

        v, a = design
        m = self.estimate_mass
        cv = CoulombViscousBaseline(estimate_mass=m, decimate=1)  # the linear start
        X, y = cv._design({"force": target, "velocity": v, "acceleration": a,
                           "friction": target}, 1)
        start, _, _ = cv._solve(X, y)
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
        dof = max(1, r.size - sol.x.size)
        sigma2 = float(r @ r) / dof
        try:
            cov = sigma2 * np.linalg.pinv(sol.jac.T @ sol.jac)
            std = np.sqrt(np.clip(np.diag(cov), 0.0, None))
            # the pseudo-inverse gives 0 variance to a direction the data do not see: such
            # parameters are undetermined (infinite σ), not exact
            std[_undetermined(np.asarray(sol.jac))] = math.inf
        except np.linalg.LinAlgError:  # pragma: no cover
            std = np.full(sol.x.size, np.nan)
        return sol.x, std, r


@dataclass
class StribeckBaseline(_StribeckCurveBaseline):
    """Stribeck + Coulomb + viscous friction with a smooth sign, by nonlinear least squares:
    F̂ = (Fc + (Fs − Fc)·exp(−(ẏ/vs)²))·tanh(ẏ/ε) + Fv·ẏ + offset. A velocity-only static
    model: it cannot represent stick.

    Parameters
    ----------
    smooth_velocity_m_per_s : float
        ε [m/s] of the smooth sign tanh(ẏ/ε) (fixed, default 1e-3 m/s).
    estimate_mass, decimate, min_speed_m_per_s
        See `ParametricBaseline`.

    Attributes (after `fit`)
    ------------------------
    viscous_Ns_per_m, coulomb_N, static_N, stribeck_velocity_m_per_s, offset_N
        Fv [N·s/m], Fc [N], Fs [N] (breakaway level), vs [m/s], offset [N].
    """

    smooth_velocity_m_per_s: float = 1e-3

    family: ClassVar[str] = "stribeck"
    description: ClassVar[str] = ("(Fc + (Fs − Fc)·exp(−(ẏ/vs)²))·tanh(ẏ/ε) + Fv·ẏ + offset; "
                                  + _VELOCITY_ONLY)
    _settings: ClassVar[tuple[str, ...]] = ("smooth_velocity_m_per_s",)

    def __post_init__(self) -> None:
        super().__post_init__()
        eps = self.smooth_velocity_m_per_s
        if not (isinstance(eps, int | float) and math.isfinite(eps) and eps > 0):
            raise ParameterError("smooth_velocity_m_per_s", f"must be > 0, got {eps}")

    def _sign_array(self, v: np.ndarray) -> np.ndarray:
        return np.tanh(v / self.smooth_velocity_m_per_s)

    def _scalar(self, v: float) -> float:  # type: ignore[override]
        g = self.coulomb_N + (self.static_N - self.coulomb_N) * math.exp(
            -(v / self.stribeck_velocity_m_per_s) ** 2)
        return g * math.tanh(v / self.smooth_velocity_m_per_s) + self.viscous_Ns_per_m * v \
            + self.offset_N


@dataclass
class LuGreStaticBaseline(_StribeckCurveBaseline):
    """The static (steady-state) part of the LuGre model, by nonlinear least squares:
    F̂ = gs(ẏ)·sign(ẏ) + σ2·ẏ + offset, gs(ẏ) = Fc + (Fs − Fc)·exp(−(ẏ/vs)²) — what LuGre
    friction settles to at constant velocity (its bristle state z = gs(ẏ)·sign(ẏ)/σ0). A
    velocity-only static model: it cannot represent stick, nor LuGre's presliding
    (bristle) dynamics.

    Attributes (after `fit`)
    ------------------------
    viscous_Ns_per_m, coulomb_N, static_N, stribeck_velocity_m_per_s, offset_N
        σ2 [N·s/m], Fc [N], Fs [N], vs [m/s], offset [N].
    """

    family: ClassVar[str] = "lugre-static"
    description: ClassVar[str] = ("steady-state LuGre: (Fc + (Fs − Fc)·exp(−(ẏ/vs)²))·sign(ẏ) "
                                  "+ σ2·ẏ + offset; " + _VELOCITY_ONLY)

    def _sign_array(self, v: np.ndarray) -> np.ndarray:
        return np.sign(v)

    def _scalar(self, v: float) -> float:  # type: ignore[override]
        g = self.coulomb_N + (self.static_N - self.coulomb_N) * math.exp(
            -(v / self.stribeck_velocity_m_per_s) ** 2)
        return g * _sign(v) + self.viscous_Ns_per_m * v + self.offset_N


#: Family name -> class.
BASELINE_FAMILIES: dict[str, type[ParametricBaseline]] = {
    "coulomb-viscous": CoulombViscousBaseline,
    "asymmetric": AsymmetricCoulombBaseline,
    "stribeck": StribeckBaseline,
    "lugre-static": LuGreStaticBaseline,
}


def baseline_from_dict(d: dict[str, Any], *, source: str = "baseline") -> ParametricBaseline:
    """Rebuild a fitted baseline from its `to_dict` form (dispatching on ``"family"``, or on
    ``"model"`` for files of version 0.1).
    """
    if not isinstance(d, dict):
        raise InputError(f"{source}: expected a JSON object at top level")
    family = d.get("family", d.get("model"))
    cls = BASELINE_FAMILIES.get(family) if isinstance(family, str) else None
    if cls is None:
        raise InputError(f"{source}: key 'family': unknown family {family!r} (known: "
                         f"{', '.join(BASELINE_FAMILIES)})")
    if cls is CoulombViscousBaseline and d.get("asymmetric") is True:
        cls = AsymmetricCoulombBaseline
    if "format_version" in d and d["format_version"] != _FILE_VERSION:
        raise InputError(f"{source}: key 'format_version': unsupported version "
                         f"{d['format_version']!r} (this frictionnet reads [{_FILE_VERSION}])")
    return cls.from_dict(d, source=source)
