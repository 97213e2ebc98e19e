"""Deprecated: the NumPy network estimator moved to `frictionnet.estimators`.

``from frictionnet.estimator import NetworkEstimator`` keeps working for one minor version
with a DeprecationWarning; use ``from frictionnet.estimators import NetworkEstimator``.
"""

from __future__ import annotations

from ._deprecated import moved_to_estimators

__all__ = ["NetworkEstimator", "TABLE1", "FORMAT_VERSION", "SUPPORTED_FORMAT_VERSIONS"]  # noqa: F822 (module __getattr__)


__getattr__ = moved_to_estimators(
    "frictionnet.estimator", __all__,
    renamed={"FORMAT_VERSION": "NetworkEstimator.FORMAT_VERSION",
             "SUPPORTED_FORMAT_VERSIONS": "NetworkEstimator.SUPPORTED_FORMAT_VERSIONS"})
