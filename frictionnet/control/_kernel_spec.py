"""What a compiled closed loop needs from a controller: `KernelSpec` (SPEC §3).

`CascadeController.kernel_spec` describes itself with it: the law parameters, the dead-zone
compensation, the reference and the friction feed-forward (none, the oracle, or a network by
its flat weights, architecture and input codes, `frictionnet.estimators.NetSpec`). The rig's
kernel compiles the same pure law functions (`compile_law`) and evaluates the network with
`frictionnet.estimators.network_forward`; it never looks inside the controller.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..trajectory import Trajectory
from ._law import LAW_PARAMS

__all__ = ["KernelSpec", "ESTIMATOR_MODES", "network_description"]

#: Feed-forward modes of a compiled loop, by code: 0 none (CC), 1 network, 2 oracle (the
#: simulator's true friction).
ESTIMATOR_MODES = ("none", "network", "oracle")


def _frozen(value: Any, dtype: type, name: str) -> np.ndarray:
    arr = np.array(value, dtype=dtype).ravel()
    arr = np.ascontiguousarray(arr)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class KernelSpec:
    """A controller described for a compiled closed loop (e.g. the rig's numba kernel).

    Parameters
    ----------
    trajectory : Trajectory
        Desired trajectory (yd [m], ẏd [m/s], ÿd [m/s²]) the law tracks.
    law_params : tuple of float
        The ``params`` of `cascade_law` / `cascade_step`, in `LAW_PARAMS` order (SI units as
        named there).
    deadzone : tuple of 4 floats
        (ce [V], cd [V], lc [V], u_max [V]) of the dead-zone compensation.
    estimator : {"none", "network", "oracle"}
        Friction feed-forward: none (CC), a network evaluated by
        `frictionnet.estimators.network_forward` on ``weights``/``arch`` with the inputs of
        ``input_codes``, or the simulator's true friction.
    weights : array of float64
        Flat network weights (layout of `NetSpec`); a single 0 when there is no network.
    arch : array of int64
        `NetSpec.arch` of the network; ``(0, 0, 1, 1)`` when there is none.
    input_codes : array of int64
        Per network input, its signal: 0 hydraulic force A·pΔ [N], 1 velocity [m/s],
        2 position [m] (`frictionnet.estimators.INPUT_NAMES`).

    Notes
    -----
    Arrays are read-only float64 / int64, C-contiguous. A controller whose estimator cannot
    be described this way returns None from ``kernel_spec()`` and runs in Python.
    """

    trajectory: Trajectory
    law_params: tuple[float, ...]
    deadzone: tuple[float, float, float, float]
    estimator: str = "none"
    weights: np.ndarray | None = None
    arch: np.ndarray | None = None
    input_codes: np.ndarray | None = None

    def __post_init__(self) -> None:
        if not callable(self.trajectory) or not callable(getattr(self.trajectory, "sample",
                                                                 None)):
            raise ParameterError("KernelSpec.trajectory", "needs __call__(t) and sample(t)")
        law = tuple(float(v) for v in self.law_params)
        if len(law) != len(LAW_PARAMS) or not all(math.isfinite(v) for v in law):
            raise ParameterError("KernelSpec.law_params",
                                 f"expected {len(LAW_PARAMS)} finite floats ({LAW_PARAMS})")
        dz = tuple(float(v) for v in self.deadzone)
        if len(dz) != 4 or not all(math.isfinite(v) for v in dz):
            raise ParameterError("KernelSpec.deadzone", "expected 4 finite floats "
                                                        "(ce, cd, lc, u_max) [V]")
        if self.estimator not in ESTIMATOR_MODES:
            raise ParameterError("KernelSpec.estimator", f"expected one of {ESTIMATOR_MODES}, "
                                                         f"got {self.estimator!r}")
        object.__setattr__(self, "law_params", law)
        object.__setattr__(self, "deadzone", dz)
        if self.estimator != "network":
            object.__setattr__(self, "weights", _frozen([0.0], np.float64, "weights"))
            object.__setattr__(self, "arch", _frozen([0, 0, 1, 1], np.int64, "arch"))
            object.__setattr__(self, "input_codes", _frozen([0], np.int64, "input_codes"))
            return
        w = _frozen(self.weights, np.float64, "weights")
        arch = _frozen(self.arch, np.int64, "arch")
        codes = _frozen(self.input_codes, np.int64, "input_codes")
        if arch.size < 4 or arch[-1] != 1 or np.any(arch[2:] < 1) \
                or np.any((arch[:2] < 0) | (arch[:2] > 1)):
            raise ParameterError("KernelSpec.arch", f"not a NetSpec.arch: {arch.tolist()}")
        sizes = arch[2:]
        n_flat = int(np.sum(sizes[1:] * (sizes[:-1] + 1))) + 2 * int(sizes[0]) + 2
        if w.size != n_flat:
            raise ParameterError("KernelSpec.weights", f"expected {n_flat} flat weights for "
                                                       f"arch {arch.tolist()}, got {w.size}")
        if codes.size != sizes[0] or np.any((codes < 0) | (codes > 2)):
            raise ParameterError("KernelSpec.input_codes",
                                 f"expected {int(sizes[0])} codes in 0..2, got "
                                 f"{codes.tolist()}")
        if not np.all(np.isfinite(w)):
            raise ParameterError("KernelSpec.weights", "flat weights must be finite")
        object.__setattr__(self, "weights", w)
        object.__setattr__(self, "arch", arch)
        object.__setattr__(self, "input_codes", codes)

    @property
    def estimator_code(self) -> int:
        """Index of ``estimator`` in `ESTIMATOR_MODES`."""
        return ESTIMATOR_MODES.index(self.estimator)

    @property
    def ts_s(self) -> float:
        """Control period [s] the law differentiates pΔd over."""
        return self.law_params[LAW_PARAMS.index("ts_s")]

    @property
    def buffer_size(self) -> int:
        """Scratch floats `network_forward` needs (2 × widest layer)."""
        return 2 * int(np.max(self.arch[2:]))


def network_description(estimator: Any) -> tuple[Any, Any, Any] | None:
    """(flat weights, arch, input codes) of a network estimator, or None.

    An estimator is a network for a compiled loop when it exposes ``flat_weights`` (finite)
    and either ``spec`` (a `NetSpec`) or ``arch`` and ``input_codes``; it thereby promises
    that its estimate is `network_forward` on those weights, bit for bit (as
    `NetworkEstimator` and `scalar_forward` are).
    """
    w = getattr(estimator, "flat_weights", None)
    if w is None:
        return None
    spec = getattr(estimator, "spec", None)
    arch = getattr(estimator, "arch", None)
    codes = getattr(estimator, "input_codes", None)
    if spec is None and (arch is None or codes is None):
        return None
    if arch is None:
        arch = spec.arch
    if codes is None:
        codes = spec.input_codes
    try:
        values = [float(v) for v in w]
    except (TypeError, ValueError):
        return None
    if not all(math.isfinite(v) for v in values):
        return None
    return values, tuple(int(a) for a in arch), tuple(int(c) for c in codes)
