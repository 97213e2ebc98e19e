"""`identify`: one logged run → a digital twin of the rig, with standard deviations and a
validation (the steps are the modules of this package; docs/SPEC.md §9 the method).
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from dataclasses import replace
from typing import Any

from ..errors import ParameterError
from ..rig import LuGreFriction, RigConfig, StribeckFriction, paper_rig
from ._chambers import fit_chambers
from ._iv import refit_by_instrumental_variables
from ._mechanics import fit_mechanics
from ._refine import refine_twin
from ._result import Findings, IdentificationResult, provenance
from ._settings import IdentifySettings, check_free
from ._signals import read_signals, usable_samples
from ._validate import logged_run, validate_twin

__all__ = ["identify"]

#: Kept from the start whatever is free: one log does not determine them.
_ALWAYS_ASSUMED = {
    "area_m2": "given (geometry)",
    "volume_m3": "given: one log only determines β/v, so v is taken from the start",
    "supply_pressure_Pa": "given", "return_pressure_Pa": "given",
    "u_max_V": "given (valve card)",
}


def identify(
    log: Any,
    *,
    start: RigConfig | None = None,
    free: Iterable[str] | str | None = None,
    validate: bool = True,
    trajectory: Any = None,
    seed: int = 0,
    delay_samples: int | None = None,
    settings: IdentifySettings | None = None,
) -> IdentificationResult:
    """Estimate an actuator's parameters from one logged run and validate the twin.

    Parameters
    ----------
    log : path-like, LogData, SimulationLog or pandas.DataFrame
        The run: columns ``t`` [s], ``y`` [m], ``pa``, ``pb`` [Pa], ``uc`` (or ``u``) [V] the
        command at the valve card, optionally ``yd`` [m] (the reference, for the
        closed-loop validation) and ``fault`` (non-zero rows are left out); uniform
        sampling. A file is read once by `frictionnet.data.read_log` (give a `LogData` for a
        column mapping or units).
    start : RigConfig, optional
        The starting rig (a rig file's; default `paper_rig`): the fixed parameters stay as
        given, the twin keeps its sensors, controller and friction type (LuGre or Stribeck).
    free : iterable of str, str or None
        Groups to estimate, any of `FREE_GROUPS` (``"mass"``, ``"friction"``,
        ``"bulk_modulus"``, ``"valve_gain"``, ``"leakage"``, ``"deadzone"``); a str is split
        at commas; None (default) estimates all.
    validate : bool
        Run the open- and closed-loop validation (the closed loop needs ``yd`` or a
        trajectory).
    trajectory : Trajectory, optional
        The logged run's reference; default: the log metadata's knots, else ``yd``.
    seed : int
        Sensor-noise seed of the closed-loop replays.
    delay_samples : int, optional
        Computation delay of the logged rig [samples]: the command logged at sample k
        reached the valve at k + delay_samples. Default: the log metadata's
        ``rig.delay_samples``, else ``start.delay_samples``.
    settings : IdentifySettings, optional
        Filters, windows, refinement and IV (default: `IdentifySettings()`).

    Returns
    -------
    IdentificationResult

    Raises
    ------
    InputError
        Unreadable log, missing or bad columns, too little usable motion.
    ParameterError
        A bad argument or setting (the message names it).

    Examples
    --------
    >>> from frictionnet.rig import paper_rig, simulate
    >>> from frictionnet.trajectory import excitation_trajectory
    >>> traj = excitation_trajectory(15.0, seed=1)
    >>> res = identify(simulate(paper_rig(), traj, seed=1))               # doctest: +SKIP
    >>> twin = res.to_rig()                                                # doctest: +SKIP
    """
    t_start = time.perf_counter()
    start = paper_rig() if start is None else start
    settings = IdentifySettings() if settings is None else settings
    _check(start, settings)
    groups = check_free(free)
    # 1. the log, read once, and the samples the fits may use
    sig = read_signals(log, delay_samples=delay_samples, default_delay=start.delay_samples)
    settings.check_sampling(sig.ts)
    keep, left_out = usable_samples(sig, start.cylinder, start.valve, settings.stroke_margin)
    findings = Findings(assumed=dict(_ALWAYS_ASSUMED), details={
        "samples": int(sig.t.size), "sample_period_s": sig.ts, "left_out": left_out,
        "settings": {**settings.to_dict(), "free": sorted(groups), "delay_samples": sig.delay}})
    # 2. mechanics: mass, friction levels, viscous coefficient, load force
    mech = fit_mechanics(sig, keep, start.cylinder, start.friction, groups, settings, findings)
    # 3. chambers: bulk modulus, valve gain, leakage, dead-zone edges
    cham = fit_chambers(sig, keep, start.cylinder, start.valve, groups, settings, findings)
    twin = start.replace(cylinder=replace(start.cylinder, **mech.cylinder, **cham.cylinder),
                         valve=replace(start.valve, **cham.valve),
                         friction=replace(start.friction, **mech.friction),
                         delay_samples=sig.delay)
    run = logged_run(sig, start, trajectory)
    # 4. optional: the linear mechanics again by instrumental variables
    if settings.instrumental_variables:
        twin = refit_by_instrumental_variables(sig, keep, start, twin, mech, run, groups,
                                               settings, seed=seed, findings=findings)
    # 5. mass and bulk modulus by simulation error
    refined = [k for k, g in (("mass_kg", "mass"), ("bulk_modulus_Pa", "bulk_modulus"))
               if g in groups]
    if settings.refine and refined:
        twin = refine_twin(sig, keep, twin, refined, findings,
                           window_s=settings.refine_window_s,
                           min_speed=settings.refine_min_speed_m_per_s)
    findings.details["identify_s"] = time.perf_counter() - t_start
    # 6. validation: open-loop replay of the command, closed-loop replay of the reference
    validation, traces = {}, {}
    if validate:
        validation, traces = validate_twin(sig, keep, mech.force, mech.acceleration, twin, run,
                                           window_s=settings.window_s, seed=seed)
        findings.details["validate_s"] = (time.perf_counter() - t_start
                                          - findings.details["identify_s"])
    return IdentificationResult(rig=twin.replace(provenance=provenance(findings, sig.file)),
                                estimates=findings.estimates, assumed=findings.assumed,
                                validation=validation, details=findings.details, traces=traces)


def _check(start: Any, settings: Any) -> None:
    if not isinstance(start, RigConfig):
        raise ParameterError("start", f"expected RigConfig, got {type(start).__name__}")
    if not isinstance(start.friction, LuGreFriction | StribeckFriction):
        raise ParameterError("start.friction", "identification supports LuGreFriction and "
                                               f"StribeckFriction, got "
                                               f"{type(start.friction).__name__}")
    if not isinstance(settings, IdentifySettings):
        raise ParameterError("settings", f"expected IdentifySettings, got "
                                         f"{type(settings).__name__}")
