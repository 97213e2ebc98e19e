"""The oracle "estimator": the simulator's true friction, the upper bound of compensation."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["OracleEstimator"]


class OracleEstimator:
    """"Estimator" that returns the simulator's true friction: the upper bound of compensation.

    The rig runner calls `observe_truth` with the simulator's friction force FA [N] every
    control step, just before ``CascadeController.step``; `estimate` then returns that value
    whatever its arguments (``inputs`` is empty: it reads no measurement). It has no model of
    friction, so `estimate_array` raises: an oracle cannot be evaluated off-line on
    force/velocity samples (use the log's ``true_friction`` column instead).
    """

    kind = "oracle"
    inputs: tuple[str, ...] = ()

    def __init__(self) -> None:
        self._truth = 0.0

    def observe_truth(self, friction_N: float) -> None:
        """Record the true friction force FA [N] of the current step."""
        self._truth = float(friction_N)

    def estimate(self, force_N: float, velocity_m_per_s: float) -> float:
        """The last observed true friction [N]; the arguments are ignored."""
        return self._truth

    def estimate_inputs(self, **named: float) -> float:
        """The last observed true friction [N]; the named inputs are ignored."""
        return self._truth

    def estimate_vector(self, x: Any) -> float:
        """The last observed true friction [N]; ``x`` is ignored."""
        return self._truth

    def estimate_array(self, *args: Any, **named: Any) -> np.ndarray:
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
