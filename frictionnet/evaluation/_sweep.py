"""Robustness sweep: noise seeds, controller/rig parameter mismatch, changed rig friction."""

from __future__ import annotations

import dataclasses
import sys
from typing import Any

from ..rig import RigConfig
from ._experiment import ExperimentSettings, run_comparison

__all__ = ["sweep_cases", "run_sweep"]


def sweep_cases(
    rig: RigConfig,
    settings: ExperimentSettings | None = None,
    *,
    seeds: tuple[int, ...] = (1, 2, 3, 4),
    mismatch: float = 0.2,
    friction_change: float = 0.3,
) -> list[tuple[str, str, RigConfig, ExperimentSettings]]:
    """The cases of the robustness sweep as (group, label, rig, settings).

    Parameters
    ----------
    rig : RigConfig
        The nominal rig (the one the estimator's training log came from).
    settings : ExperimentSettings, optional
        The nominal experiment (its own seed is the first ``nominal`` case).
    seeds : tuple of int
        Further sensor-noise seeds.
    mismatch : float
        Relative error of the controller's M, β and Ks against the rig (±).
    friction_change : float
        Relative change of the rig's Coulomb and static friction against the training rig:
        both ±, Coulomb − and static + alone (the other two single changes would put the
        static friction below the Coulomb friction).

    Returns
    -------
    list of (str, str, RigConfig, ExperimentSettings)
    """
    from ..rig import StribeckFriction

    settings = settings or ExperimentSettings()
    cases = [("nominal", f"seed {settings.seed}", rig, settings)]
    cases += [("noise", f"seed {s}", rig, settings.replace(seed=s)) for s in seeds]
    cyl = rig.cylinder
    for field, symbol in (("mass_kg", "M"), ("bulk_modulus_Pa", "β"), ("valve_gain", "Ks")):
        for sign in (+1, -1):
            value = getattr(cyl, field) * (1 + sign * mismatch)
            believed = dataclasses.replace(cyl, **{field: value})
            cases.append(("mismatch", f"ctrl {symbol} {sign * mismatch:+.0%}",
                          rig.replace(controller_cylinder=believed), settings))
    fr = rig.friction
    if hasattr(fr, "coulomb_N") and hasattr(fr, "static_N"):
        c = friction_change
        for label, kc, ks in ((f"rig Fc, Fs {+c:+.0%}", 1 + c, 1 + c),
                              (f"rig Fc, Fs {-c:+.0%}", 1 - c, 1 - c),
                              (f"rig Fc {-c:+.0%}", 1 - c, 1.0),
                              (f"rig Fs {+c:+.0%}", 1.0, 1 + c)):
            changed = dataclasses.replace(fr, coulomb_N=fr.coulomb_N * kc,
                                          static_N=fr.static_N * ks)
            cases.append(("friction", label, rig.replace(friction=changed), settings))
    if not isinstance(fr, StribeckFriction):
        cases.append(("friction", "rig static Stribeck", rig.replace(friction=StribeckFriction()),
                      settings))
    return cases


def run_sweep(rig: RigConfig, estimator: Any, settings: ExperimentSettings | None = None, *,
              progress: bool | None = None, **case_options: Any) -> list[dict[str, Any]]:
    """Run CC, CCNN and oracle on every sweep case; one row of figures per case.

    Parameters
    ----------
    rig : RigConfig
        The nominal rig.
    estimator : FrictionEstimator
        The CCNN friction estimate (trained on the nominal rig's training log).
    settings : ExperimentSettings, optional
        The nominal experiment (trajectory and seed).
    progress : bool or None
        Show a progress bar (tqdm) on stderr; None (default): only when stderr is a terminal.
    **case_options
        Passed to `sweep_cases`.

    Returns
    -------
    list of dict
        Keys ``group``, ``case``, ``{cc,ccnn,oracle}_rms_error_m``, ``{...}_max_error_m``,
        ``ccnn_over_cc``, ``ccnn_over_oracle``.
    """
    from tqdm.auto import tqdm

    cases = sweep_cases(rig, settings, **case_options)
    rows = []
    if progress is None:
        progress = sys.stderr.isatty()
    for group, label, case_rig, case in tqdm(cases, desc="sweep", unit="case",
                                             disable=not progress, file=sys.stderr):
        comp = run_comparison(case_rig, estimator, case)
        row: dict[str, Any] = {"group": group, "case": label}
        for kind, m in comp.metrics.items():
            row[f"{kind}_rms_error_m"] = m["rms_error_m"]
            row[f"{kind}_max_error_m"] = m["max_error_m"]
        if "ccnn" in comp.metrics:
            row["ccnn_over_cc"] = comp.ratio("ccnn", "cc")
            row["ccnn_over_oracle"] = comp.ratio("ccnn", "oracle")
        rows.append(row)
    return rows
