"""Deprecated: weight export moved to `frictionnet.estimators`.

``from frictionnet.export import export_weights`` keeps working for one minor version with a
DeprecationWarning; use ``from frictionnet.estimators import export_weights``.
"""

from __future__ import annotations

import warnings
from typing import Any

__all__ = ["EXPORT_FORMATS", "to_c_header", "to_table", "export_weights"]  # noqa: F822 (module __getattr__)


def __getattr__(name: str) -> Any:
    if name not in __all__:
        raise AttributeError(f"module 'frictionnet.export' has no attribute {name!r}")
    from . import estimators

    warnings.warn(f"frictionnet.export.{name} is deprecated; use "
                  f"frictionnet.estimators.{name}", DeprecationWarning, stacklevel=2)
    return getattr(estimators, name)
