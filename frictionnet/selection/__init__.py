"""Model comparison and selection: which friction model to trust on data it never saw.

- `score_prediction`: the held-out / validation scores of a friction estimate (RMS error [N],
  relative error, R², extrapolation fraction, RMS against the true friction), the one
  definition used by training, `compare_models` and ``fit-baseline``.
- `holdout_split`, `inner_split`, `blocked_folds`, `correlation_rows`: time blocks of
  time-ordered patterns (the held-out end; `INNER_BLOCKS` inner validation blocks spread
  across the training part, with a gap of the noise correlation length).
- `extrapolation_report`, `extrapolation_fraction`, `extrapolation_flagged`,
  `extrapolation_warning`: how much of a block lies outside the training range, how far,
  and how much error lies there; flagged above 5 % of the samples
  (`EXTRAPOLATION_WARNING_FRACTION`), 10 % of the squared error
  (`EXTRAPOLATION_WARNING_ERROR_SHARE`) or 0.25 range widths beyond
  (`EXTRAPOLATION_WARNING_DISTANCE`).
- `MODEL_FAMILIES`, `DEFAULT_MODELS`, `ModelFamily`: the registry of model families.
- `compare_models` → `ComparisonResult` (one `ModelResult` per model): every family fitted on
  the same patterns, restarts chosen on the inner rows, each scored on the held-out block;
  the choice (`SELECTION_RULE`, `SELECTION_MARGIN`) penalises extrapolating and non-physical
  models and says why; leaderboard, Markdown report, figure, the selected model's file.

Importing this package does not import torch; networks are trained (through
`frictionnet.network`) only when `compare_models` fits one.
"""

from __future__ import annotations

from ._compare import compare_models
from ._families import DEFAULT_MODELS, MODEL_FAMILIES, ModelFamily
from ._policy import SELECTION_MARGIN, SELECTION_RULE
from ._results import ComparisonResult, ModelResult
from ._scoring import score_prediction
from ._splits import (
    EXTRAPOLATION_WARNING_DISTANCE,
    EXTRAPOLATION_WARNING_ERROR_SHARE,
    EXTRAPOLATION_WARNING_FRACTION,
    INNER_BLOCKS,
    blocked_folds,
    correlation_rows,
    extrapolation_flagged,
    extrapolation_fraction,
    extrapolation_report,
    extrapolation_warning,
    holdout_split,
    inner_split,
)

__all__ = [
    "DEFAULT_MODELS",
    "EXTRAPOLATION_WARNING_DISTANCE",
    "EXTRAPOLATION_WARNING_ERROR_SHARE",
    "EXTRAPOLATION_WARNING_FRACTION",
    "INNER_BLOCKS",
    "MODEL_FAMILIES",
    "SELECTION_MARGIN",
    "SELECTION_RULE",
    "ComparisonResult",
    "ModelFamily",
    "ModelResult",
    "blocked_folds",
    "compare_models",
    "correlation_rows",
    "extrapolation_flagged",
    "extrapolation_fraction",
    "extrapolation_report",
    "extrapolation_warning",
    "holdout_split",
    "inner_split",
    "score_prediction",
]
