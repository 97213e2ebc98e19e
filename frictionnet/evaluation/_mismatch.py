"""`estimator_rig_mismatch`: does an estimator's training data (moving mass, force range,
speeds, how the force was measured) fit the rig it is evaluated on?

An estimator fitted on another axis — the EMPS electro-mechanical drive (95 kg, forces up to
~150 N, speeds up to 0.13 m/s) on the hydraulic rig (20.7 kg, 7.7 kN, 0.66 m/s on the paper
trajectory) — runs, but every output is an extrapolation; `evaluate` says so.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["estimator_rig_mismatch", "MASS_RATIO_LIMIT", "FORCE_SCALE_LIMITS",
           "RUN_OUTSIDE_FRACTION", "RUN_OUTSIDE_DISTANCE"]

#: Training and rig moving masses further apart than this factor are a mismatch.
MASS_RATIO_LIMIT = 1.5
#: The training force range's largest |F| outside these shares of the rig's largest
#: hydraulic force A·(ps − p0) is a mismatch.
FORCE_SCALE_LIMITS = (0.05, 1.5)
#: In a closed-loop run on the rig, more than this share of the samples with an estimator
#: input outside its training range is a mismatch ...
RUN_OUTSIDE_FRACTION = 0.05
#: ... as is an input beyond the range by more than this many range widths (the limits of
#: `frictionnet.selection.extrapolation_flagged`).
RUN_OUTSIDE_DISTANCE = 0.25

_UNITS = {"force": "N", "velocity": "m/s", "position": "m", "friction": "N"}


def _run_inputs(run: Any, rig: Any) -> dict[str, np.ndarray]:
    """The estimator inputs a closed-loop run fed it: force A·(pa − pb) [N] from the measured
    pressures, velocity [m/s] (the simulator's, ``true_v``, else the differentiated position),
    position y [m].
    """
    frame = getattr(run, "frame", run)
    out: dict[str, np.ndarray] = {}
    cols = set(getattr(frame, "columns", ()))
    if {"pa", "pb"} <= cols:
        out["force"] = rig.cylinder.area_m2 * (np.asarray(frame["pa"], float)
                                               - np.asarray(frame["pb"], float))
    if "y" in cols:
        out["position"] = np.asarray(frame["y"], float)
    if "true_v" in cols:
        out["velocity"] = np.asarray(frame["true_v"], float)
    elif "y" in cols and len(frame) > 1:
        out["velocity"] = np.gradient(out["position"], rig.ts_s)
    return out


def _excursion(ranges: Mapping[str, list[float]], inputs: Mapping[str, np.ndarray],
               names: tuple[str, ...]) -> tuple[float, float, str]:
    """(share of samples with an input outside its training range, largest distance beyond
    it in range widths, a description of the farthest input).
    """
    outside = None
    far, text = 0.0, ""
    for name in names:
        if name not in ranges or name not in inputs:
            continue
        lo, hi = ranges[name]
        x = inputs[name][np.isfinite(inputs[name])]
        if not x.size:
            continue
        width = hi - lo if hi > lo else max(abs(hi), 1e-12)
        d = (np.maximum(lo - x, 0.0) + np.maximum(x - hi, 0.0)) / width
        o = d > 0
        outside = o if outside is None or outside.size != o.size else outside | o
        if d.max() > far:
            far = float(d.max())
            text = (f"{name} over [{x.min():.4g}, {x.max():.4g}] {_UNITS.get(name, '')} "
                    f"against a training range [{lo:.4g}, {hi:.4g}]")
    share = float(np.mean(outside)) if outside is not None and outside.size else 0.0
    return share, far, text


def estimator_rig_mismatch(estimator: Any, rig: Any, *, run: Any = None) -> list[str]:
    """Where ``estimator``'s training data do not match ``rig``: one line per mismatch.

    Compared (`frictionnet.estimators.training_domain`): the moving mass (a factor above
    `MASS_RATIO_LIMIT`), the largest training |force| against the rig's largest hydraulic
    force A·(ps − p0) (outside `FORCE_SCALE_LIMITS` of it), the training speeds against the
    rig's no-load speed at full opening, and — with ``run``, a closed-loop log on the rig
    (its ``pa``, ``pb``, ``y``, ``true_v``) — the share of the run's samples where the
    estimator's inputs left their training range (above `RUN_OUTSIDE_FRACTION`, or beyond it
    by `RUN_OUTSIDE_DISTANCE` range widths). How the force was measured (a logged force
    column rather than chamber pressures) is named with the mismatches.

    Parameters
    ----------
    estimator : FrictionEstimator
        A network or a parametric fit (one without a recorded domain — the oracle, the
        paper's Table 1 weights — gives no lines).
    rig : RigConfig
        The rig it is evaluated on.
    run : LogData or DataFrame, optional
        A closed-loop run of ``estimator`` on ``rig``.

    Returns
    -------
    list of str
        Empty if everything matches (or nothing is known of the training data).
    """
    from ..estimators import training_domain

    dom = training_domain(estimator)
    if not dom:
        return []
    cyl = rig.cylinder
    out = []
    m = dom.get("mass_kg")
    if m and cyl.mass_kg > 0 and max(m / cyl.mass_kg, cyl.mass_kg / m) > MASS_RATIO_LIMIT:
        out.append(f"the estimator was trained on an axis of {m:.4g} kg moving mass; this rig "
                   f"moves {cyl.mass_kg:.4g} kg")
    ranges = dom.get("ranges") or {}
    fmax = cyl.max_force_N
    if "force" in ranges and fmax > 0:
        f = max(abs(ranges["force"][0]), abs(ranges["force"][1]))
        lo, hi = FORCE_SCALE_LIMITS
        if not lo * fmax <= f <= hi * fmax:
            out.append(f"the estimator's training forces reach {f:.4g} N, "
                       f"{100 * f / fmax:.2g} % of this rig's largest hydraulic force "
                       f"A·(ps − p0) = {fmax:.4g} N")
    if "velocity" in ranges:
        v = max(abs(ranges["velocity"][0]), abs(ranges["velocity"][1]))
        valve = rig.valve
        vmax = max(cyl.max_speed_m_per_s(valve.u_max_V - valve.cd_V),
                   cyl.max_speed_m_per_s(valve.u_max_V + valve.ce_V))
        if math.isfinite(vmax) and v > MASS_RATIO_LIMIT * vmax:
            out.append(f"the estimator's training speeds reach {v:.4g} m/s; this rig's "
                       f"no-load speed at full opening is {vmax:.4g} m/s")
    if run is not None:
        share, far, text = _excursion(ranges, _run_inputs(run, rig),
                                      tuple(getattr(estimator, "inputs", ())))
        if share > RUN_OUTSIDE_FRACTION or far > RUN_OUTSIDE_DISTANCE:
            out.append(f"in the closed-loop run on this rig the estimator's inputs leave its "
                       f"training range "
                       f"on {100 * share:.1f} % of the samples, up to {far:.2f} range widths "
                       f"beyond it ({text})")
    if out and dom.get("input") == "force":
        out.append("the estimator was trained on a logged force column, not on chamber "
                   "pressures (another kind of axis?)")
    return out
