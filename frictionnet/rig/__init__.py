"""The simulated hydraulic rig (SPEC §2): one rig object, the plant, friction, sensors and a
closed-loop runner.

Public API
----------
RigConfig, paper_rig, Provenance
    The rig object: cylinder, valve, friction, sensors, the controller's gains and beliefs,
    the computation delay, and where the values come from. `simulate`, the experiments
    (`frictionnet.evaluation`) and identification (`frictionnet.identification`) take one.
load_rig, save_rig, rig_from_dict
    The rig file (TOML; its layout is docs/SPEC.md §8.9).
simulate
    Run a rig in closed loop along a trajectory; returns a `SimulationLog`. The default
    controller is the rig's cascade controller; one with ``kernel_spec()``
    (`frictionnet.control.KernelSpec`) runs in one compiled kernel, any other one in the
    Python loop, with bit-identical results.
SimulationLog, read_log_file, LOG_COLUMNS
    A run's samples (DataFrame) and metadata; written as ``LOG.csv`` + ``LOG.json``; the
    log column names and their SI units.
LuGreFriction, StribeckFriction, FrictionModel, FRICTION_MODELS
    The rig's friction models and the small interface a user-written model follows (a
    numba-compiled ``rhs(v, z, f_applied, params)`` plus ``params_array()``/``to_dict()``;
    see `FrictionModel` for a worked example).
SensorParams
    Sensor noise, quantisation and filters.
replay_open_loop, spool_mean_opening
    The plant without its controller: a valve opening replayed over short windows, each
    from its own state; the mean opening per period of a valve with spool dynamics.

Examples
--------
>>> from frictionnet.trajectory import paper_trajectory
>>> rig = paper_rig()
>>> log = simulate(rig, paper_trajectory(), seed=1)               # doctest: +SKIP
>>> log.write("run.csv")                                          # doctest: +SKIP
>>> fast = simulate(rig.with_gains(lambda_per_s=30.0, ts_s=5e-4),
...                 paper_trajectory())                           # doctest: +SKIP
"""

from __future__ import annotations

from .._lazy import lazy_exports as _lazy_exports
from ._config import FRICTION_MODELS, Provenance, RigConfig, paper_rig
from ._friction import FrictionModel, LuGreFriction, StribeckFriction
from ._rigfile import load_rig, rig_from_dict, save_rig
from ._sensors import SensorParams

# the simulation, the plant and the logs load on first use (numba, scipy, pandas): reading
# and checking a rig file imports none of them
_LAZY = {"simulate": "._runner", "SimulationLog": "._log", "read_log_file": "._log",
         "LOG_COLUMNS": "._log", "spool_mean_opening": "._plant",
         "replay_open_loop": "._replay"}

__all__ = [
    "simulate",
    "SimulationLog",
    "read_log_file",
    "LuGreFriction",
    "StribeckFriction",
    "FrictionModel",
    "SensorParams",
    "LOG_COLUMNS",
    "replay_open_loop",
    "spool_mean_opening",
    "RigConfig",
    "Provenance",
    "load_rig",
    "save_rig",
    "paper_rig",
    "rig_from_dict",
    "FRICTION_MODELS",
]

__getattr__, __dir__ = _lazy_exports(__name__, _LAZY, eager=tuple(__all__))
