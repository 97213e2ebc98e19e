"""Torch ↔ NumPy estimator conversion through (spec, flat weights, metadata), in one place.

The NumPy estimator is built from the spec and its flat weight vector (layout of
`frictionnet.estimators.NetSpec`); this module is the only place in `frictionnet.network` that
knows the estimator's constructor.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..estimators import NetSpec

__all__: list[str] = []


def make_estimator(spec: NetSpec, flat: np.ndarray, metadata: dict[str, Any]) -> Any:
    """The NumPy `NetworkEstimator` of ``spec`` with flat weights ``flat`` and ``metadata``."""
    from ..estimators import NetworkEstimator

    return NetworkEstimator.from_flat(spec, np.asarray(flat, dtype=np.float64),
                                      metadata=dict(metadata))


def estimator_spec_and_flat(estimator: Any) -> tuple[NetSpec, np.ndarray]:
    """(spec, flat weights) of a NumPy network estimator."""
    return estimator.spec, np.asarray(estimator.flat_weights, dtype=np.float64)
