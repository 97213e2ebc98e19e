"""The instrumental-variable re-fit of the mechanics (IDIM-IV): instruments from a noise-free
closed-loop simulation of the twin.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from ..errors import InputError
from ..rig import RigConfig, simulate
from ._mechanics import MechanicsFit, fit_dynamic, viscous_field
from ._result import Findings
from ._settings import IdentifySettings
from ._signals import Signals
from ._validate import LoggedRun

__all__ = ["refit_by_instrumental_variables"]


def refit_by_instrumental_variables(sig: Signals, keep: np.ndarray, start: RigConfig,
                                    twin: RigConfig, mech: MechanicsFit, run: LoggedRun | None,
                                    groups: set[str], settings: IdentifySettings, *, seed: int,
                                    findings: Findings) -> RigConfig:
    """Re-solve M, the viscous coefficient and the offset (Stribeck levels held) by IV.

    Each iteration simulates the twin in closed loop without sensor noise (the logged
    reference and controller), computes the regressors from the simulated position as
    instruments and solves θ = (Zᵀ X)⁻¹ Zᵀ y. The IV solution must stay within 3σ of the
    least-squares one; otherwise (or when the simulation fails) the least-squares twin is
    kept. Records ``details["instrumental_variables"]`` and updates the estimates.

    Returns
    -------
    RigConfig
        The twin with the IV values, or ``twin`` unchanged.
    """
    mv, ms = mech.values, mech.std
    viscous = viscous_field(start.friction)
    lin_free = [k for k in ("mass_kg", viscous, "load_force_N") if k in mv]
    if settings.iv_iterations == 0 or not lin_free or run is None:
        return twin
    quiet = dataclasses.replace(start.sensors, position_noise_m=0.0, pressure_noise_Pa=0.0)
    levels = (np.array([mv["coulomb_N"], mv["static_N"], mv["stribeck_velocity_m_per_s"]])
              if "friction" in groups else None)
    history: list[dict[str, float]] = []
    iv_val = {k: float(mv[k]) for k in lin_free}
    iv_std = {k: float(ms[k]) for k in lin_free}
    cyl_i, fric_i = twin.cylinder, twin.friction
    failed = ""
    for _ in range(settings.iv_iterations):
        plant = twin.replace(cylinder=cyl_i, friction=fric_i, sensors=quiet)
        try:
            log = simulate(run.on(plant, sig), run.trajectory, seed=seed,
                           duration_s=float(sig.t[-1] - sig.t[0]), y0_m=float(sig.y[0]))
        except InputError as exc:
            failed = f"simulation failed: {exc}"
            break
        y_sim = log.frame["y"].to_numpy()
        if y_sim.size < sig.t.size:
            failed = "the simulation is shorter than the log"
            break
        iv = fit_dynamic(sig, keep, start.cylinder, start.friction,
                         cutoff_hz=settings.friction_cutoff_hz,
                         state_cutoff_hz=settings.state_cutoff_hz, levels=levels,
                         instrument_y=y_sim[: sig.t.size], **mech.fit_kw)
        # weak instruments (short logs) can throw the IV solution far off: it must stay
        # within 3σ of the least-squares one (and the mass positive)
        far = [k for k in lin_free if not abs(iv["values"][k] - mv[k]) <= 3.0 * ms[k]]
        if far or iv["values"].get("mass_kg", 1.0) <= 0:
            failed = "IV solution more than 3σ from least squares in " + ", ".join(
                far or ["mass_kg"])
            break
        for k in lin_free:
            iv_val[k] = float(iv["values"][k])
            iv_std[k] = max(float(ms[k]), float(iv["std"][k]))
        history.append(dict(iv_val))
        cyl_i = dataclasses.replace(cyl_i, **{k: iv_val[k] for k in ("mass_kg", "load_force_N")
                                              if k in iv_val})
        if viscous in iv_val:
            fric_i = dataclasses.replace(fric_i, **{viscous: max(iv_val[viscous], 0.0)})
    if failed:
        findings.details["instrumental_variables"] = {
            "rejected": failed + "; the least-squares estimates are kept", "iterations": history}
        return twin
    for k in lin_free:
        e: dict[str, Any] = findings.estimates[k]
        e["value"], e["std"] = iv_val[k], iv_std[k]
        e["source"] += ("; IDIM-IV (instruments from a noise-free closed-loop simulation of "
                        "the twin)")
    findings.details["instrumental_variables"] = {"iterations": history}
    return twin.replace(cylinder=cyl_i, friction=fric_i)
