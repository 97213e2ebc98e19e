"""Lazy re-exports for a package ``__init__``: a public name's module is imported on first use,
so importing the package (or building the command-line parser) does not import torch,
Lightning or numba until something needs them.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["lazy_exports"]


def lazy_exports(package: str, exports: Mapping[str, str], eager: tuple[str, ...] = ()
                 ) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """Module ``__getattr__`` and ``__dir__`` for a package whose names load on first use.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    exports : mapping
        Public name -> module defining it, relative to the package (``"._runner"``).
    eager : tuple of str
        Names the package imports itself (listed by ``__dir__`` too).

    Returns
    -------
    (__getattr__, __dir__)
        To assign at the package's module level. A name is imported once, then cached in
        the package's namespace.
    """
    def __getattr__(name: str) -> Any:
        module = exports.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module, package), name)
        setattr(sys.modules[package], name, value)
        return value

    def __dir__() -> list[str]:
        return sorted({*exports, *eager})

    return __getattr__, __dir__
