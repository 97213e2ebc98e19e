"""Deprecated: weight export moved to `frictionnet.estimators`.

``from frictionnet.export import export_weights`` keeps working for one minor version with a
DeprecationWarning; use ``from frictionnet.estimators import export_weights``.
"""

from __future__ import annotations

from ._deprecated import moved_to_estimators

__all__ = ["EXPORT_FORMATS", "to_c_header", "to_table", "export_weights"]  # noqa: F822 (module __getattr__)


__getattr__ = moved_to_estimators("frictionnet.export", __all__)
