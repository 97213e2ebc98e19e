"""Logs → friction training patterns (SPEC §5, §8).

Read a log (CSV, any column names and units, mapped to canonical SI columns), validate it,
filter and differentiate position without phase lag, and build the patterns
e1 = A·(pa − pb) (or the logged force), e2 = ẏ and the friction target FAc = e1 − M·ÿ::

    from frictionnet.data import prepare
    patterns = prepare("LOG.csv", "PATTERNS.csv")              # CSV + PATTERNS.json + PNG

    log = read_log("DATA_EMPS.csv", columns={"t": "t_s", "y": "qm_m", "force": "force_N"})
    patterns = make_patterns(log, method="butter-central", params={"cutoff_hz": 100})

Differentiation methods live in a registry (`register_differentiator`): ``"savgol"``
(Savitzky–Golay, default) and ``"butter-central"`` (Butterworth + sosfiltfilt + central
differences, the IDIM-LS practice). Row numbers in error messages are 1-based *file lines*
(the header is line 1, the first data row line 2).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

from ._diff import Differentiator, differentiator_names, get_differentiator, register_differentiator
from ._log import CANONICAL_COLUMNS, LogData, read_log
from ._patterns import (
    DEFAULT_METHOD,
    PATTERN_COLUMNS,
    Patterns,
    check_output_path,
    check_prepare_outputs,
    make_patterns,
    read_patterns,
)
from ._split import (
    EXTRAPOLATION_WARNING_FRACTION,
    blocked_folds,
    data_warnings,
    extrapolation_fraction,
    extrapolation_warning,
    holdout_split,
)

__all__ = [
    "CANONICAL_COLUMNS",
    "DEFAULT_METHOD",
    "EXTRAPOLATION_WARNING_FRACTION",
    "PATTERN_COLUMNS",
    "Differentiator",
    "LogData",
    "Patterns",
    "blocked_folds",
    "data_warnings",
    "differentiator_names",
    "extrapolation_fraction",
    "extrapolation_warning",
    "get_differentiator",
    "holdout_split",
    "make_patterns",
    "prepare",
    "read_log",
    "read_patterns",
    "register_differentiator",
]


def prepare(log_path: str | os.PathLike[str], out_path: str | os.PathLike[str], *,
            columns: Mapping[str, str] | None = None, units: Mapping[str, str] | None = None,
            drop_invalid: bool = False, resample: bool = False,
            method: str = DEFAULT_METHOD, params: Mapping[str, Any] | None = None,
            mass_kg: float | None = None, area_m2: float | None = None, decimate: int = 1,
            plot_path: str | os.PathLike[str] | None = None) -> Patterns:
    """Read a log, build its patterns and write them (CSV/Parquet + JSON [+ PNG]) atomically.

    Parameters are those of `read_log` and `make_patterns`; ``out_path`` is the patterns
    file and ``plot_path`` the optional figure. Nothing is written when anything fails.
    """
    check_output_path(out_path)
    check_prepare_outputs(log_path, out_path, plot_path)
    log = read_log(log_path, columns=columns, units=units, drop_invalid=drop_invalid,
                   resample=resample)
    patterns = make_patterns(log, method=method, params=params, mass_kg=mass_kg,
                             area_m2=area_m2, decimate=decimate)
    patterns.write(out_path, plot=plot_path)
    return patterns
