"""frictionnet — learn the friction of hydraulic actuators from logs, compensate it in closed loop.

Data flows one way, one subpackage per stage::

    log ──► data (patterns) ──► network (training) ──► estimator (weights) ──►
        control (cascade controller) ──► rig (simulated plant) ──► evaluation (report)

The public names below are imported lazily: ``import frictionnet`` is cheap, and importing
the controller (`frictionnet.control`) or the exported estimator (`frictionnet.estimator`)
never imports torch, numba or pandas — they can run inside a NumPy-only real-time loop.
"""

from __future__ import annotations

import importlib
from typing import Any

from ._version import __version__

# public name -> module that defines it
_EXPORTS = {
    # parameters, trajectories, errors
    "CylinderParams": ".params",
    "ValveParams": ".params",
    "Trajectory": ".trajectory",
    "paper_trajectory": ".trajectory",
    "excitation_trajectory": ".trajectory",
    "SampledTrajectory": ".trajectory",
    "read_reference_csv": ".trajectory",
    "reference_trajectory": ".trajectory",
    "InputError": ".errors",
    "ParameterError": ".errors",
    # log -> patterns
    "read_log": ".data",
    "make_patterns": ".data",
    "prepare": ".data",
    "read_patterns": ".data",
    # parametric baselines
    "CoulombViscousBaseline": ".baselines",
    "StribeckBaseline": ".baselines",
    # network and training
    "FrictionNet": ".network",
    "train_network": ".network",
    # exported estimator (NumPy only)
    "NetworkEstimator": ".estimator",
    # controller (NumPy only)
    "CascadeController": ".control",
    "CascadeGains": ".control",
    "OracleEstimator": ".control",
    "stability_report": ".control",
    # simulated rig
    "simulate": ".rig",
    "LuGreFriction": ".rig",
    "StribeckFriction": ".rig",
    "SensorParams": ".rig",
    "SimulationLog": ".rig",
    # rig file (one actuator, its sensors and its controller)
    "RigConfig": ".rig",
    "load_rig": ".rig",
    "save_rig": ".rig",
    "paper_rig": ".rig",
    # evaluation
    "ExperimentSettings": ".evaluation",
    "evaluate": ".evaluation",
    "run_comparison": ".evaluation",
    "run_demo": ".pipeline",
}

__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'frictionnet' has no attribute {name!r}")
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)

