"""Closed-loop runner of the simulated rig: `simulate`."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from .._version import __version__
from ..control import LAW_PARAMS
from ..errors import InputError, ParameterError
from ..params import finite_number, positive_number
from ..trajectory import Trajectory
from ._config import RigConfig
from ._log import LOG_COLUMNS, LOG_FORMAT, LOG_FORMAT_VERSION, SimulationLog
from ._loop import OUT_COLUMNS, _record, _sense, _valve_opening
from ._plant import HYDRAULICS, SQRT_LINEAR_BELOW_PA, STATE_SIZE, plant_params
from ._sensors import SENSOR_STATE_SIZE

__all__ = ["simulate", "MAX_SUBSTEP_S", "STROKE_FRACTION"]

#: Default sub-steps are chosen so that the RK4 step is at most this long [s].
MAX_SUBSTEP_S = 1e-4
#: Initial position and trajectory must stay within this fraction of v/(2A).
STROKE_FRACTION = 0.9
#: The run stops with an error when the true |y| reaches this fraction of v/(2A).
_CRASH_FRACTION = 0.97

def simulate(
    rig: RigConfig,
    trajectory: Trajectory,
    *,
    controller: Any = None,
    estimator: Any = None,
    seed: int = 0,
    duration_s: float | None = None,
    y0_m: float | None = None,
    substeps: int | None = None,
    hydraulics: str = "two-chamber",
    fast: bool | None = None,
) -> SimulationLog:
    """Run the simulated rig in closed loop with a controller and log every control period.

    Each control period ts (``rig.gains.ts_s``) the rig samples its true state (adding sensor
    noise, see `SensorParams`), gives the controller its position, velocity and filtered load
    pressure, holds the returned command uc (zero-order hold) through the valve card
    (saturation ±u_max, dead zone; optionally a spool lag and the rig's computation delay)
    and integrates the plant with ``substeps`` fixed RK4 steps.

    Parameters
    ----------
    rig : RigConfig
        The rig: true cylinder, valve (``spool_order`` 0: ideal, the paper's; 1 or 2: the
        flow sees the spool position, see `frictionnet.rig._plant`), friction (LuGre,
        Stribeck or your own `FrictionModel`), sensors, the controller's gains and beliefs,
        and the computation delay ``delay_samples`` (the command computed at sample k
        reaches the valve at k + N; the valve gets 0 V before that).
    trajectory : Trajectory
        Desired trajectory: sets the duration, the initial position and the ``yd`` column.
    controller : object, optional
        Default: ``rig.controller(trajectory, estimator)``, the cascade controller with the
        rig's gains and believed parameters. Otherwise anything with ``reset()`` and
        ``step(t_s, y_m, v_m_per_s, p_delta_Pa)`` returning a `ControlOutput` (fields
        ``u_V``, ``uc_V``, ``fault``) or a float (taken as uc [V]), running at ts. If the
        controller, or its ``estimator``, has ``observe_truth(friction_N)`` it is called
        every period with the true friction force just before ``step``. A controller whose
        ``kernel_spec()`` returns a `frictionnet.control.KernelSpec` (`CascadeController`
        without estimator, with the oracle, or with a network estimator of any `NetSpec`)
        runs in the compiled kernel, which compiles the same law; anything else runs the
        loop in Python, calling ``step`` (identical results, slower).
    estimator : FrictionEstimator, optional
        The default controller's friction feed-forward (a `NetworkEstimator`, a baseline,
        `OracleEstimator`); not with ``controller``.
    seed : int
        Seed of the sensor noise (``numpy.random.default_rng``).
    duration_s : float, optional
        Length of the run [s]; default the trajectory's duration. The log holds
        round(duration/ts) + 1 samples, t = 0 … duration.
    y0_m : float, optional
        Initial position [m]; default the trajectory's start. The piston starts at rest with
        pa + pb = ps + p0 and pΔ balancing the load force.
    substeps : int, optional
        RK4 steps per control period; default ⌈ts/0.1 ms⌉ (10 at ts = 1 ms).
    hydraulics : {"two-chamber", "load-pressure"}
        Chamber model (see `frictionnet.rig._plant`).
    fast : bool, optional
        None (default): use the compiled closed-loop kernel when the controller offers a
        ``kernel_spec()``, else the Python loop. False forces the Python loop; True requires
        the kernel.

    Returns
    -------
    SimulationLog

    Raises
    ------
    ParameterError
        A bad setting; the message names it.
    InputError
        The piston left the stroke or the state diverged (unstable gains or parameters).

    Examples
    --------
    >>> from frictionnet.rig import paper_rig
    >>> from frictionnet.trajectory import paper_trajectory
    >>> log = simulate(paper_rig(), paper_trajectory(), seed=1)       # doctest: +SKIP
    """
    if not isinstance(rig, RigConfig):
        raise ParameterError("rig", f"expected RigConfig, got {type(rig).__name__}")
    if controller is None:
        controller = rig.controller(trajectory, estimator)
    elif estimator is not None:
        raise ParameterError("estimator", "give the estimator to the controller, or let "
                                          "simulate build it (controller=None)")
    cylinder, valve, friction, sensors = rig.cylinder, rig.valve, rig.friction, rig.sensors
    ts_s = rig.gains.ts_s
    delay_samples = rig.delay_samples
    n_sub = _substeps(substeps, ts_s)
    if hydraulics not in HYDRAULICS:
        raise ParameterError("hydraulics", f"expected one of {sorted(HYDRAULICS)}, "
                                           f"got {hydraulics!r}")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ParameterError("seed", f"must be a non-negative integer, got {seed!r}")
    if not callable(getattr(controller, "step", None)):
        raise ParameterError("controller", "must have step(t_s, y_m, v_m_per_s, p_delta_Pa)")
    stroke = STROKE_FRACTION * cylinder.singular_position_m
    yd0 = float(trajectory(0.0)[0])
    y0 = yd0 if y0_m is None else finite_number("y0_m", y0_m)
    if not abs(y0) < stroke:
        raise ParameterError("y0_m", f"initial position {y0} m outside the usable stroke "
                                     f"±{stroke:.4g} m ({STROKE_FRACTION}·v/(2A))")
    duration = trajectory.duration_s if duration_s is None else positive_number(
        "duration_s", duration_s)
    n = int(round(duration / ts_s)) + 1
    t = np.arange(n) * ts_s
    yd, vd, ad = trajectory.sample(t)
    if not np.all(np.isfinite(yd)):
        raise ParameterError("trajectory", "desired position is not finite")
    if np.max(np.abs(yd)) >= stroke:
        raise ParameterError("trajectory", f"reaches |y| = {np.max(np.abs(yd)):.4g} m, outside"
                                           f" the usable stroke ±{stroke:.4g} m")
    spec_fn = getattr(controller, "kernel_spec", None) if fast is not False else None
    spec = spec_fn() if callable(spec_fn) else None
    if fast and spec is None:
        raise ParameterError("fast", "the compiled kernel needs a controller whose "
                                     "kernel_spec() describes it (a CascadeController without "
                                     "estimator, with the oracle or a network estimator)")
    _check_controller(controller, spec, trajectory, ts_s)

    pp = plant_params(cylinder, hydraulics, valve, ts_s / n_sub, friction=friction)
    fp = np.ascontiguousarray(friction.params_array(), dtype=np.float64)
    p_mid = 0.5 * (cylinder.supply_pressure_Pa + cylinder.return_pressure_Pa)
    dp0 = cylinder.load_force_N / cylinder.area_m2
    x = np.zeros(STATE_SIZE)
    x[:4] = (y0, 0.0, p_mid + 0.5 * dp0, p_mid - 0.5 * dp0)
    noise = sensors._noise(n, int(seed))
    sp = sensors._config(ts_s)
    y_limit = _CRASH_FRACTION * cylinder.singular_position_m
    plant = (n_sub, ts_s / n_sub, pp, friction.rhs, fp, y_limit)
    card = (float(valve.ce_V), float(valve.cd_V), float(valve.u_max_V))
    if spec is not None:
        ref = np.ascontiguousarray(np.column_stack((yd, vd, ad)))
        out, bad = _run_compiled(spec, ref, x, noise, sp, plant, card, delay_samples, n)
    else:
        out, bad = _run_python(controller, x, noise, sp, plant, card, delay_samples, ts_s, n)
    if bad >= 0:
        raise InputError(f"simulation: the piston left the stroke (|y| ≥ {y_limit:.3g} m) or "
                         f"the state diverged at t = {bad * ts_s:.4g} s; check the controller "
                         f"gains and the rig parameters")

    out[OUT_COLUMNS.index("t")] = t
    out[OUT_COLUMNS.index("yd")] = yd
    data = dict(zip(OUT_COLUMNS, out, strict=True))
    data["fault"] = data["fault"].astype(np.int64)
    frame = pd.DataFrame(data, columns=list(LOG_COLUMNS), copy=False)
    meta_fn = getattr(controller, "metadata", None)
    controller_meta = meta_fn() if callable(meta_fn) else {"type": type(controller).__name__}
    metadata = {
        "format": LOG_FORMAT,
        "format_version": LOG_FORMAT_VERSION,
        "software_version": __version__,
        "sample_period_s": ts_s,
        "columns": dict(LOG_COLUMNS),
        "rig": {**cylinder.to_dict(), "hydraulics": hydraulics, "integrator": "rk4",
                "substeps": n_sub, "substep_s": ts_s / n_sub,
                "sqrt_linear_below_Pa": SQRT_LINEAR_BELOW_PA, "y0_m": y0,
                "runner": "compiled" if spec is not None else "python",
                "delay_samples": delay_samples},
        "valve": valve.to_dict(),
        "friction": friction.to_dict(),
        "sensors": sensors.to_dict(),
        "controller": controller_meta,
        "trajectory": {"name": getattr(trajectory, "name", type(trajectory).__name__),
                       "t_knots_s": list(trajectory.t_knots_s),
                       "y_knots_m": list(trajectory.y_knots_m),
                       "duration_s": duration},
        "seed": int(seed),
        "n_samples": n,
    }
    if rig.savable:
        metadata["rig_config"] = rig.to_dict()
    return SimulationLog(frame=frame, metadata=metadata)


# -- the two runners ----------------------------------------------------------------------

def _run_compiled(spec: Any, ref: np.ndarray, x: np.ndarray, noise: np.ndarray,
                  sp: np.ndarray, plant: tuple, card: tuple, delay_samples: int,
                  n: int) -> tuple[np.ndarray, int]:
    from ._kernel import kernel

    n_sub, dt, pp, fric, fp, y_limit = plant
    st = np.zeros(SENSOR_STATE_SIZE)
    xin = np.zeros(spec.input_codes.size)
    buf = np.zeros(spec.buffer_size)
    delay = np.zeros(delay_samples)
    out = np.empty((len(OUT_COLUMNS), n))
    bad = kernel()(n, n_sub, dt, pp, fric, fp, x, noise, sp, st, ref, spec.law_params,
                   spec.deadzone, np.array(card), spec.estimator_code, spec.weights,
                   spec.arch, spec.input_codes, xin, buf, delay, y_limit, out)
    return out, int(bad)


def _run_python(controller: Any, x: np.ndarray, noise: np.ndarray, sp: np.ndarray,
                plant: tuple, card: tuple, delay_samples: int, ts_s: float,
                n: int) -> tuple[np.ndarray, int]:
    from ._plant import _FRICTION, plant_period, plant_period_builtin

    n_sub, dt, pp, fric, fp, y_limit = plant
    if pp[_FRICTION] != 0.0:  # a built-in friction model: compiled in, no function argument
        builtin = plant_period_builtin()

        def _plant_period(x, ue, dt, n_sub, pp, fric, fp, y_limit):
            return builtin(x, ue, dt, n_sub, pp, fp, y_limit)
    else:
        _plant_period = plant_period()
    observe = getattr(controller, "observe_truth", None)
    if not callable(observe):
        observe = getattr(getattr(controller, "estimator", None), "observe_truth", None)
    reset = getattr(controller, "reset", None)
    if callable(reset):
        reset()
    step = controller.step
    sp_list = [float(v) for v in sp]
    st = [0.0] * SENSOR_STATE_SIZE
    delay = [0.0] * delay_samples
    noise_rows = noise.tolist()
    out = np.empty((len(OUT_COLUMNS), n))
    ok, acc, fa = _plant_period(x, 0.0, dt, 0, pp, fric, fp, y_limit)
    for k in range(n):
        xs = x.tolist()
        ny, npa, npb = noise_rows[k]
        ym, pam, pbm, yc, vc, p_delta = _sense(k == 0, xs, ny, npa, npb, sp_list, st)
        if observe is not None:
            observe(fa)
        res = step(k * ts_s, yc, vc, p_delta)
        if isinstance(res, float | int | np.floating | np.integer):
            u = uc = float(res)
            fault, f_hat = 0, math.nan
        else:
            u, uc, fault = float(res.u_V), float(res.uc_V), int(res.fault)
            f_hat = float(getattr(res, "friction_estimate_N", math.nan))
        ue = _valve_opening(uc, card, delay, k)
        _record(out, k, ym, pam, pbm, u, uc, fault, xs, acc, fa, f_hat)
        if k + 1 < n:
            ok, acc, fa = _plant_period(x, ue, dt, n_sub, pp, fric, fp, y_limit)
            if not ok:
                return out, k + 1
    return out, -1


# -- validation ---------------------------------------------------------------------------

def _substeps(substeps: int | None, ts_s: float) -> int:
    if substeps is None:
        return max(1, math.ceil(ts_s / MAX_SUBSTEP_S - 1e-9))
    if isinstance(substeps, bool) or not isinstance(substeps, int | np.integer) or substeps < 1:
        raise ParameterError("substeps", f"must be an integer ≥ 1, got {substeps!r}")
    return int(substeps)


def _check_controller(controller: Any, spec: Any, trajectory: Trajectory,
                      ts_s: float) -> None:
    if spec is None:
        spec_fn = getattr(controller, "kernel_spec", None)
        spec = spec_fn() if callable(spec_fn) else None
    if spec is not None:
        if abs(spec.ts_s - ts_s) > 1e-12 * ts_s:
            raise ParameterError("controller", f"its control period {spec.ts_s} s differs "
                                               f"from the rig's ts {ts_s} s (gains.ts_s)")
        if spec.trajectory != trajectory:
            raise ParameterError("trajectory", "differs from the controller's trajectory")
        return
    law = getattr(controller, "law_params", None)
    if law is not None and len(law) == len(LAW_PARAMS):
        ts_ctrl = float(law[LAW_PARAMS.index("ts_s")])
        if abs(ts_ctrl - ts_s) > 1e-12 * ts_s:
            raise ParameterError("controller", f"its control period {ts_ctrl} s differs "
                                               f"from the rig's ts {ts_s} s (gains.ts_s)")
    traj = getattr(controller, "trajectory", None)
    if traj is not None and traj != trajectory:
        raise ParameterError("trajectory", "differs from the controller's trajectory")
