"""Identification: one logged run of an actuator → a digital twin (a `RigConfig`) with
standard deviations, what one log cannot determine reported as assumed, and an open- and
closed-loop validation (docs/SPEC.md §9).

Public API
----------
identify
    Estimate the twin from a log (a file, a `frictionnet.data.LogData` or a simulated log).
IdentifySettings
    The filters, windows and optional steps of `identify`, one frozen dataclass.
IdentificationResult
    The twin (``rig``, ``to_rig()``), estimates ± σ, assumed parameters, validation.
FREE_GROUPS
    The parameter groups `identify` can estimate.
fit_percent
    The validation's fit figure, 100·(1 − ‖x − x̂‖/‖x − mean x‖).
plot_identification
    The validation figure (PNG).

Examples
--------
>>> from frictionnet.identification import IdentifySettings, identify
>>> from frictionnet.rig import load_rig
>>> res = identify("LOG.csv", start=load_rig("START.toml"),
...                settings=IdentifySettings(window_s=0.5))       # doctest: +SKIP
>>> res.to_rig().to_toml()                                         # doctest: +SKIP
"""

from __future__ import annotations

from .._lazy import lazy_exports as _lazy_exports
from ._settings import FREE_GROUPS, IdentifySettings

# the estimation loads on first use (numba, scipy, the simulated rig)
_LAZY = {"identify": "._identify", "plot_identification": "._plot",
         "IdentificationResult": "._result", "fit_percent": "._stats"}

__all__ = [
    "identify",
    "IdentifySettings",
    "IdentificationResult",
    "FREE_GROUPS",
    "fit_percent",
    "plot_identification",
]

__getattr__, __dir__ = _lazy_exports(__name__, _LAZY, eager=tuple(__all__))
