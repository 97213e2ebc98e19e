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

Importing this package imports neither torch nor Lightning: they load with the first name that
needs them (the exported estimator never does).
"""

from __future__ import annotations

from .._lazy import lazy_exports as _lazy_exports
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

# the torch and Lightning parts load on first use: the configuration is plain Python
_LAZY = {"FrictionDataModule": "._lightning", "FrictionLightningModule": "._lightning",
         "PaperStoppingRule": "._lightning", "FrictionNet": "._model", "Normaliser": "._model",
         "closed_form_supported": "._model", "NetworkRegressor": "._regressor",
         "TrainResult": "._train", "train_network": "._train"}

__all__ = ["FrictionNet", "Normaliser", "FrictionDataModule", "FrictionLightningModule",
           "PaperStoppingRule", "TrainConfig", "OptimizerConfig", "StoppingConfig",
           "ValidationConfig", "LoggingConfig", "ComputeConfig", "TrainResult",
           "train_network", "NetworkRegressor", "OPTIMIZERS", "DEFAULT_ITERATIONS",
           "closed_form_supported"]

__getattr__, __dir__ = _lazy_exports(__name__, _LAZY, eager=tuple(__all__))
