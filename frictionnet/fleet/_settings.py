"""`FleetSettings`: what the per-log chain does — the options a user would give the single
commands (identify, prepare, compare, evaluate, export) for every log of the fleet.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import ParameterError

__all__ = ["FleetSettings"]


@dataclass(frozen=True)
class FleetSettings:
    """Per-log settings of a fleet run (the same for every log; part of its cache key).

    Parameters
    ----------
    models : tuple of str, optional
        `frictionnet.selection.MODEL_FAMILIES` names ``compare`` fits (default: its
        default models).
    restarts : int, optional
        Seeds per network in ``compare`` (default: each model's own).
    holdout_fraction, inner_fraction : float
        ``compare``'s held-out last block and inner validation block (0.2, 0.2).
    validate : bool
        ``identify``'s open- and closed-loop validation (and its figure).
    refine : bool
        ``identify``'s simulation-error refinement of mass and bulk modulus.
    window_s : float
        ``identify``'s open-loop validation window [s].
    free : str, optional
        ``identify --free`` groups (default: all).
    trajectory : str
        ``evaluate``'s reference: ``"paper"`` or a ``REF.csv`` file of t [s], yd [m].
    amplitude_m : float
        Paper-trajectory plateau Y [m] (0.3).
    second : bool
        Also run the paper's second experiment (λ = 30 1/s, ts = 0.5 ms) in ``evaluate``.
    """

    models: tuple[str, ...] | None = None
    restarts: int | None = None
    holdout_fraction: float = 0.2
    inner_fraction: float = 0.2
    validate: bool = True
    refine: bool = True
    window_s: float = 1.0
    free: str | None = None
    trajectory: str = "paper"
    amplitude_m: float = 0.3
    second: bool = True

    def __post_init__(self) -> None:
        if self.models is not None:
            object.__setattr__(self, "models", tuple(self.models))
            if not self.models:
                raise ParameterError("FleetSettings.models", "needs at least one model name")
        if self.restarts is not None and not (isinstance(self.restarts, int)
                                              and self.restarts >= 1):
            raise ParameterError("FleetSettings.restarts", f"must be ≥ 1, got {self.restarts}")
        for name in ("holdout_fraction", "inner_fraction"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and 0.0 < v < 1.0):
                raise ParameterError(f"FleetSettings.{name}", f"must be in (0, 1), got {v}")
        for name in ("window_s", "amplitude_m"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ParameterError(f"FleetSettings.{name}", f"must be > 0, got {v}")
        if self.trajectory != "paper":
            object.__setattr__(self, "trajectory", str(Path(self.trajectory).absolute()))

    def task_dict(self) -> dict[str, Any]:
        """The settings as a JSON-ready dict (what a task receives and the key hashes)."""
        d = dataclasses.asdict(self)
        d["models"] = None if self.models is None else list(self.models)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> FleetSettings:
        """Inverse of `task_dict`."""
        d = dict(d)
        if d.get("models") is not None:
            d["models"] = tuple(d["models"])
        return cls(**d)
