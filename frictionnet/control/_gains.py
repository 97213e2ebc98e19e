"""Gains and guards of the cascade controller (SPEC §3)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

from ..errors import ParameterError
from ..params import CylinderParams, ValveParams, check_finite, check_positive
from ._law import LAW_PARAMS

__all__ = ["CascadeGains"]

#: Largest gain × period of the first-order loops (KP·ts, λ·ts): a first-order loop with
#: pole −k sampled every ts is unstable beyond k·ts = 2 (the paper runs 0.5 and 0.025).
MAX_RATE_TIMES_TS = 2.0
#: Largest KD [N·s/m]: at 1 m/s it asks for 1e9 N, the force of the largest presses.
MAX_KD_N_S_PER_M = 1e9


@dataclass(frozen=True)
class CascadeGains:
    """Gains, sample period and safety guards of the cascade controller (SPEC §3).

    Parameters
    ----------
    kp_per_s : float
        Pressure-loop gain KP [1/s] (paper: 500 s⁻¹); the pressure error obeys
        p̃̇Δ = −KP·p̃Δ (Eq. 11).
    kd_N_s_per_m : float
        Slotine–Li damping KD [N·s/m] (paper: 11000).
    lambda_per_s : float
        Sliding-surface bandwidth λ [1/s] (paper: 25 s⁻¹; 30 s⁻¹ in the second experiment).
    ts_s : float
        Control period ts [s] (paper: 1 ms; 0.5 ms in the second experiment); ṗΔd is the
        backward difference of pΔd over ts.
    lc_V : float
        Half-width of the linear blend of the dead-zone compensation around 0 V, Eq. 23 [V]
        (paper: 0.05 V).
    eps_p_Pa : float
        Floor of the valve pressure drop under the square root of g(u, pΔ) [Pa], so the
        inverse stays finite when pΔ approaches ±ps.
    y_clamp_fraction : float
        f(y) is evaluated at y clamped to this fraction of the singular position v/(2A)
        (0 < fraction < 1).
    y_fault_fraction : float
        A measured |y| above this fraction of v/(2A) is a bad measurement: 0 V, fault flag.
    p_fault_fraction : float
        A measured |pΔ| above this fraction of ps − p0 is a bad measurement (physically
        |pΔ| ≤ ps − p0; the margin leaves room for sensor noise).
    v_fault_m_per_s : float
        A measured |ẏ| above this speed [m/s] is a bad measurement.

    Finite but absurd gains are refused (`ParameterError`): KP·ts and λ·ts above
    `MAX_RATE_TIMES_TS`, KD above `MAX_KD_N_S_PER_M`.
    """

    kp_per_s: float = 500.0
    kd_N_s_per_m: float = 11000.0
    lambda_per_s: float = 25.0
    ts_s: float = 1e-3
    lc_V: float = 0.05
    eps_p_Pa: float = 1e4
    y_clamp_fraction: float = 0.9
    y_fault_fraction: float = 0.95
    p_fault_fraction: float = 1.2
    v_fault_m_per_s: float = 5.0

    def __post_init__(self) -> None:
        check_finite(self)
        check_positive(self, "kp_per_s", "kd_N_s_per_m", "lambda_per_s", "ts_s", "lc_V",
                       "eps_p_Pa", "y_clamp_fraction", "y_fault_fraction", "p_fault_fraction",
                       "v_fault_m_per_s")
        for name in ("y_clamp_fraction", "y_fault_fraction"):
            value = getattr(self, name)
            if not value < 1.0:
                raise ParameterError(f"CascadeGains.{name}",
                                     f"must be < 1 (a fraction of v/(2A)), got {value}")
        for name in ("kp_per_s", "lambda_per_s"):   # finite but absurd: refused up front
            value = getattr(self, name)
            if value * self.ts_s > MAX_RATE_TIMES_TS:
                raise ParameterError(
                    f"CascadeGains.{name}",
                    f"must be ≤ {MAX_RATE_TIMES_TS / self.ts_s:g} 1/s at ts = {self.ts_s:g} s "
                    f"(gain × ts ≤ {MAX_RATE_TIMES_TS:g}: a first-order loop sampled every ts "
                    f"is unstable beyond), got {value:g}")
        if self.kd_N_s_per_m > MAX_KD_N_S_PER_M:
            raise ParameterError("CascadeGains.kd_N_s_per_m",
                                 f"must be ≤ {MAX_KD_N_S_PER_M:g} N·s/m (at 1 m/s it would ask "
                                 f"for more than the largest presses' 1e9 N), got "
                                 f"{self.kd_N_s_per_m:g}")

    @classmethod
    def second_experiment(cls) -> CascadeGains:
        """The paper's second experiment: λ = 30 s⁻¹ at ts = 0.5 ms, other gains unchanged."""
        return cls(lambda_per_s=30.0, ts_s=0.5e-3)

    def with_(self, **changes: float) -> CascadeGains:
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def to_dict(self) -> dict[str, float]:
        """Field values, for metadata."""
        return asdict(self)


def _law_params(cylinder: CylinderParams, valve: ValveParams,
                gains: CascadeGains) -> tuple[float, ...]:
    """The ``params`` tuple of `cascade_law`, in ``LAW_PARAMS`` order (pure Python floats)."""
    y_sing = cylinder.singular_position_m
    values = {
        "mass_kg": cylinder.mass_kg,
        "area_m2": cylinder.area_m2,
        "volume_m3": cylinder.volume_m3,
        "bulk_modulus_Pa": cylinder.bulk_modulus_Pa,
        "supply_pressure_Pa": cylinder.supply_pressure_Pa,
        "valve_gain": cylinder.valve_gain,
        "kp_per_s": gains.kp_per_s,
        "kd_N_s_per_m": gains.kd_N_s_per_m,
        "lambda_per_s": gains.lambda_per_s,
        "ts_s": gains.ts_s,
        "y_clamp_m": gains.y_clamp_fraction * y_sing,
        "eps_p_Pa": gains.eps_p_Pa,
        "u_max_V": valve.u_max_V,
        "y_fault_m": gains.y_fault_fraction * y_sing,
        "p_fault_Pa": gains.p_fault_fraction
        * (cylinder.supply_pressure_Pa - cylinder.return_pressure_Pa),
        "v_fault_m_per_s": gains.v_fault_m_per_s,
    }
    return tuple(float(values[name]) for name in LAW_PARAMS)
