"""`ParametricBaseline`: what every least-squares friction baseline shares — settings,
``fit(X, y)`` (decimation, speed mask, standard deviations, doubts), the fitted values, and
the parametric estimator file (docs/SPEC.md §8.5). The families are in ``_baselines``.

NumPy only at import; the fits import scipy.
"""

from __future__ import annotations

import json
import logging
import math
import numbers
import os
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from .._io import atomic_path
from .._version import __version__
from ..errors import InputError, ParameterError
from ._base import EstimatorBase
from ._sklearn import RegressorMixin, input_columns, target

__all__ = ["ParametricBaseline", "ESTIMATOR_FORMAT", "auto_decimation"]

_log = logging.getLogger(__name__)

#: Value of the ``format`` key of a parametric estimator file.
ESTIMATOR_FORMAT = "frictionnet-estimator"
FILE_VERSION = 1
_MAX_ABS = 1e12
_MIN_SAMPLES_AFTER_DECIMATION = 100

VELOCITY_ONLY = ("velocity-only static model: F̂ depends on ẏ alone, so it cannot represent "
                 "stick (at rest the friction balances the applied force, which it does not "
                 "read)")


def parallel_decimate(cols: list[np.ndarray], q: int) -> list[np.ndarray]:
    """Every column through scipy.signal.decimate (Chebyshev, zero phase), one sample in q."""
    if q <= 1:
        return cols
    from scipy.signal import decimate

    if cols[0].size <= 27 * q:
        raise InputError(f"patterns: {cols[0].size} rows, too few to decimate by {q}")
    return [decimate(c, q, ftype="iir", zero_phase=True) for c in cols]


def auto_decimation(metadata: Any, n_rows: int) -> int:
    """The ``decimate="auto"`` factor: floor(fs / fc) from the patterns' metadata (sample
    period and the differentiation filter's ``params.cutoff_hz``), lowered so that at least
    100 samples remain; 1 without a recorded cut-off.

    Parameters
    ----------
    metadata : dict
        The patterns' metadata (``sample_period_s`` [s], ``params.cutoff_hz`` [Hz]).
    n_rows : int
        Rows before decimation.
    """
    meta = metadata if isinstance(metadata, dict) else {}
    params = meta.get("params")
    cutoff = params.get("cutoff_hz") if isinstance(params, dict) else None
    dt = meta.get("sample_period_s")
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


def _rel(y: np.ndarray, resid: np.ndarray) -> float:
    norm = float(np.linalg.norm(y))
    return float(np.linalg.norm(resid) / norm) if norm > 0 else math.nan


def undetermined(jac: np.ndarray, rel_tol: float = 1e-8) -> np.ndarray:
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


def _domain(X: Any, meta: Any, v: np.ndarray, mass: float | None) -> dict[str, Any]:
    """The training domain of a fit (`frictionnet.estimators.training_domain`)."""
    from ._domain import domain_of

    src = getattr(X, "frame", X)
    dom = domain_of(src if not isinstance(src, np.ndarray) else {}, meta)
    if "velocity" not in dom["ranges"] and v.size:
        dom["ranges"]["velocity"] = [float(v.min()), float(v.max())]
    dom["mass_kg"] = mass
    return dom


def flag(parameter: str, value: float, kind: str, text: str) -> dict[str, Any]:
    """One entry of ``plausibility_``."""
    return {"parameter": parameter, "value": float(value), "kind": kind, "text": text}


