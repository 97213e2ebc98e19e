"""`training_domain`: what an estimator was fitted on — the axis (moving mass, how the force
was measured) and the range of every signal of its training data — read from any estimator
(a network's metadata, a parametric fit), and `domain_of` to record it when fitting.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["training_domain", "domain_of", "DOMAIN_SIGNALS"]

#: The signals whose training range a domain records (pattern columns; force [N], velocity
#: [m/s], position [m], friction [N]).
DOMAIN_SIGNALS = ("force", "velocity", "position", "friction")


def _number(x: Any) -> float | None:
    return float(x) if isinstance(x, int | float) and not isinstance(x, bool) \
        and math.isfinite(x) else None


def domain_of(frame: Any, metadata: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The training domain of data an estimator is fitted on.

    Parameters
    ----------
    frame : DataFrame or mapping of arrays
        The rows it is fitted on (any of `DOMAIN_SIGNALS` as columns).
    metadata : dict, optional
        The patterns' metadata (``mass_kg`` [kg], ``area_m2`` [m²], ``input``: how the force
        was measured, ``"pressures"`` or ``"force"``).

    Returns
    -------
    dict
        ``mass_kg``, ``area_m2``, ``input`` (each None if unknown) and ``ranges``: signal ->
        [min, max] in its unit.
    """
    meta = metadata if isinstance(metadata, Mapping) else {}
    ranges = {}
    for name in DOMAIN_SIGNALS:
        try:
            col = np.asarray(frame[name], dtype=float)
        except (KeyError, IndexError, TypeError, ValueError):
            continue
        col = col[np.isfinite(col)]
        if col.size:
            ranges[name] = [float(col.min()), float(col.max())]
    area = meta.get("area_m2")
    kind = meta.get("input")
    return {"mass_kg": _number(meta.get("mass_kg")), "area_m2": _number(area),
            "input": kind if isinstance(kind, str) else None, "ranges": ranges}


def _clean(d: Any) -> dict[str, Any] | None:
    """A recorded domain, validated (None if it is not one)."""
    if not isinstance(d, Mapping):
        return None
    ranges = {}
    raw = d.get("ranges")
    for name, r in (raw.items() if isinstance(raw, Mapping) else ()):
        if isinstance(r, list | tuple) and len(r) == 2 and all(
                _number(x) is not None for x in r) and r[0] <= r[1]:
            ranges[str(name)] = [float(r[0]), float(r[1])]
    kind = d.get("input")
    return {"mass_kg": _number(d.get("mass_kg")), "area_m2": _number(d.get("area_m2")),
            "input": kind if isinstance(kind, str) else None, "ranges": ranges}


def training_domain(estimator: Any) -> dict[str, Any] | None:
    """What ``estimator`` was fitted on, or None if it does not say.

    A parametric fit's ``training_domain_``; a network's ``metadata["training_domain"]``
    (written by ``train`` and ``compare``), or for older weights the range of its inputs
    from its normalisation (mid-range offset ± half-range scale of the training block) and
    the mass of ``metadata["rig"]``. The paper's Table 1 weights and the oracle have none.

    Parameters
    ----------
    estimator : FrictionEstimator
        A fitted parametric baseline or a `NetworkEstimator` (anything else: None).

    Returns
    -------
    dict or None
        ``mass_kg``, ``area_m2``, ``input`` and ``ranges`` (signal -> [min, max]), as
        `domain_of` gives them.
    """
    dom = getattr(estimator, "training_domain_", None)
    if dom is not None:
        return _clean(dom)
    meta = getattr(estimator, "metadata", None)
    if not isinstance(meta, Mapping):
        return None
    if "training_domain" in meta:
        return _clean(meta["training_domain"])
    norm = meta.get("normalisation")
    if not isinstance(norm, Mapping):
        return None
    ranges = {}
    for name, off, scale in zip(getattr(estimator, "inputs", ()),
                                np.atleast_1d(getattr(estimator, "input_offset", ())),
                                np.atleast_1d(getattr(estimator, "input_scale", ())),
                                strict=False):
        ranges[str(name)] = [float(off - abs(scale)), float(off + abs(scale))]
    rig = meta.get("rig") if isinstance(meta.get("rig"), Mapping) else {}
    return _clean({"mass_kg": rig.get("mass_kg"), "area_m2": rig.get("area_m2"),
                   "input": None, "ranges": ranges})
