"""Friction models of the simulated rig (SPEC §2): LuGre with a Stribeck curve, and a static
Stribeck + viscous model with a stick rule, each a frozen dataclass pointing at its
numba-compiled right-hand side; `FrictionModel` is the interface a user-written model follows.
"""

from __future__ import annotations

import math
import threading
from dataclasses import asdict, dataclass
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np

from ..errors import ParameterError
from ..params import check_finite, check_positive

__all__ = [
    "FrictionModel",
    "LuGreFriction",
    "StribeckFriction",
    *("FRICTION_RHS_TYPE",),      # built on first use (module __getattr__)
]


def __getattr__(name: str) -> Any:
    """`FRICTION_RHS_TYPE`, built on first use (importing this module does not import numba).

    FRICTION_RHS_TYPE: the numba type of a friction right-hand side,
    (v, z, f_applied, params) -> (friction, dz/dt).
    """
    if name != "FRICTION_RHS_TYPE":
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    from numba import types

    value = types.FunctionType(
        types.UniTuple(types.float64, 2)(
            types.float64, types.float64, types.float64, types.Array(types.float64, 1, "C")
        )
    )
    globals()[name] = value
    return value


@runtime_checkable
class FrictionModel(Protocol):
    """What the rig needs from a friction model: a numba-compiled right-hand side.

    ::

        rhs(v, z, f_applied, params) -> (friction_N, dz_dt)

    with ``v`` the piston velocity [m/s], ``z`` the model's internal state (the LuGre
    bristle deflection [m]; unused and left at 0 by static models), ``f_applied`` the force
    on the piston other than friction, A·(pa − pb) − FL [N], and ``params`` the float64
    array of ``params_array()``. It returns the friction force FA [N] (opposing motion,
    entering ``M·ÿ = f_applied − FA``) and dz/dt.

    Notes
    -----
    To plug in a model of one's own, write the right-hand side as a pure function of floats
    and ``params[i]`` reads, compile it with ``numba.njit(cache=True)``, and wrap it in any
    object with the attributes below (a frozen dataclass is the natural choice)::

        @numba.njit(cache=True)
        def coulomb_rhs(v, z, f_applied, p):
            return p[0] * math.tanh(v / p[1]), 0.0

        @dataclass(frozen=True)
        class SmoothCoulomb:
            coulomb_N: float = 200.0
            eps_m_per_s: float = 1e-3
            name = "smooth-coulomb"            # for the log metadata
            rhs = staticmethod(coulomb_rhs)    # the compiled function itself
            def params_array(self):
                return np.array([self.coulomb_N, self.eps_m_per_s])
            def to_dict(self):
                return {"model": self.name, **dataclasses.asdict(self)}

    The closed-loop kernel receives ``rhs`` as a first-class function of numba type
    `FRICTION_RHS_TYPE`, so the function must compile for the signature
    ``(float64, float64, float64, float64[::1]) -> (float64, float64)``.
    ``steady_state(v)`` (sliding friction at constant velocity) is optional and only used
    by tests and plots.
    """

    name: str

    @property
    def rhs(self) -> Any:
        """The numba-compiled right-hand side (v, z, f_applied, params) -> (FA [N], ż)."""
        ...

    def params_array(self) -> np.ndarray:
        """The ``params`` argument of `rhs` (float64, C-contiguous)."""
        ...

    def to_dict(self) -> dict[str, Any]:
        """``{"model": name, <parameters>}`` for the log metadata."""
        ...


#: exp(−x) is exactly 0.0 in float64 for x above this (the smallest subnormal is exp(−744.4)).
_EXP_ZERO_ABOVE = 746.0
#: tanh(x) is exactly ±1.0 in float64 (and in the C library's tanh) for |x| above this.
_TANH_ONE_ABOVE = 22.0


def negligible_above(fc: float, fs: float) -> float:
    """The (v/vs)² above which the Stribeck curve Fc + (Fs − Fc)·exp(−(v/vs)²) is Fc to the
    last bit: |Fs − Fc|·exp(−r²) stays below a twentieth of Fc's unit in the last place, so
    Fc + it rounds to Fc and exp need not be evaluated (at most `_EXP_ZERO_ABOVE`).
    """
    d = abs(float(fs) - float(fc))
    if d == 0.0:
        return 0.0
    return min(_EXP_ZERO_ABOVE, math.log(8.0 * d / math.ulp(float(fc))) + 1.0)


def _stribeck(fc, fs, rr, rr_max):
    """Stribeck curve gs = Fc + (Fs − Fc)·exp(−rr) with rr = (v/vs)²; exp skipped above
    ``rr_max`` (`negligible_above`), which leaves the result bit for bit the same.
    """
    if rr > rr_max:
        return fc + (fs - fc) * 0.0
    return fc + (fs - fc) * math.exp(-rr)