class ParametricBaseline(EstimatorBase, RegressorMixin):
    """Base class of the parametric friction baselines: a static friction curve F̂(ẏ) [N]
    of the velocity ẏ [m/s] fitted by least squares.

    Parameters
    ----------
    estimate_mass : bool
        Fit the inverse model τ = M·ÿ + F̂(ẏ) to the applied force τ (M estimated; X then
        holds velocity and acceleration, y the force) instead of F̂(ẏ) to the friction
        target (X the velocity, y the friction FAc).
    decimate : int or "auto"
        IDIM-LS parallel decimation of regressors and target before the fit; ``"auto"``
        (default) takes floor(fs / fc) from the patterns' metadata when X is a `Patterns`
        (`auto_decimation`), 1 otherwise; 1 = none.
    min_speed_m_per_s : float
        Leave out samples with |ẏ| below this speed [m/s] (sticking and presliding, where
        friction is not a function of velocity); 0 keeps all.

    Attributes
    ----------
    params_ : dict
        Fitted parameters by name with their unit (``viscous_Ns_per_m``, ``coulomb_N``, …;
        ``mass_kg`` with ``estimate_mass``).
    std_ : dict
        Standard deviation of each fitted parameter (σ²·(XᵀX)⁻¹ or σ²·(JᵀJ)⁻¹; inf for one
        the data do not determine).
    mass_kg_ : float or None
        M [kg]: estimated, or the patterns' recorded mass (None if unknown).
    relative_error_ : float
        ‖y − ŷ‖/‖y‖ on the fitted (decimated, speed-masked) data, a fraction
        (`error_name` says what y is).
    n_samples_, decimate_used_ : int
        Samples in the fit, decimation factor applied.
    plausibility_ : list of dict
        What is wrong with the fitted parameters: ``{"parameter", "value", "kind", "text"}``
        with ``kind`` ``"undetermined"`` (the data cannot determine it: infinite standard
        deviation, one larger than its value, or too few samples where it acts) or
        ``"non-physical"`` (a negative viscous coefficient or Coulomb level, a static level
        below the Coulomb level, a breakaway speed below the velocity resolution).
    warnings_ : list of str
        The texts of ``plausibility_``, one per problem.
    training_domain_ : dict
        What it was fitted on (`frictionnet.estimators.training_domain`): mass, how the force
        was measured, the range of every signal of the fit data.
    """

    family: ClassVar[str] = ""
    description: ClassVar[str] = ""
    kind: ClassVar[str] = "parametric"
    inputs: ClassVar[tuple[str, ...]] = ("velocity",)
    #: Parameters of the friction curve F̂(ẏ) in the order the curve reads them.
    curve_params: ClassVar[tuple[str, ...]] = ()
    _params: ClassVar[tuple[str, ...]] = ("estimate_mass", "decimate", "min_speed_m_per_s")
    _fitted_marker: ClassVar[str] = "params_"

    def __init__(self, *, estimate_mass: bool = False, decimate: int | str = "auto",
                 min_speed_m_per_s: float = 0.0) -> None:
        if not isinstance(estimate_mass, bool):
            raise ParameterError("estimate_mass", f"expected True or False, got "
                                                  f"{estimate_mass!r}")
        if not (isinstance(min_speed_m_per_s, int | float) and not isinstance(
                min_speed_m_per_s, bool) and math.isfinite(min_speed_m_per_s)
                and min_speed_m_per_s >= 0):
            raise ParameterError("min_speed_m_per_s", f"must be ≥ 0, got {min_speed_m_per_s}")
        self.estimate_mass = estimate_mass
        self.decimate = _check_decimate(decimate)
        self.min_speed_m_per_s = min_speed_m_per_s

    # ---------------------------------------------------------------- description
    @property
    def fit_inputs(self) -> tuple[str, ...]:
        """The columns ``X`` holds for `fit`, `predict` and `score`: velocity [m/s], and the
        acceleration [m/s²] with ``estimate_mass``.
        """
        return ("velocity", "acceleration") if self.estimate_mass else ("velocity",)

    @property
    def target(self) -> str:
        """What ``y`` is: ``"force"`` (τ, with ``estimate_mass``) or ``"friction"`` (FAc)."""
        return "force" if self.estimate_mass else "friction"

    @property
    def error_name(self) -> str:
        """What `relative_error_` measures, e.g. ``"‖τ − τ̂‖/‖τ‖ (force τ)"``."""
        if self.estimate_mass:
            return "‖τ − τ̂‖/‖τ‖ (force τ = M·ÿ + F)"
        return "‖F − F̂‖/‖F‖ (friction target FAc)"

    def fitted_params(self) -> tuple[str, ...]:
        """Names of the parameters `fit` estimates (mass first with ``estimate_mass``)."""
        return (("mass_kg",) if self.estimate_mass else ()) + self._fit_names()

    def _fit_names(self) -> tuple[str, ...]:
        return self.curve_params

    def _all_params(self) -> tuple[str, ...]:
        """Every curve parameter reported (the fitted ones and derived ones)."""
        return self.curve_params

    def _positive(self) -> tuple[str, ...]:
        return ()

    # ---------------------------------------------------------------- the model
    def _curve(self, v: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def _columns(self, cols: list[np.ndarray]) -> np.ndarray:
        self._check_is_fitted()
        return self._curve(cols[0])

    def _scalar(self, *x: float) -> float:
        self._check_is_fitted()
        return self._scalar_curve(x[0])

    def _scalar_curve(self, v: float) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    def _set_values(self, values: dict[str, float]) -> None:
        """Install fitted values (from `fit` or a file) and the curve's fast copies."""
        self.params_ = {k: float(v) for k, v in values.items()}
        self._theta = tuple(self.params_[k] for k in self.curve_params)

    # ---------------------------------------------------------------- fitting
    def _design(self, v: np.ndarray, a: np.ndarray, y: np.ndarray, q: int
                ) -> tuple[Any, np.ndarray]:  # pragma: no cover - abstract
        """(model inputs, target) after decimation and the speed mask."""
        raise NotImplementedError

    def _solve(self, design: Any, y: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover
        """(θ in `fitted_params` order, its standard deviations, the residual)."""
        raise NotImplementedError

    def _derived(self, values: dict[str, float], std: dict[str, float]) -> None:
        """Derived parameters after `fit` (none by default)."""

    def fit(self, X: Any, y: Any) -> ParametricBaseline:
        """Fit by least squares; returns self (nothing is written).

        Parameters
        ----------
        X : array (n, k), DataFrame, mapping or Patterns
            `fit_inputs`: velocity [m/s] (and acceleration [m/s²] with ``estimate_mass``),
            as columns of a table or of an (n, k) array in that order. With a `Patterns`
            the metadata gives ``decimate="auto"`` its factor and the recorded mass.
        y : array (n,)
            The target [N]: the friction FAc, or the applied force τ with ``estimate_mass``.
        """
        cols = input_columns(X, self.fit_inputs, who=type(self).__name__)
        v = cols[0]
        a = cols[1] if self.estimate_mass else np.zeros_like(v)
        yy = target(y, v.size, who=type(self).__name__)
        for name, col in (("velocity", v), ("acceleration", a), ("y", yy)):
            if not np.all(np.isfinite(col)):
                raise InputError(f"patterns: column {name!r}: not finite at row "
                                 f"{int(np.flatnonzero(~np.isfinite(col))[0])}")
        meta = getattr(X, "metadata", None) or {}
        q = auto_decimation(meta, v.size) if self.decimate == "auto" else int(self.decimate)
        design, yd = self._design(v, a, yy, q)
        names = self.fitted_params()
        if yd.size <= 2 * len(names):
            raise InputError(f"patterns: {yd.size} rows, too few to fit {len(names)} "
                             "parameters")
        self._sensitivity = None
        theta, std, resid = self._solve(design, yd)
        self._target_rms = float(np.sqrt(np.mean(yd ** 2)))
        values = {n: float(t) for n, t in zip(names, theta, strict=True)}
        stds = {n: float(s) for n, s in zip(names, std, strict=True)}
        self._derived(values, stds)
        mass = meta.get("mass_kg") if isinstance(meta, dict) else None
        self.mass_kg_ = values["mass_kg"] if self.estimate_mass else (
            float(mass) if isinstance(mass, int | float) and not isinstance(mass, bool)
            else None)
        self.std_ = stds
        self.relative_error_ = _rel(yd, resid)
        self.n_samples_ = int(yd.size)
        self.decimate_used_ = q
        self._set_values(values)
        res = meta.get("velocity_resolution_m_per_s") if isinstance(meta, dict) else None
        self.velocity_resolution_m_per_s_ = max(
            self._model_resolution(),
            float(res) if isinstance(res, int | float) and not isinstance(res, bool)
            and math.isfinite(res) and res > 0 else 0.0)
        self.training_domain_ = _domain(X, meta, v, self.mass_kg_)
        self.plausibility_ = self._doubts() + self._checks(self._velocity_of(design))
        self.warnings_ = [p["text"] for p in self.plausibility_]
        for w in self.warnings_:
            _log.warning("%s fit: %s", self.family, w)
        return self

    def _doubts(self) -> list[dict[str, Any]]:
        """Parameters whose standard deviation says the data do not determine them: infinite,
        or larger than the value while it moves the model by more than 0.1 % of the target's
        RMS (σ times the RMS of the model's derivative in that parameter): an offset of
        0.0003 ± 0.01 N on a 300 N axis is determined — as zero.
        """
        out = []
        sens = getattr(self, "_sensitivity", None)
        for k, name in enumerate(self.fitted_params()):
            val, s = self.params_[name], self.std_.get(name, math.nan)
            effect = s * float(sens[k]) if sens is not None and k < len(sens) else math.inf
            if s == math.inf:
                out.append(flag(name, val, "undetermined",
                                f"parameter {name} = {val:.4g} is not determined by these data "
                                "(the fit is insensitive to it: infinite standard deviation); "
                                "its value is the starting guess or a bound"))
            elif math.isfinite(s) and s > abs(val) \
                    and not effect <= 1e-3 * getattr(self, "_target_rms", 0.0):
                out.append(flag(name, val, "undetermined",
                                f"parameter {name} = {val:.4g} has a standard deviation "
                                f"{s:.3g} larger than its value (not identifiable from these "
                                "data)"))
        return out

    def _velocity_of(self, design: Any) -> np.ndarray:
        """The velocities [m/s] of the fit rows (after decimation and the speed mask)."""
        if isinstance(design, tuple):
            return np.asarray(design[0], float)
        return np.asarray(design, float)[:, 1 if self.estimate_mass else 0]

    def _model_resolution(self) -> float:
        """The smallest speed [m/s] the model's curve resolves (0: no limit of its own)."""
        return 0.0

    def _significantly_below(self, name: str, bound: float, std_bound: float = 0.0) -> bool:
        """True if parameter ``name`` lies below ``bound`` by more than 2 standard deviations
        (of the difference) and by more than 1 % of its magnitude.
        """
        val = self.params_[name]
        s = math.hypot(self.std_.get(name, 0.0) or 0.0, std_bound)
        margin = max(2.0 * s if math.isfinite(s) else 0.0, 0.01 * max(abs(val), abs(bound)))
        return val < bound - margin

    def _checks(self, v: np.ndarray) -> list[dict[str, Any]]:
        """Non-physical parameter sets and parameters the fit rows ``v`` [m/s] cannot
        determine (the families add their own).
        """
        out = []
        if "viscous_Ns_per_m" in self.params_ and self._significantly_below(
                "viscous_Ns_per_m", 0.0):
            fv = self.params_["viscous_Ns_per_m"]
            out.append(flag("viscous_Ns_per_m", fv, "non-physical",
                            f"non-physical fit: negative viscous coefficient Fv = {fv:.4g} "
                            "N·s/m (friction that falls with speed everywhere)"))
        for name in self._coulomb_levels():
            if self._significantly_below(name, 0.0):
                fc = self.params_[name]
                out.append(flag(name, fc, "non-physical",
                                f"non-physical fit: negative Coulomb level {name} = {fc:.4g} N "
                                "(friction that drives the motion)"))
        return out

    def _coulomb_levels(self) -> tuple[str, ...]:
        return ("coulomb_N",) if "coulomb_N" in self.curve_params else ()

    def predict(self, X: Any) -> np.ndarray:
        """The model's target for every row of ``X`` (no decimation): the friction F̂(ẏ)
        [N], or with ``estimate_mass`` the force τ̂ = M·ÿ + F̂(ẏ) [N].
        """
        self._check_is_fitted()
        cols = input_columns(X, self.fit_inputs, who=type(self).__name__)
        pred = self._curve(cols[0])
        if self.estimate_mass:
            pred = pred + float(self.mass_kg_) * cols[1]  # type: ignore[arg-type]
        return pred

    # ---------------------------------------------------------------- files
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready settings, parameters, standard deviations and fit quality (the
        parametric estimator file, docs/SPEC.md §8.5).
        """
        self._check_is_fitted()
        d: dict[str, Any] = {
            "format": ESTIMATOR_FORMAT, "format_version": FILE_VERSION,
            "family": self.family, "inputs": list(self.inputs),
            "description": self.description, **self.get_params(), "mass_kg": self.mass_kg_}
        d.update({k: self.params_[k] for k in self._all_params()})
        d.update({"relative_error": self.relative_error_,
                  "relative_error_percent": 100.0 * self.relative_error_,
                  "error_name": self.error_name, "target": self.target,
                  "n_samples": self.n_samples_, "decimate_used": self.decimate_used_,
                  "warnings": list(self.warnings_),
                  "plausibility": [dict(p) for p in getattr(self, "plausibility_", [])],
                  "velocity_resolution_m_per_s": getattr(
                      self, "velocity_resolution_m_per_s_", None),
                  "training_domain": getattr(self, "training_domain_", None),
                  "software_version": __version__})
        d.update({f"{k}_std": v for k, v in self.std_.items()})
        return d

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the fitted model as a parametric estimator file (``.json``), atomically."""
        self._check_is_fitted()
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

        if not isinstance(d.get("estimate_mass", False), bool):
            raise InputError(f"{source}: key 'estimate_mass': expected true or false")
        kwargs: dict[str, Any] = {"estimate_mass": d.get("estimate_mass", False)}
        try:
            kwargs["decimate"] = _check_decimate(d.get("decimate", "auto"))
        except ParameterError as exc:
            raise InputError(f"{source}: key 'decimate': {exc}") from None
        kwargs["min_speed_m_per_s"] = number("min_speed_m_per_s", optional=True) or 0.0
        if kwargs["min_speed_m_per_s"] < 0:
            raise InputError(f"{source}: key 'min_speed_m_per_s': must be ≥ 0")
        for key in cls._params:
            if key not in kwargs and key in d:
                kwargs[key] = number(key, positive=True)
        try:
            obj = cls(**kwargs)
        except ParameterError as exc:
            raise InputError(f"{source}: {exc}") from None
        values = {}
        for key in obj._all_params():
            if key not in d:
                raise InputError(f"{source}: missing key '{key}'")
            values[key] = number(key, positive=key in obj._positive())
        obj.mass_kg_ = number("mass_kg", positive=True, optional=True)
        if obj.estimate_mass:
            if obj.mass_kg_ is None:
                raise InputError(f"{source}: key 'mass_kg': needed with estimate_mass")
            values["mass_kg"] = obj.mass_kg_
        obj.std_ = {k[:-4]: float(v) for k, v in d.items() if k.endswith("_std")
                    and isinstance(v, int | float) and not isinstance(v, bool)}
        rel = d.get("relative_error")
        obj.relative_error_ = float(rel) if isinstance(rel, int | float) \
            and not isinstance(rel, bool) else math.nan
        n = d.get("n_samples", 0)
        obj.n_samples_ = int(n) if isinstance(n, int) and not isinstance(n, bool) else 0
        q = d.get("decimate_used", 0)
        obj.decimate_used_ = int(q) if isinstance(q, int) and not isinstance(q, bool) else 0
        w = d.get("warnings", [])
        obj.warnings_ = [str(x) for x in w] if isinstance(w, list) else []
        pl = d.get("plausibility", [])
        obj.plausibility_ = [
            flag(str(x["parameter"]), float(x["value"]), str(x["kind"]), str(x["text"]))
            for x in (pl if isinstance(pl, list) else [])
            if isinstance(x, dict) and {"parameter", "value", "kind", "text"} <= set(x)
            and isinstance(x["value"], int | float) and not isinstance(x["value"], bool)]
        from ._domain import _clean

        obj.training_domain_ = _clean(d.get("training_domain"))
        res = d.get("velocity_resolution_m_per_s")
        obj.velocity_resolution_m_per_s_ = float(res) if isinstance(res, int | float) \
            and not isinstance(res, bool) and math.isfinite(res) else 0.0
        obj._set_values(values)
        return obj

    def metadata(self) -> dict[str, Any]:
        """Description for log metadata."""
        self._check_is_fitted()
        return {"kind": self.kind, "family": self.family,
                **{k: self.params_[k] for k in self._all_params()}}

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        fitted = "" if not hasattr(self, "params_") else ", fitted"
        return f"{type(self).__name__}({args}){fitted}"
