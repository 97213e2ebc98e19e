"""Deprecated: the NumPy network estimator moved to `frictionnet.estimators`.

``from frictionnet.estimator import NetworkEstimator`` keeps working for one minor version
with a DeprecationWarning; use ``from frictionnet.estimators import NetworkEstimator``.
"""

from __future__ import annotations

import warnings
from typing import Any

__all__ = ["NetworkEstimator", "TABLE1", "FORMAT_VERSION", "SUPPORTED_FORMAT_VERSIONS"]  # noqa: F822 (module __getattr__)


def __getattr__(name: str) -> Any:
    if name not in __all__:
        raise AttributeError(f"module 'frictionnet.estimator' has no attribute {name!r}")
    from . import estimators

    if name in ("FORMAT_VERSION", "SUPPORTED_FORMAT_VERSIONS"):
        new, value = f"NetworkEstimator.{name}", getattr(estimators.NetworkEstimator, name)
    else:
        new, value = name, getattr(estimators, name)
    warnings.warn(f"frictionnet.estimator.{name} is deprecated; use "
                  f"frictionnet.estimators.{new}", DeprecationWarning, stacklevel=2)
    return value
