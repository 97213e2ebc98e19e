"""Training the 2-4-1 friction network (Eq. 12) with PyTorch Lightning.

Public API: `FrictionNet` (torch module, normalisation as buffers, physical units in and out),
`Normaliser`, `FrictionDataModule` (held-out time block, normalisation fitted on training
data, full batch by default), `FrictionLightningModule` (SGD + momentum, chunked manual
optimisation), `PaperStoppingRule` (target error or iteration limit) and `train_network`
returning a `TrainResult`. Importing this package imports torch and Lightning; the exported
estimator (`frictionnet.estimator`) does not.
"""

from __future__ import annotations

from ._lightning import FrictionDataModule, FrictionLightningModule, PaperStoppingRule
from ._model import FrictionNet, Normaliser
from ._train import TrainResult, train_network

__all__ = ["FrictionNet", "Normaliser", "FrictionDataModule", "FrictionLightningModule",
           "PaperStoppingRule", "TrainResult", "train_network"]
