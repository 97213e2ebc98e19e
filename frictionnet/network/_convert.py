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


def _estimator_class() -> Any:
    try:
        from ..estimators import NetworkEstimator
    except ImportError:                   # before the estimators package held it
        from ..estimator import NetworkEstimator
    return NetworkEstimator


def make_estimator(spec: NetSpec, flat: np.ndarray, metadata: dict[str, Any]) -> Any:
    """The NumPy `NetworkEstimator` of ``spec`` with flat weights ``flat`` and ``metadata``."""
    cls = _estimator_class()
    flat = np.asarray(flat, dtype=np.float64)
    if hasattr(cls, "from_flat"):
        return cls.from_flat(spec, flat, metadata=dict(metadata))
    if not spec.is_paper:
        from ..errors import ParameterError

        raise ParameterError("spec", f"this estimator supports only the paper's network, "
                                     f"not {spec.name}")
    (sl_h, _, _), (sl_o, _, _) = spec.layer_slices()
    norm = spec.normalisation_slices()
    return cls(hidden=flat[sl_h].reshape(4, 3), output=flat[sl_o],
               input_offset=flat[norm["input_offset"]], input_scale=flat[norm["input_scale"]],
               output_offset=float(flat[norm["output_offset"]][0]),
               output_scale=float(flat[norm["output_scale"]][0]), metadata=dict(metadata))


def estimator_spec_and_flat(estimator: Any) -> tuple[NetSpec, np.ndarray]:
    """(spec, flat weights) of a NumPy network estimator."""
    spec = getattr(estimator, "spec", None)
    if spec is None:
        spec = NetSpec()
    return spec, np.asarray(estimator.flat_weights, dtype=np.float64)
