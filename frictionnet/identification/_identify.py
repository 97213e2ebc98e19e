"""`identify`: one logged run → a digital twin of the rig, with standard deviations and a
validation (the steps are the modules of this package; docs/SPEC.md §9 the method).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Iterable, Mapping
from dataclasses import replace
from typing import Any

from ..control import CascadeGains
from ..errors import ParameterError
from ..rig import LuGreFriction, RigConfig, SensorParams, StribeckFriction, paper_rig
from ._chambers import fit_chambers
from ._delay import check_delay_request, choose_delay
from ._iv import refit_by_instrumental_variables
from ._mechanics import fit_mechanics
from ._noise import measure_noise
from ._refine import refine_twin
from ._result import Findings, IdentificationResult, entry, provenance
from ._settings import IdentifySettings, check_free
from ._signals import declared_delay, read_signals, usable_samples
from ._validate import logged_controller, logged_run, validate_twin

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
    delay_samples: str | int | None = "auto",
    controller: CascadeGains | Mapping[str, float] | None = None,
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
        given, the twin keeps its friction type (LuGre or Stribeck), spool dynamics and
        sensor filters. A start given here also declares the logged run's controller (its
        gains and beliefs, when the log's metadata does not record them) and computation
        delay (checked against the log).
    free : iterable of str, str or None
        Groups to estimate, any of `FREE_GROUPS` (``"mass"``, ``"friction"``,
        ``"bulk_modulus"``, ``"valve_gain"``, ``"leakage"``, ``"deadzone"``,
        ``"sensor_noise"``); a str is split at commas; None (default) estimates all.
    validate : bool
        Run the open- and closed-loop validation (the closed loop needs ``yd`` or a
        trajectory).
    trajectory : Trajectory, optional
        The logged run's reference; default: the log metadata's knots, else ``yd``.
    seed : int
        Sensor-noise seed of the closed-loop replays.
    delay_samples : "auto", int or None
        Computation delay of the logged rig [samples]: the command logged at sample k
        reached the valve at k + delay_samples. ``"auto"`` (default): found from the log,
        the whole-sample delay whose chamber fit leaves the smallest residual (scanned
        from 0 up to two past the best, at most ``settings.max_delay_samples``); an int
        forces it; None takes the declared one (the log metadata's ``rig.delay_samples``,
        else ``start.delay_samples``, else 0). Either way every candidate's residual is in
        ``details["delay"]``, and a declared or forced delay the log contradicts is warned
        about.
    controller : CascadeGains or dict, optional
        The gains of the controller that ran the logged run (the closed-loop validation
        replays it; the twin's controller gets them): a `CascadeGains`, or a dict of some
        of its fields (``{"kp_per_s": 250.0}``) over the default. Default: the log
        metadata's, else the start rig's when ``start`` is given; otherwise the paper's are
        used and the closed-loop figures are reported but do not judge the twin.
    settings : IdentifySettings, optional
        Filters, windows, refinement, IV and the delay search's bound (default:
        `IdentifySettings()`).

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
    start_given = start is not None
    start = paper_rig() if start is None else start
    settings = IdentifySettings() if settings is None else settings
    _check(start, settings, controller)
    groups = check_free(free)
    check_delay_request(delay_samples)
    # 1. the log, read once; its computation delay; the samples the fits may use
    sig = read_signals(log)
    settings.check_sampling(sig.ts)
    declared = {}
    if (logged := declared_delay(sig.metadata)) is not None:
        declared["LOG.json"] = logged
    if start_given:
        declared["the start rig"] = start.delay_samples
    delay = choose_delay(sig, start.cylinder, start.valve, groups, settings,
                         requested=delay_samples, declared=declared)
    sig = dataclasses.replace(sig, delay=delay.delay)
    keep, left_out = usable_samples(sig, start.cylinder, start.valve, settings.stroke_margin)
    findings = Findings(assumed=dict(_ALWAYS_ASSUMED), details={
        "samples": int(sig.t.size), "sample_period_s": sig.ts, "left_out": left_out,
        "settings": {**settings.to_dict(), "free": sorted(groups), "delay_samples": sig.delay},
        "delay": delay.info})
    # the logged run's controller (the closed-loop replay's, and the twin's gains)
    ctrl = logged_controller(sig, start, start_given=start_given, gains=controller)
    # 2. mechanics: mass, friction levels, viscous coefficient, load force
    mech = fit_mechanics(sig, keep, start.cylinder, start.friction, groups, settings, findings)
    # 3. chambers: bulk modulus, valve gain, leakage, dead-zone edges
    cham = fit_chambers(sig, keep, start.cylinder, start.valve, groups, settings, findings,
                        prepared=delay.prepared)
    # 4. the sensors' noise
    sensors = _sensors(sig, start, groups, findings)
    twin = start.replace(cylinder=replace(start.cylinder, **mech.cylinder, **cham.cylinder),
                         valve=replace(start.valve, **cham.valve),
                         friction=replace(start.friction, **mech.friction),
                         sensors=sensors, gains=ctrl.gains, delay_samples=sig.delay,
                         controller_cylinder=None, controller_valve=None)
    findings.details["controller"] = {
        **ctrl.to_dict(),
        "twin": "gains from " + ctrl.sources["gains"] + f", delay {sig.delay} sample(s) "
                f"({delay.info['method']}); the twin's controller believes the twin (no "
                "cylinder/valve beliefs of the start rig copied)"}
    if start.controller_cylinder is not None or start.controller_valve is not None:
        findings.details["controller"]["start_beliefs_dropped"] = True
    run = logged_run(sig, ctrl, trajectory)
    # 5. optional: the linear mechanics again by instrumental variables
    if settings.instrumental_variables:
        twin = refit_by_instrumental_variables(sig, keep, start, twin, mech, run, groups,
                                               settings, seed=seed, findings=findings)
    # 6. mass and bulk modulus by simulation error
    refined = [k for k, g in (("mass_kg", "mass"), ("bulk_modulus_Pa", "bulk_modulus"))
               if g in groups]
    if settings.refine and refined:
        twin = refine_twin(sig, keep, twin, refined, findings,
                           window_s=settings.refine_window_s,
                           min_speed=settings.refine_min_speed_m_per_s)
    findings.details["identify_s"] = time.perf_counter() - t_start
    # 7. validation: open-loop replay of the command, closed-loop replay of the reference
    validation, traces = {}, {}
    if validate:
        validation, traces = validate_twin(sig, keep, mech.force, mech.acceleration, twin, run,
                                           window_s=settings.window_s, seed=seed)
        findings.details["validate_s"] = (time.perf_counter() - t_start
                                          - findings.details["identify_s"])
    return IdentificationResult(rig=twin.replace(provenance=provenance(findings, sig.file)),
                                estimates=findings.estimates, assumed=findings.assumed,
                                validation=validation, details=findings.details, traces=traces)


def _sensors(sig: Any, start: RigConfig, groups: set[str], findings: Findings
             ) -> SensorParams:
    """The twin's sensors: the start's, with the noise measured from the log when free."""
    s = start.sensors
    keep_fields = ("position_quantum_m", "pressure_quantum_Pa", "pressure_filter_rad_per_s",
                   "position_filter_rad_per_s", "velocity_filter_rad_per_s")
    for f in keep_fields:
        findings.assumed[f] = "sensor setting of the start rig (not in a log)"
    if "sensor_noise" not in groups:
        findings.assumed["position_noise_m"] = findings.assumed["pressure_noise_Pa"] = \
            "given (not free)"
        return s
    noise = measure_noise(sig, start.cylinder)
    findings.details["sensor_noise"] = noise
    used = {}
    for name, unit in (("position_noise_m", "m"), ("pressure_noise_Pa", "Pa")):
        given, raw, std = getattr(s, name), noise["raw"][name], noise["std"][name]
        agrees = abs(raw - given) <= std  # the start's value, unless the log says otherwise
        used[name] = given if agrees else noise[name]
        note = (f"measured {raw:.3g} {unit}: agrees with the start's {given:.3g} {unit} "
                "within its σ, kept" if agrees else
                f"measured {raw:.3g} {unit} (two significant figures)")
        findings.estimates[name] = entry(used[name], std, given, unit,
                                         "log: " + noise["method"] + " "
                                         f"({noise['band_Hz'][0]:.4g}–"
                                         f"{noise['band_Hz'][1]:.4g} Hz)", note=note)
    return replace(s, **used)


def _check(start: Any, settings: Any, controller: Any) -> None:
    if not isinstance(start, RigConfig):
        raise ParameterError("start", f"expected RigConfig, got {type(start).__name__}")
    if not isinstance(start.friction, LuGreFriction | StribeckFriction):
        raise ParameterError("start.friction", "identification supports LuGreFriction and "
                                               f"StribeckFriction, got "
                                               f"{type(start.friction).__name__}")
    if not isinstance(settings, IdentifySettings):
        raise ParameterError("settings", f"expected IdentifySettings, got "
                                         f"{type(settings).__name__}")
    if controller is None or isinstance(controller, CascadeGains):
        return
    if not isinstance(controller, Mapping):
        raise ParameterError("controller", f"expected CascadeGains or a dict of its fields, "
                                           f"got {type(controller).__name__}")
    known = {f.name for f in dataclasses.fields(CascadeGains)}
    unknown = sorted(set(controller) - known)
    if unknown:
        raise ParameterError("controller", f"unknown CascadeGains field {unknown[0]!r}")
    CascadeGains().with_(**dict(controller))  # names a bad value
