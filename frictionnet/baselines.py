"""Deprecated: the parametric baselines moved to `frictionnet.estimators`.

``from frictionnet.baselines import CoulombViscousBaseline`` keeps working for one minor
version with a DeprecationWarning; use ``from frictionnet.estimators import ...``.
"""

from __future__ import annotations

from ._deprecated import moved_to_estimators

__all__ = ["CoulombViscousBaseline", "StribeckBaseline", "baseline_from_dict"]  # noqa: F822 (module __getattr__)


__getattr__ = moved_to_estimators("frictionnet.baselines", __all__)
