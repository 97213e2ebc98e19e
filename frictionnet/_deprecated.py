"""Private: the module ``__getattr__`` of the old homes whose names moved to
`frictionnet.estimators` (kept for one minor version, each access warns).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import Any


def moved_to_estimators(old_module: str, names: Sequence[str], *,
                        renamed: Mapping[str, str] | None = None) -> Callable[[str], Any]:
    """A module ``__getattr__`` that serves ``names`` from `frictionnet.estimators`.

    Parameters
    ----------
    old_module : str
        The deprecated module's dotted name (for the messages).
    names : sequence of str
        The names it still serves.
    renamed : mapping, optional
        Old name -> dotted path inside `frictionnet.estimators` where it lives now
        (default: the same name).
    """
    new_paths = {name: (renamed or {}).get(name, name) for name in names}

    def __getattr__(name: str) -> Any:
        path = new_paths.get(name)
        if path is None:
            raise AttributeError(f"module {old_module!r} has no attribute {name!r}")
        from . import estimators

        value: Any = estimators
        for part in path.split("."):
            value = getattr(value, part)
        warnings.warn(f"{old_module}.{name} is deprecated; use frictionnet.estimators.{path}",
                      DeprecationWarning, stacklevel=2)
        return value

    return __getattr__
