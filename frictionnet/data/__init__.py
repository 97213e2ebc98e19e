"""Logs → friction training patterns (SPEC §5, §8).

Read a log (CSV, any column names and units, mapped to canonical SI columns), validate it,
filter and differentiate position without phase lag, and build the patterns
e1 = A·(pa − pb) (or the logged force), e2 = ẏ and the friction target FAc = e1 − M·ÿ::

    from frictionnet.data import prepare
    patterns = prepare("LOG.csv", "PATTERNS.csv")              # CSV + PATTERNS.json + PNG
    patterns = prepare(simulation_log)                         # in memory, nothing written

    log = read_log("DATA_EMPS.csv", columns={"t": "t_s", "y": "qm_m", "force": "force_N"})
    patterns = make_patterns(log, mass_kg=95.1089)            # cut-off from the data

Differentiation methods live in a registry (`register_differentiator`): ``"butter-central"``
(Butterworth + sosfiltfilt + central differences, the IDIM-LS practice; the default, with its
cut-off chosen on the friction target's spectrum, `choose_cutoff`) and ``"savgol"``
(Savitzky–Golay).
Every value that enters is checked against `frictionnet.bounds`. The moving mass comes from
the log's metadata, an option, or an inverse-dynamics estimate — never a silent default.
Row numbers in error messages are 1-based *file lines*
(the header is line 1, the first data row line 2).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

from ..errors import InputError
from ._coverage import data_warnings
from ._cutoff import CutoffChoice, choose_cutoff
from ._diff import (
    Differentiator,
    differentiator_names,
    get_differentiator,
    noise_floor_cutoff_hz,
    register_differentiator,
)
from ._log import CANONICAL_COLUMNS, EXTRA_COLUMNS, LogData, read_log
from ._patterns import (
    DEFAULT_METHOD,
    PATTERN_COLUMNS,
    Patterns,
    check_output_path,
    check_prepare_outputs,
    make_patterns,
    read_patterns,
)

__all__ = [
    "CANONICAL_COLUMNS",
    "DEFAULT_METHOD",
    "EXTRA_COLUMNS",
    "PATTERN_COLUMNS",
    "CutoffChoice",
    "Differentiator",
    "LogData",
    "Patterns",
    "check_output_path",
    "choose_cutoff",
    "data_warnings",
    "differentiator_names",
    "get_differentiator",
    "make_patterns",
    "noise_floor_cutoff_hz",
    "prepare",
    "read_log",
    "read_patterns",
    "register_differentiator",
]


def prepare(log: str | os.PathLike[str] | Any, out_path: str | os.PathLike[str] | None = None,
            *, columns: Mapping[str, str] | None = None, units: Mapping[str, str] | None = None,
            drop_invalid: bool = False, resample: bool = False,
            method: str = DEFAULT_METHOD, params: Mapping[str, Any] | None = None,
            mass_kg: float | None = None, area_m2: float | None = None,
            area_a_m2: float | None = None, area_b_m2: float | None = None,
            estimate_mass: bool = False, decimate: int = 1,
            plot_path: str | os.PathLike[str] | None = None) -> Patterns:
    """Read a log, build its patterns and write them (CSV/Parquet + JSON [+ PNG]) atomically.

    Parameters
    ----------
    log : path-like, pandas.DataFrame or SimulationLog
        A log file (CSV or Parquet) or a log in memory (see `read_log`).
    out_path : path-like, optional
        The patterns file (``.csv`` or ``.parquet``); None: only return the patterns.
    columns, units, drop_invalid, resample
        As in `read_log` (ignored for a `LogData`).
    method, params, mass_kg, area_m2, area_a_m2, area_b_m2, estimate_mass, decimate
        As in `make_patterns`.
    plot_path : path-like, optional
        The figure (needs ``out_path``).

    Returns
    -------
    Patterns
        Nothing is written when anything fails.
    """
    in_memory = isinstance(log, LogData) or not isinstance(log, str | os.PathLike)
    if out_path is not None:
        check_prepare_outputs(None if in_memory else log, out_path, plot_path)
    elif plot_path is not None:
        raise InputError("prepare: plot_path needs out_path")
    data = log if isinstance(log, LogData) else read_log(
        log, columns=columns, units=units, drop_invalid=drop_invalid, resample=resample)
    patterns = make_patterns(data, method=method, params=params, mass_kg=mass_kg,
                             area_m2=area_m2, area_a_m2=area_a_m2, area_b_m2=area_b_m2,
                             estimate_mass=estimate_mass, decimate=decimate)
    if out_path is not None:
        patterns.write(out_path, plot=plot_path)
    return patterns
