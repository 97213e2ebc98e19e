"""The friction-estimator protocol (`FrictionEstimator`) and the input handling every
estimator shares (`EstimatorBase`: ``estimate``, ``estimate_inputs``, ``estimate_vector``,
``estimate_array``). NumPy and the standard library only.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..errors import InputError
from ._netspec import INPUT_NAMES

__all__ = ["FrictionEstimator", "EstimatorBase", "PAPER_INPUTS"]

#: The inputs of the paper's network (Eq. 12): applied force [N], velocity [m/s].
PAPER_INPUTS: tuple[str, ...] = ("force", "velocity")


@runtime_checkable
class FrictionEstimator(Protocol):
    """What the cascade controller needs from a friction estimator (F̂A in Eq. 7).

    Any object with these members will do (structural typing). `NetworkEstimator`,
    `OracleEstimator` and the parametric baselines are the built-in ones. An estimator may
    also offer ``metadata() -> dict`` (written into log metadata) and ``reset()`` (called by
    ``CascadeController.reset``).

    An estimator reads some of the named inputs of `INPUT_NAMES` — the applied (hydraulic)
    force A·(pa − pb) [N], the piston velocity [m/s] and the piston position [m]; its
    ``inputs`` attribute says which, in which order. The estimators built on `EstimatorBase`
    also accept:

    ``estimate_inputs(force=…, velocity=…, position=…)``
        Named scalar inputs; inputs the estimator does not read are ignored, so a
        controller can always pass every measurement it has.
    ``estimate_vector(x)``
        Scalar inputs as one sequence in the order of ``inputs`` (the fastest named form).
    ``estimate_array(...)``
        Vectorised: ``estimate_array(force, velocity)`` (the paper's order), a patterns
        DataFrame or any mapping of arrays keyed by input name (``estimate_array(frame)``),
        or keyword arrays (``estimate_array(velocity=v)``). Arrays broadcast; extra columns
        are ignored.
    """

    #: Names (from `INPUT_NAMES`) of the inputs the estimate depends on, in order.
    inputs: tuple[str, ...]

    def estimate(self, force_N: float, velocity_m_per_s: float) -> float:
        """F̂A [N] from the hydraulic force A·(pa − pb) [N] and the velocity [m/s].

        Called once per control step with pure Python floats: it must be fast and must not
        allocate arrays. An estimator that reads neither input (the oracle) or only the
        velocity ignores the force; one that needs the position refuses this call.
        """
        ...

    def estimate_array(self, *args: Any, **named: Any) -> np.ndarray:
        """Vectorised estimate [N] (the accepted forms are listed above)."""
        ...


def _as_columns(inputs: tuple[str, ...], args: tuple[Any, ...], named: Mapping[str, Any],
                *, who: str) -> list[np.ndarray]:
    """Resolve the forms accepted by ``estimate_array`` into float64 arrays in ``inputs``
    order, broadcast to one shape.
    """
    source: Mapping[str, Any]
    if len(args) == 1 and not named and (isinstance(args[0], Mapping)
                                         or hasattr(args[0], "columns")
                                         or hasattr(args[0], "frame")):
        table = args[0]
        frame = getattr(table, "frame", table)  # a Patterns object
        source = {k: frame[k] for k in inputs if k in frame}
        missing = [k for k in inputs if k not in source]
        if missing:
            raise InputError(f"{who}: missing input column(s) {', '.join(map(repr, missing))} "
                             f"(this estimator reads {', '.join(inputs)})")
    elif args:
        if len(args) != 2 or named:
            raise InputError(f"{who}: positional arrays are (force, velocity), the paper's "
                             f"inputs; pass other inputs by name ({', '.join(INPUT_NAMES)})")
        source = {"force": args[0], "velocity": args[1]}
        if not set(inputs) <= set(source):
            raise InputError(f"{who}: reads {', '.join(inputs)}; pass them by name "
                             "(e.g. estimate_array(velocity=v, position=y))")
    else:
        unknown = set(named) - set(INPUT_NAMES)
        if unknown:
            raise InputError(f"{who}: unknown input(s) {sorted(unknown)} "
                             f"(expected some of {', '.join(INPUT_NAMES)})")
        missing = [k for k in inputs if k not in named]
        if missing:
            raise InputError(f"{who}: missing input(s) {', '.join(map(repr, missing))}")
        source = named
    cols = [np.asarray(source[k], dtype=np.float64) for k in inputs]
    if not cols:  # an estimator that reads nothing still needs an output shape
        shapes = [np.shape(v) for v in (args or tuple(named.values()))]
        return [np.zeros(np.broadcast_shapes(*shapes)) if shapes else np.zeros(())]
    return list(np.broadcast_arrays(*cols))


class EstimatorBase:
    """Shared input handling: subclasses set ``inputs`` and implement `_scalar` (named scalar
    inputs in ``inputs`` order -> F̂A [N]) and `_columns` (list of equally shaped float64
    arrays in ``inputs`` order -> array of F̂A [N]).

    ``estimate`` (the paper's two-argument call), `estimate_inputs`, `estimate_vector` and
    `estimate_array` are built on them. A subclass may override `estimate` with a faster
    path as long as the result stays the same.
    """

    inputs: tuple[str, ...] = PAPER_INPUTS

    # -- to implement -------------------------------------------------------------------
    def _scalar(self, *x: float) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    def _columns(self, cols: list[np.ndarray]) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    # -- the calls ----------------------------------------------------------------------
    def estimate(self, force_N: float, velocity_m_per_s: float) -> float:
        """F̂A [N] from the applied force [N] and the velocity [m/s] (the paper's call).

        Raises
        ------
        InputError
            If the estimator also needs the position (use `estimate_inputs`).
        """
        pick = self._paper_pick()
        vals = (force_N, velocity_m_per_s)
        return self._scalar(*(vals[i] for i in pick))

    def _paper_pick(self) -> tuple[int, ...]:
        pick = getattr(self, "_pick_cache", None)
        if pick is None:
            if not set(self.inputs) <= set(PAPER_INPUTS):
                raise InputError(f"{type(self).__name__}: reads {', '.join(self.inputs)}; "
                                 "estimate(force, velocity) cannot feed it — use "
                                 "estimate_inputs(...) or estimate_vector(...)")
            pick = tuple(PAPER_INPUTS.index(k) for k in self.inputs)
            object.__setattr__(self, "_pick_cache", pick)
        return pick

    def estimate_inputs(self, **named: float) -> float:
        """F̂A [N] from named scalar inputs (``force=`` [N], ``velocity=`` [m/s],
        ``position=`` [m]); inputs this estimator does not read are ignored.
        """
        try:
            return self._scalar(*(named[k] for k in self.inputs))
        except KeyError as exc:
            raise InputError(f"{type(self).__name__}: missing input {exc.args[0]!r} "
                             f"(reads {', '.join(self.inputs)})") from None

    def estimate_vector(self, x: Sequence[float]) -> float:
        """F̂A [N] from the inputs as one sequence, in the order of ``inputs``."""
        if len(x) != len(self.inputs):
            raise InputError(f"{type(self).__name__}: expected {len(self.inputs)} inputs "
                             f"({', '.join(self.inputs)}), got {len(x)}")
        return self._scalar(*x)

    def estimate_array(self, *args: Any, **named: Any) -> np.ndarray:
        """Vectorised F̂A [N]: ``(force, velocity)`` arrays, a patterns DataFrame or a
        mapping keyed by input name, or keyword arrays; inputs broadcast.
        """
        cols = _as_columns(tuple(self.inputs), args, named, who=type(self).__name__)
        return self._columns(cols)
