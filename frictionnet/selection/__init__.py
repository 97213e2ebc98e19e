"""Model comparison and selection: which friction model to trust on data it never saw.

- `score_prediction`: the held-out / validation scores of a friction estimate (RMS error [N],
  relative error, R², extrapolation fraction, RMS against the true friction), the one
  definition used by training, `compare_models` and ``fit-baseline``.
- `holdout_split`, `blocked_folds`, `extrapolation_fraction`, `extrapolation_warning`: time
  blocks of time-ordered patterns and the extrapolation rule (a warning above
  `EXTRAPOLATION_WARNING_FRACTION`, 5 %).
- `MODEL_FAMILIES`, `DEFAULT_MODELS`, `ModelFamily`: the registry of model families.
- `compare_models` → `ComparisonResult` (one `ModelResult` per model): every family fitted on
  the same patterns, restarts and the model chosen on an inner block, each scored on the
  held-out block; leaderboard, Markdown report, figure, the selected model's file.

Importing this package does not import torch; networks are trained (through
`frictionnet.network`) only when `compare_models` fits one.
"""

from __future__ import annotations

from ._compare import compare_models
from ._families import DEFAULT_MODELS, MODEL_FAMILIES, ModelFamily
from ._results import ComparisonResult, ModelResult
from ._scoring import score_prediction
from ._splits import (
    EXTRAPOLATION_WARNING_FRACTION,
    blocked_folds,
    extrapolation_fraction,
    extrapolation_warning,
    holdout_split,
)

__all__ = [
    "DEFAULT_MODELS",
    "EXTRAPOLATION_WARNING_FRACTION",
    "MODEL_FAMILIES",
    "ComparisonResult",
    "ModelFamily",
    "ModelResult",
    "blocked_folds",
    "compare_models",
    "extrapolation_fraction",
    "extrapolation_warning",
    "holdout_split",
    "score_prediction",
]
