"""Lyapunov stability analysis of the cascade controller (SPEC §3, Eq. 14–22)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..params import CylinderParams
from ._gains import CascadeGains

__all__ = ["StabilityReport", "stability_report", "RADIUS_UNIT"]

#: The unit of the residual-set radius: the Euclidean norm of ρ = [ỹ, ỹ̇, p̃Δ] taken with
#: every component in its SI unit.
RADIUS_UNIT = "‖[ỹ m, ỹ̇ m/s, p̃Δ Pa]‖ (each component in SI)"


@dataclass(frozen=True)
class StabilityReport:
    """Result of `stability_report`.

    Attributes
    ----------
    kp_per_s, kd_N_s_per_m, lambda_per_s : float
        Gains analysed.
    area_m2 : float
        Piston area A [m²].
    friction_error_bound_N : float
        Bound max|F̃A| of the friction-estimate error [N].
    condition_holds : bool
        Eq. 20: KD·KP > 0.5·A² (equivalent to N2 positive definite).
    condition_lhs, condition_rhs : float
        KD·KP and 0.5·A² (in the paper's mixed units).
    n2 : tuple of tuple of float
        The 3×3 matrix N2 of Eq. 19 (state ρ = [ỹ, ỹ̇, p̃Δ]).
    eigenvalues : tuple of float
        Eigenvalues of N2, ascending.
    lambda_min : float
        Smallest eigenvalue λmin(N2).
    disturbance_bound : float
        F̄ = √(1 + λ²)·max|F̃A|, bound of ‖[−λF̃A, −F̃A, 0]‖.
    residual_radius : float
        F̄ / λmin(N2): V̇ < 0 whenever ‖ρ‖ exceeds it (inf when N2 is not positive definite).
        ρ mixes units: the radius is the Euclidean norm of ρ with every component in SI
        (`RADIUS_UNIT`), so it bounds |ỹ| in m, |ỹ̇| in m/s and |p̃Δ| in Pa alike.
    """

    kp_per_s: float
    kd_N_s_per_m: float
    lambda_per_s: float
    area_m2: float
    friction_error_bound_N: float
    condition_holds: bool
    condition_lhs: float
    condition_rhs: float
    n2: tuple[tuple[float, float, float], ...]
    eigenvalues: tuple[float, float, float]
    lambda_min: float
    disturbance_bound: float
    residual_radius: float

    @property
    def positive_definite(self) -> bool:
        """True when all eigenvalues of N2 are > 0."""
        return self.lambda_min > 0.0

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (an infinite radius becomes None)."""
        radius = self.residual_radius if math.isfinite(self.residual_radius) else None
        return {
            "gains": {"kp_per_s": self.kp_per_s, "kd_N_s_per_m": self.kd_N_s_per_m,
                      "lambda_per_s": self.lambda_per_s},
            "area_m2": self.area_m2,
            "friction_error_bound_N": self.friction_error_bound_N,
            "condition": "KD*KP > 0.5*A^2 (Eq. 20)",
            "condition_holds": self.condition_holds,
            "condition_lhs": self.condition_lhs,
            "condition_rhs": self.condition_rhs,
            "n2": [list(row) for row in self.n2],
            "eigenvalues": list(self.eigenvalues),
            "lambda_min": self.lambda_min,
            "positive_definite": self.positive_definite,
            "disturbance_bound": self.disturbance_bound,
            "disturbance_bound_unit": "N",
            "residual_radius": radius,
            "residual_radius_unit": RADIUS_UNIT,
        }

    def format(self) -> str:
        """Multi-line human-readable summary."""
        verdict = "holds" if self.condition_holds else "does NOT hold"
        rows = "\n".join("    [" + "  ".join(f"{v:13.6g}" for v in row) + "]" for row in self.n2)
        r = self.residual_radius
        radius = (f"{r:.6g}, a bound of {RADIUS_UNIT}\n"
                  f"  (V̇ < 0 wherever ‖ρ‖ exceeds it: the errors settle within "
                  f"|ỹ| ≤ {r:.3g} m, |ỹ̇| ≤ {r:.3g} m/s, |p̃Δ| ≤ {r:.3g} Pa)"
                  if math.isfinite(r) else "unbounded (N2 not positive definite)")
        return (
            f"gains: KP = {self.kp_per_s:g} 1/s, KD = {self.kd_N_s_per_m:g} N·s/m, "
            f"lambda = {self.lambda_per_s:g} 1/s; A = {self.area_m2:g} m²\n"
            f"Eq. 20  KD·KP > 0.5·A²:  {self.condition_lhs:.6g} > {self.condition_rhs:.6g}"
            f"  -> {verdict}\n"
            f"N2 (state [y~, dy~/dt, p~Δ]):\n{rows}\n"
            f"eigenvalues of N2: " + ", ".join(f"{v:.6g}" for v in self.eigenvalues) + "\n"
            f"lambda_min(N2) = {self.lambda_min:.6g}\n"
            f"friction-estimate error bound max|F~A| = {self.friction_error_bound_N:g} N\n"
            f"F_bar = sqrt(1 + lambda²)·max|F~A| = {self.disturbance_bound:.6g} N\n"
            f"residual-set radius F_bar / lambda_min = {radius}"
        )


def stability_report(
    gains: CascadeGains = CascadeGains(),  # noqa: B008 (frozen, immutable)
    cylinder: CylinderParams = CylinderParams(),  # noqa: B008
    friction_error_bound_N: float = 1000.0,
) -> StabilityReport:
    """Lyapunov analysis of the closed loop (Eq. 14–22, SPEC §3).

    With ρ = [ỹ, ỹ̇, p̃Δ] the Lyapunov derivative is V̇ ≤ −ρᵀ·N2·ρ + ‖ρ‖·F̄, with

        N2 = [[λ²·KD, 0, −λ·A/2], [0, KD, −A/2], [−λ·A/2, −A/2, KP]],

    so N2 ≻ 0 (Eq. 20: det N2 = λ²·KD·(KD·KP − A²/2) > 0) makes all trajectories enter the
    ball ‖ρ‖ ≤ F̄/λmin(N2).

    Parameters
    ----------
    gains : CascadeGains
        KP [1/s], KD [N·s/m] and λ [1/s] (ts and guards are not used).
    cylinder : CylinderParams
        Supplies the piston area A [m²].
    friction_error_bound_N : float
        Bound of the friction-estimate error |F̃A| = |FA − F̂A| [N], ≥ 0. The default 1000 N
        bounds the CC case (F̂A = 0) on the default LuGre rig over the paper trajectory:
        Fc + σ2·0.656 m/s ≈ 906 N.

    Returns
    -------
    StabilityReport
    """
    bound = float(friction_error_bound_N)
    if not (math.isfinite(bound) and bound >= 0.0):
        raise ParameterError("friction_error_bound_N", f"must be finite and ≥ 0, got {bound}")
    kp, kd, lam = gains.kp_per_s, gains.kd_N_s_per_m, gains.lambda_per_s
    a = cylinder.area_m2
    n2 = np.array([
        [lam * lam * kd, 0.0, -lam * a / 2.0],
        [0.0, kd, -a / 2.0],
        [-lam * a / 2.0, -a / 2.0, kp],
    ])
    eig = np.linalg.eigvalsh(n2)
    lam_min = float(eig[0])
    f_bar = math.sqrt(1.0 + lam * lam) * bound
    radius = f_bar / lam_min if lam_min > 0.0 else math.inf
    lhs, rhs = kd * kp, 0.5 * a * a
    return StabilityReport(
        kp_per_s=kp, kd_N_s_per_m=kd, lambda_per_s=lam, area_m2=a,
        friction_error_bound_N=bound,
        condition_holds=bool(lhs > rhs), condition_lhs=lhs, condition_rhs=rhs,
        n2=tuple(tuple(float(v) for v in row) for row in n2),
        eigenvalues=(float(eig[0]), float(eig[1]), float(eig[2])),
        lambda_min=lam_min, disturbance_bound=f_bar, residual_radius=radius,
    )
