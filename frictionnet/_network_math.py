"""Deprecated: the 2-4-1 forward pass of version 0.1; use `frictionnet.estimators`.

`frictionnet.estimators.network_forward(x, w, arch, buf)` evaluates any `NetSpec`; for the
paper's net its flat layout is this module's 23-float layout. ``network_forward(e1, e2, w)``
and ``N_FLAT_WEIGHTS`` keep working here for one minor version with a DeprecationWarning.
``w`` is a flat sequence of 23 floats:

    w[0:12]  hidden layer, row j = (weight on e1n, weight on e2n, bias), j = 0..3
    w[12:17] output layer: four hidden weights, then the bias
    w[17:19] input offsets (e1 [N], e2 [m/s]);  w[19:21] input scales
    w[21]    output offset [N];                 w[22]    output scale [N]
"""

from __future__ import annotations

import math
import warnings
from typing import Any

__all__ = ["network_forward", "N_FLAT_WEIGHTS"]  # noqa: F822 (module __getattr__)


def _network_forward_v1(e1, e2, w):
    """Evaluate F̂A [N] for hydraulic force e1 [N] and velocity e2 [m/s] (2-4-1 net)."""
    x1 = (e1 - w[17]) / w[19]
    x2 = (e2 - w[18]) / w[20]
    acc = w[16]
    for j in range(4):
        acc += w[12 + j] * math.tanh(w[3 * j] * x1 + w[3 * j + 1] * x2 + w[3 * j + 2])
    return w[21] + w[22] * math.tanh(acc)


_OLD = {"network_forward": _network_forward_v1, "N_FLAT_WEIGHTS": 23}


def __getattr__(name: str) -> Any:
    if name not in _OLD:
        raise AttributeError(f"module 'frictionnet._network_math' has no attribute {name!r}")
    warnings.warn(f"frictionnet._network_math.{name} is deprecated; use "
                  "frictionnet.estimators (NetSpec, network_forward(x, w, arch, buf))",
                  DeprecationWarning, stacklevel=2)
    return _OLD[name]
