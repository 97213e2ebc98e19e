"""frictionnet — learn the friction of hydraulic actuators from logs, compensate it in closed loop.

Data flows one way, one subpackage per stage::

    log ──► data (patterns) ──► network (training) ──► estimator (weights) ──►
        control (cascade controller) ──► rig (simulated plant) ──► evaluation (report)
    log ──► identification (a twin rig, RigConfig) ──► rig / evaluation

with `selection` (which friction model to trust on data it never saw) beside training.

The public names below are imported lazily: ``import frictionnet`` is cheap, and importing
the controller (`frictionnet.control`) or the estimators (`frictionnet.estimators`)
never imports torch, numba or pandas — they can run inside a NumPy-only real-time loop.
"""

from __future__ import annotations

from ._lazy import lazy_exports as _lazy_exports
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
    # friction estimators (NumPy only): network spec, network, oracle, parametric baselines
    "NetSpec": ".estimators",
    "NetworkEstimator": ".estimators",
    "OracleEstimator": ".estimators",
    "load_estimator": ".estimators",
    "CoulombViscousBaseline": ".estimators",
    "AsymmetricCoulombBaseline": ".estimators",
    "StribeckBaseline": ".estimators",
    "LuGreStaticBaseline": ".estimators",
    # network and training
    "FrictionNet": ".network",
    "train_network": ".network",
    "TrainConfig": ".network",
    # controller (NumPy only)
    "CascadeController": ".control",
    "CascadeGains": ".control",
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
    # identification: one log -> a twin rig
    "identify": ".identification",
    "IdentifySettings": ".identification",
    "IdentificationResult": ".identification",
    # evaluation
    "ExperimentSettings": ".evaluation",
    "evaluate": ".evaluation",
    "run_comparison": ".evaluation",
    # model comparison and selection
    "compare_models": ".selection",
    "score_prediction": ".selection",
    "run_demo": ".pipeline",
}

__all__ = ["__version__", *_EXPORTS]


__getattr__, __dir__ = _lazy_exports(__name__, _EXPORTS, eager=("__version__",))