def _lugre_rhs(v, z, f_applied, p):
    """LuGre with Stribeck curve: FA = σ0·z + σ1·ż + σ2·v, ż = v − σ0·|v|·z/gs(v)."""
    fc, fs, vs, s0, s1, s2 = p[0], p[1], p[2], p[3], p[4], p[5]
    r = v / vs
    gs = _stribeck(fc, fs, r * r, p[6])
    dz = v - s0 * abs(v) * z / gs
    return s0 * z + s1 * dz + s2 * v, dz


def _lugre_params(p):
    """`LuGreFriction.params_array` ``p`` as a tuple (what the plant's loop passes `_lugre_rhs`)."""
    return p[0], p[1], p[2], p[3], p[4], p[5], p[6]


def _stribeck_rhs(v, z, f_applied, p):
    """Static Stribeck + viscous friction with a smooth sign and a stick rule."""
    fc, fs, vs, s2, eps, v_stick, d_stick = p[0], p[1], p[2], p[3], p[4], p[5], p[6]
    if abs(v) < v_stick:
        if abs(f_applied) <= fs:
            # stuck: friction balances the applied force, plus a damping that brings v to 0
            return f_applied + d_stick * v, 0.0
        # breaking away (Karnopp): the full static friction opposes the applied force
        return math.copysign(fs, f_applied) + s2 * v, 0.0
    r = v / vs
    gs = _stribeck(fc, fs, r * r, p[7])
    x = v / eps
    sign = math.copysign(1.0, x) if abs(x) > _TANH_ONE_ABOVE else math.tanh(x)
    return gs * sign + s2 * v, 0.0


def _stribeck_params(p):
    """`StribeckFriction.params_array` ``p`` as a tuple (for `_stribeck_rhs`)."""
    return p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7]


_JIT: dict[str, Any] = {}
_JIT_LOCK = threading.Lock()


def _compiled(name: str) -> Any:
    """The numba-compiled right-hand side ``name`` (``cache=True``), compiled on first use;
    `_stribeck` is compiled first (inlined into both) and replaces its Python version here.
    """
    f = _JIT.get(name)
    if f is None:
        with _JIT_LOCK:
            if not _JIT:
                import numba

                g = globals()
                g["_stribeck"] = numba.njit(cache=True)(_stribeck)
                _JIT.update({n: numba.njit(cache=True)(g[n])
                             for n in ("_lugre_rhs", "_stribeck_rhs")})
            f = _JIT[name]
    return f


def _stribeck_curve(v: np.ndarray, fc: float, fs: float, vs: float) -> np.ndarray:
    return fc + (fs - fc) * np.exp(-((v / vs) ** 2))


def _check_stribeck(obj: Any) -> None:
    check_finite(obj)
    check_positive(obj, "coulomb_N", "stribeck_velocity_m_per_s")
    if not obj.static_N >= obj.coulomb_N:
        raise ParameterError(f"{type(obj).__name__}.static_N",
                             f"must be ≥ coulomb_N ({obj.coulomb_N}), got {obj.static_N}")


@dataclass(frozen=True)
class LuGreFriction:
    """LuGre friction with a Stribeck curve (SPEC §2), the rig's default.

    ``gs(v) = Fc + (Fs − Fc)·exp(−(v/vs)²)``, ``ż = v − σ0·|v|·z/gs(v)``,
    ``FA = σ0·z + σ1·ż + σ2·v``. Below the breakaway force the bristles deflect elastically
    (presliding, about F/σ0); at constant velocity the friction settles to
    ``gs(v)·sign(v) + σ2·v``.

    Parameters
    ----------
    coulomb_N : float
        Coulomb friction Fc [N] (> 0).
    static_N : float
        Static (breakaway) friction Fs [N] (≥ Fc).
    stribeck_velocity_m_per_s : float
        Stribeck velocity vs [m/s].
    sigma0_N_per_m : float
        Bristle stiffness σ0 [N/m].
    sigma1_N_s_per_m : float
        Bristle damping σ1 [N·s/m].
    sigma2_N_s_per_m : float
        Viscous coefficient σ2 [N·s/m].
    """

    coulomb_N: float = 250.0
    static_N: float = 350.0
    stribeck_velocity_m_per_s: float = 0.01
    sigma0_N_per_m: float = 1e6
    sigma1_N_s_per_m: float = 4.5e3
    sigma2_N_s_per_m: float = 1000.0

    name: ClassVar[str] = "lugre"

    def __post_init__(self) -> None:
        _check_stribeck(self)
        check_positive(self, "sigma0_N_per_m")
        for f in ("sigma1_N_s_per_m", "sigma2_N_s_per_m"):
            if getattr(self, f) < 0:
                raise ParameterError(f"LuGreFriction.{f}", "must be ≥ 0")

    @property
    def rhs(self) -> Any:
        """The compiled right-hand side (`FrictionModel`)."""
        return _compiled("_lugre_rhs")

    def params_array(self) -> np.ndarray:
        """(Fc, Fs, vs, σ0, σ1, σ2) and the Stribeck curve's `negligible_above` as float64."""
        return np.array([self.coulomb_N, self.static_N, self.stribeck_velocity_m_per_s,
                         self.sigma0_N_per_m, self.sigma1_N_s_per_m, self.sigma2_N_s_per_m,
                         negligible_above(self.coulomb_N, self.static_N)], dtype=np.float64)

    def steady_state(self, velocity_m_per_s: np.ndarray | float) -> np.ndarray:
        """Friction [N] in steady sliding at constant velocity [m/s]: gs(v)·sign(v) + σ2·v."""
        v = np.asarray(velocity_m_per_s, dtype=float)
        gs = _stribeck_curve(v, self.coulomb_N, self.static_N, self.stribeck_velocity_m_per_s)
        return gs * np.sign(v) + self.sigma2_N_s_per_m * v

    def to_dict(self) -> dict[str, Any]:
        """``{"model": "lugre", <fields>}`` for metadata."""
        return {"model": self.name, **asdict(self)}


