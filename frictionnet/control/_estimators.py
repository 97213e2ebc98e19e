"""The friction-estimator interface the controller uses, and the oracle estimator."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["FrictionEstimator", "OracleEstimator"]


@runtime_checkable
class FrictionEstimator(Protocol):
    """What the cascade controller needs from a friction estimator (F̂A in Eq. 7).

    Any object with these two methods will do (structural typing); `NetworkEstimator`
    (frictionnet.estimator) and `OracleEstimator` are the built-in ones. An estimator may
    also offer ``metadata() -> dict`` (written into log metadata) and ``reset()`` (called by
    `CascadeController.reset`).
    """

    def estimate(self, force_N: float, velocity_m_per_s: float) -> float:
        """F̂A [N] from the hydraulic force A·(pa − pb) [N] and the velocity [m/s].

        Called once per control step with pure Python floats: it must be fast and must not
        allocate arrays.
        """
        ...

    def estimate_array(self, force_N: np.ndarray, velocity_m_per_s: np.ndarray) -> np.ndarray:
        """Vectorised `estimate` over equally shaped arrays [N], [m/s] -> [N]."""
        ...


class OracleEstimator:
    """"Estimator" that returns the simulator's true friction: the upper bound of compensation.

    The rig runner calls `observe_truth` with the simulator's friction force FA [N] every
    control step, just before `CascadeController.step`; `estimate` then returns that value
    whatever its arguments. It has no model of friction, so `estimate_array` raises: an
    oracle cannot be evaluated off-line on force/velocity samples (use the log's
    ``true_friction`` column instead).
    """

    kind = "oracle"

    def __init__(self) -> None:
        self._truth = 0.0

    def observe_truth(self, friction_N: float) -> None:
        """Record the true friction force FA [N] of the current step."""
        self._truth = float(friction_N)

    def estimate(self, force_N: float, velocity_m_per_s: float) -> float:
        """The last observed true friction [N]; the arguments are ignored."""
        return self._truth

    def estimate_array(self, force_N: np.ndarray, velocity_m_per_s: np.ndarray) -> np.ndarray:
        """Not available: the oracle only knows the truth of the current simulation step.

        Raises
        ------
        NotImplementedError
            Always. Returning NaN instead would silently poison any metric computed from it.
        """
        raise NotImplementedError(
            "OracleEstimator has no friction model to evaluate on arrays; "
            "use the simulator's true_friction column"
        )

    def reset(self) -> None:
        """Forget the observed truth (back to 0 N)."""
        self._truth = 0.0

    def metadata(self) -> dict[str, str]:
        """Description for log metadata."""
        return {"kind": self.kind}

    def __repr__(self) -> str:
        return f"OracleEstimator(truth={self._truth!r} N)"
