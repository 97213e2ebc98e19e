"""Training friction networks (any `frictionnet.estimators.NetSpec`) with PyTorch.

- `NetworkRegressor`: scikit-learn style, ``fit(X, y)`` in memory (writes nothing), the NumPy
  `NetworkEstimator` as ``estimator_``; ``predict``, ``score`` (R²), ``rms_error`` [N].
- `train_network` → `TrainResult`: the same fit on the patterns' training part, scored on the
  held-out last block, written to a run folder (weights, plots, summary, TensorBoard).
- `TrainConfig` and its groups `OptimizerConfig`, `StoppingConfig`, `ValidationConfig`,
  `LoggingConfig`, `ComputeConfig`: how a network is trained (the paper's rule by default).
- The pieces: `FrictionNet` (torch module, normalisation as buffers, physical units in and
  out), `Normaliser`, `FrictionDataModule`, `FrictionLightningModule` (chunked manual SGD +
  momentum), `PaperStoppingRule`. Optimizers: the paper's SGD (Lightning), L-BFGS and
  Levenberg–Marquardt.

Importing this package imports torch and Lightning; the exported estimator does not.
"""

from __future__ import annotations

from ._config import (
    DEFAULT_ITERATIONS,
    OPTIMIZERS,
    ComputeConfig,
    LoggingConfig,
    OptimizerConfig,
    StoppingConfig,
    TrainConfig,
    ValidationConfig,
)
from ._lightning import FrictionDataModule, FrictionLightningModule, PaperStoppingRule
from ._model import FrictionNet, Normaliser, closed_form_supported
from ._regressor import NetworkRegressor
from ._train import TrainResult, train_network

__all__ = ["FrictionNet", "Normaliser", "FrictionDataModule", "FrictionLightningModule",
           "PaperStoppingRule", "TrainConfig", "OptimizerConfig", "StoppingConfig",
           "ValidationConfig", "LoggingConfig", "ComputeConfig", "TrainResult",
           "train_network", "NetworkRegressor", "OPTIMIZERS", "DEFAULT_ITERATIONS",
           "closed_form_supported"]