@dataclass(frozen=True)
class StribeckFriction:
    """Static Stribeck + viscous friction with a smooth sign and a stick rule (SPEC §2).

    Sliding: ``FA = gs(v)·tanh(v/ε) + σ2·v`` with the Stribeck curve gs of `LuGreFriction`.
    Stick rule (Karnopp-like): while ``|v| < v_stick`` and the applied force
    ``|A·pΔ − FL| ≤ Fs``, friction balances the applied force and adds a stick damping,
    ``FA = f_applied + d_stick·v``, so that ``M·v̇ = −d_stick·v``: the velocity decays to 0
    with time constant M/d_stick (1 ms for the defaults) and the piston stays put. A larger
    applied force breaks it loose: inside the band the friction is then Fs·sign(applied
    force) + σ2·v (Karnopp's breakaway), not the smooth-sign curve, which would vanish at
    v ≈ 0. With the rig's 0.1 ms RK4 sub-step keep
    ``d_stick·dt/M`` and ``Fs·dt/(ε·M)`` well below 2.8 (explicit stability limit).

    Parameters
    ----------
    coulomb_N : float
        Coulomb friction Fc [N] (> 0).
    static_N : float
        Static (breakaway) friction Fs [N] (≥ Fc).
    stribeck_velocity_m_per_s : float
        Stribeck velocity vs [m/s].
    viscous_N_s_per_m : float
        Viscous coefficient σ2 [N·s/m].
    smooth_sign_m_per_s : float
        ε of the smooth sign tanh(v/ε) [m/s].
    stick_velocity_m_per_s : float
        Velocity band of the stick rule [m/s].
    stick_damping_N_s_per_m : float
        Damping that brings a stuck piston to rest [N·s/m].
    """

    coulomb_N: float = 250.0
    static_N: float = 350.0
    stribeck_velocity_m_per_s: float = 0.01
    viscous_N_s_per_m: float = 1000.0
    smooth_sign_m_per_s: float = 1e-3
    stick_velocity_m_per_s: float = 1e-3
    stick_damping_N_s_per_m: float = 2e4

    name: ClassVar[str] = "stribeck"

    def __post_init__(self) -> None:
        _check_stribeck(self)
        check_positive(self, "smooth_sign_m_per_s", "stick_velocity_m_per_s",
                       "stick_damping_N_s_per_m")
        if self.viscous_N_s_per_m < 0:
            raise ParameterError("StribeckFriction.viscous_N_s_per_m", "must be ≥ 0")

    @property
    def rhs(self) -> Any:
        """The compiled right-hand side (`FrictionModel`)."""
        return _compiled("_stribeck_rhs")

    def params_array(self) -> np.ndarray:
        """(Fc, Fs, vs, σ2, ε, v_stick, d_stick) and the Stribeck curve's `negligible_above`
        as float64.
        """
        return np.array([self.coulomb_N, self.static_N, self.stribeck_velocity_m_per_s,
                         self.viscous_N_s_per_m, self.smooth_sign_m_per_s,
                         self.stick_velocity_m_per_s, self.stick_damping_N_s_per_m,
                         negligible_above(self.coulomb_N, self.static_N)], dtype=np.float64)

    def steady_state(self, velocity_m_per_s: np.ndarray | float) -> np.ndarray:
        """Sliding friction [N] at constant velocity [m/s]: gs(v)·tanh(v/ε) + σ2·v."""
        v = np.asarray(velocity_m_per_s, dtype=float)
        gs = _stribeck_curve(v, self.coulomb_N, self.static_N, self.stribeck_velocity_m_per_s)
        return gs * np.tanh(v / self.smooth_sign_m_per_s) + self.viscous_N_s_per_m * v

    def to_dict(self) -> dict[str, Any]:
        """``{"model": "stribeck", <fields>}`` for metadata."""
        return {"model": self.name, **asdict(self)}
