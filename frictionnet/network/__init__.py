"""Training friction networks (any `frictionnet.estimators.NetSpec`) with PyTorch.

Public API: `FrictionNet` (torch module of a spec, normalisation as buffers, physical units
in and out, `to_flat` / `from_flat` in the spec's flat layout), `Normaliser`,
`FrictionDataModule` (held-out time block, normalisation fitted on training data, full batch
by default), `FrictionLightningModule` (SGD + momentum, chunked manual optimisation),
`PaperStoppingRule` (target error or iteration limit), `TrainConfig` (every setting of a
run) and `train_network` returning a `TrainResult` (held-out scores by
`frictionnet.selection.score_prediction`). Optimizers: the paper's SGD (Lightning), L-BFGS
and Levenberg–Marquardt.
Importing this package imports torch and Lightning; the exported estimator does not.
"""

from __future__ import annotations

from ._lightning import FrictionDataModule, FrictionLightningModule, PaperStoppingRule
from ._model import FrictionNet, Normaliser, closed_form_supported
from ._train import OPTIMIZERS, TrainConfig, TrainResult, train_network

__all__ = ["FrictionNet", "Normaliser", "FrictionDataModule", "FrictionLightningModule",
           "PaperStoppingRule", "TrainConfig", "TrainResult", "train_network", "OPTIMIZERS",
           "closed_form_supported"]
