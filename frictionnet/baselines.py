"""Deprecated: the parametric baselines moved to `frictionnet.estimators`.

``from frictionnet.baselines import CoulombViscousBaseline`` keeps working for one minor
version with a DeprecationWarning; use ``from frictionnet.estimators import ...``.
"""

from __future__ import annotations

import warnings
from typing import Any

__all__ = ["CoulombViscousBaseline", "StribeckBaseline", "baseline_from_dict"]  # noqa: F822 (module __getattr__)


def __getattr__(name: str) -> Any:
    if name not in __all__:
        raise AttributeError(f"module 'frictionnet.baselines' has no attribute {name!r}")
    from . import estimators

    warnings.warn(f"frictionnet.baselines.{name} is deprecated; use "
                  f"frictionnet.estimators.{name}", DeprecationWarning, stacklevel=2)
    return getattr(estimators, name)
