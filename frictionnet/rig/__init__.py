"""The simulated hydraulic rig (SPEC §2): plant, friction, sensors and a closed-loop runner.

Public API
----------
simulate
    Run a controller in closed loop on the simulated rig; returns a `SimulationLog`. A
    controller with ``kernel_spec()`` (`frictionnet.control.KernelSpec`) runs in one compiled
    kernel, any other one in the Python loop, with bit-identical results; the valve may have
    spool dynamics (`frictionnet.params.ValveParams.spool_order`) and the loop a computation
    delay of whole samples (``delay_samples``).
SimulationLog, read_log_file
    A run's samples (DataFrame) and metadata; written as ``LOG.csv`` + ``LOG.json``.
LuGreFriction, StribeckFriction, FrictionModel
    The rig's friction models and the small interface a user-written model follows (a
    numba-compiled ``rhs(v, z, f_applied, params)`` plus ``params_array()``/``to_dict()``;
    see `frictionnet.rig._friction` for a worked example).
SensorParams
    Sensor noise, quantisation and filters.
RigConfig, Provenance, load_rig, save_rig, paper_rig, rig_from_dict
    The rig file (TOML): one actuator, its sensors, its controller and where the values
    come from (`frictionnet.rig._rigfile` documents the layout).
LOG_COLUMNS
    Log column names and their SI units.
identify, IdentificationResult
    Estimate a rig's parameters (a digital twin) from one logged run, with standard
    deviations and an open- and closed-loop validation.
replay_open_loop
    Replay a logged valve opening on the plant over short windows (twin validation).

Examples
--------
>>> from frictionnet.control import CascadeController
>>> from frictionnet.trajectory import paper_trajectory
>>> traj = paper_trajectory()
>>> log = simulate(CascadeController(traj), traj, seed=1)        # doctest: +SKIP
>>> log.write("run.csv")                                          # doctest: +SKIP
"""

from __future__ import annotations

from ._config import FRICTION_MODELS, Provenance, RigConfig, paper_rig
from ._friction import FrictionModel, LuGreFriction, StribeckFriction
from ._identify import FREE_GROUPS, IdentificationResult, identify
from ._identify_plot import plot_identification
from ._log import LOG_COLUMNS, SimulationLog, read_log_file
from ._replay import replay_open_loop
from ._rigfile import load_rig, rig_from_dict, save_rig
from ._runner import simulate
from ._sensors import SensorParams

__all__ = [
    "simulate",
    "SimulationLog",
    "read_log_file",
    "LuGreFriction",
    "StribeckFriction",
    "FrictionModel",
    "SensorParams",
    "LOG_COLUMNS",
    "identify",
    "FREE_GROUPS",
    "IdentificationResult",
    "plot_identification",
    "replay_open_loop",
    "RigConfig",
    "Provenance",
    "load_rig",
    "save_rig",
    "paper_rig",
    "rig_from_dict",
    "FRICTION_MODELS",
]
