"""Friction estimators: one home for everything that turns measurements into F̂A [N].

- `NetSpec`, `network_forward`, `scalar_forward`: the single description of a friction
  network, its flat weight layout and its one forward pass (docs/SPEC.md §6); the inputs a
  network may read (`INPUT_NAMES`, their units `INPUT_UNITS`; the paper's `PAPER_INPUTS`)
  and its activations (`ACTIVATIONS`).
- `FrictionEstimator` (protocol), `EstimatorBase`: what the controller needs from an
  estimator — ``inputs``, ``estimate(force_N, velocity_m_per_s)``, ``estimate_inputs``,
  ``estimate_vector``, ``estimate_array``.
- `OracleEstimator`: the simulator's true friction (upper bound of compensation).
- `NetworkEstimator`, `TABLE1`: a trained network as NumPy arrays; its weights file
  (``"format"`` `WEIGHTS_FORMAT`).
- `CoulombViscousBaseline`, `AsymmetricCoulombBaseline`, `StribeckBaseline`,
  `LuGreStaticBaseline` (one base class, `ParametricBaseline`): the parametric baselines,
  scikit-learn style — settings in ``__init__``, ``fit(X, y)`` by least squares, fitted
  values with a trailing underscore (``params_``, ``std_``, …), ``predict``, ``score`` (R²),
  ``rms_error`` [N]; ``save`` writes a parametric estimator file (``"format"``
  `ESTIMATOR_FORMAT`); `BASELINE_FAMILIES` maps family names to classes,
  `baseline_from_dict` rebuilds one from its file, `auto_decimation` is the IDIM-LS factor.
- `RegressorMixin`, `input_columns`, `r2_score`, `root_mean_square`: that scikit-learn
  contract and the two scores behind it.
- `load_estimator`: read any estimator file (network weights or parametric), dispatching
  on its content.
- `training_domain`, `domain_of`: what an estimator was fitted on (moving mass, how the force
  was measured, the range of every signal), read from any estimator / recorded when fitting.
- `export_weights`, `to_c_header`, `to_table`: portable forms of a network
  (`EXPORT_FORMATS`); `baseline_c_header`: a fitted baseline's curve as a C header.

Importing this package loads NumPy and the standard library only (never torch, numba,
pandas or scipy; the fits import scipy when they run). The less-used modules are imported
lazily, on first access.
"""

from __future__ import annotations

import importlib
from typing import Any

from ._base import PAPER_INPUTS, EstimatorBase, FrictionEstimator
from ._netspec import (
    ACTIVATIONS,
    INPUT_NAMES,
    INPUT_UNITS,
    NetSpec,
    network_forward,
    scalar_forward,
)
from ._oracle import OracleEstimator
from ._sklearn import RegressorMixin, input_columns, r2_score, root_mean_square

# public name -> private module defining it (imported on first access)
_LAZY = {
    "NetworkEstimator": "._network",
    "TABLE1": "._network",
    "WEIGHTS_FORMAT": "._network",
    "ParametricBaseline": "._parametric",
    "ESTIMATOR_FORMAT": "._parametric",
    "auto_decimation": "._parametric",
    "CoulombViscousBaseline": "._baselines",
    "AsymmetricCoulombBaseline": "._baselines",
    "StribeckBaseline": "._baselines",
    "LuGreStaticBaseline": "._baselines",
    "BASELINE_FAMILIES": "._baselines",
    "baseline_from_dict": "._baselines",
    "load_estimator": "._load",
    "training_domain": "._domain",
    "domain_of": "._domain",
    "EXPORT_FORMATS": "._export",
    "export_weights": "._export",
    "to_c_header": "._export",
    "to_table": "._export",
    "baseline_c_header": "._export_parametric",
}

__all__ = ["NetSpec", "INPUT_NAMES", "INPUT_UNITS", "ACTIVATIONS", "PAPER_INPUTS",
           "network_forward", "scalar_forward", "FrictionEstimator", "EstimatorBase",
           "OracleEstimator", "RegressorMixin", "input_columns", "r2_score",
           "root_mean_square", *_LAZY]


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'frictionnet.estimators' has no attribute {name!r}")
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
