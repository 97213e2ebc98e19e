"""Friction estimators: the network spec and its forward pass (more to come in this package).

NumPy/standard library only at import time.
"""

from __future__ import annotations

from ._netspec import (
    ACTIVATIONS,
    INPUT_NAMES,
    INPUT_UNITS,
    NetSpec,
    network_forward,
    scalar_forward,
)

__all__ = ["NetSpec", "INPUT_NAMES", "INPUT_UNITS", "ACTIVATIONS", "network_forward",
           "scalar_forward"]
