"""Pure scalar forward pass of the 2-4-1 network (Eq. 12), written once.

Uses only ``math``; runs in plain Python (the NumPy-only estimator) and compiled with numba
inside the rig's closed-loop kernel. ``w`` is a flat sequence of 23 floats:

    w[0:12]  hidden layer, row j = (weight on e1n, weight on e2n, bias), j = 0..3
    w[12:17] output layer: four hidden weights, then the bias
    w[17:19] input offsets (e1 [N], e2 [m/s]);  w[19:21] input scales
    w[21]    output offset [N];                 w[22]    output scale [N]

Normalisation: e_n = (e − offset) / scale; F̂A = output_offset + output_scale · out_n.
"""

from __future__ import annotations

import math

N_FLAT_WEIGHTS = 23


def network_forward(e1, e2, w):
    """Evaluate F̂A [N] for hydraulic force e1 [N] and velocity e2 [m/s]."""
    x1 = (e1 - w[17]) / w[19]
    x2 = (e2 - w[18]) / w[20]
    acc = w[16]
    for j in range(4):
        acc += w[12 + j] * math.tanh(w[3 * j] * x1 + w[3 * j + 1] * x2 + w[3 * j + 2])
    return w[21] + w[22] * math.tanh(acc)
