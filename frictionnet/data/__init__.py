"""Logs → friction training patterns (SPEC §5, §8.3, §8.4).

Read a log (any column names and units, mapped to canonical SI columns), check it against
`frictionnet.bounds`, filter and differentiate position without phase lag (a registry of
methods, `register_differentiator`) and build the patterns e1 = A·(pa − pb) (or the logged
force), e2 = ẏ and the friction target FAc = e1 − M·ÿ::

    from frictionnet.data import prepare
    patterns = prepare("LOG.csv", "PATTERNS.csv")              # CSV + PATTERNS.json + PNG
    patterns = prepare(simulation_log)                         # in memory, nothing written

    log = read_log("DATA_EMPS.csv", columns={"t": "t_s", "y": "qm_m", "force": "force_N"})
    patterns = make_patterns(log, mass_kg=95.1089)            # cut-off from the data

The moving mass comes from the log's metadata, an option, or an inverse-dynamics estimate —
never a silent default. Row numbers in error messages are 1-based file lines (the header is
line 1, the first data row line 2).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

from ..errors import InputError
from ._coverage import data_warnings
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
    "Differentiator",
    "LogData",
    "Patterns",
    "check_output_path",
    "data_warnings",
    "differentiator_names",
    "get_differentiator",
    "make_patterns",
    "noise_floor_cutoff_hz",
    "prepare",
    "read_log",
    "read_patterns",
    "register_differentiator",
    "unit_factor",
]


def unit_factor(column: str, unit: str) -> float:
    """Factor turning values of canonical log column ``column`` given in ``unit`` into SI
    (what ``--unit NAME=UNIT`` accepts).

    Raises
    ------
    InputError
        An unknown column name, an unknown unit or one of the wrong dimension (one line).
    """
    from ._units import DIMENSIONS, to_si_factor

    if column not in DIMENSIONS:
        raise InputError(f"unknown column name {column!r} (known: {', '.join(DIMENSIONS)})")
    try:
        return to_si_factor(column, unit)
    except KeyError as exc:
        raise InputError(str(exc.args[0])) from None


def prepare(log: str | os.PathLike[str] | Any, out_path: str | os.PathLike[str] | None = None,
            *, columns: Mapping[str, str] | None = None, units: Mapping[str, str] | None = None,
            drop_invalid: bool = False, resample: bool = False,
            method: str = DEFAULT_METHOD, params: Mapping[str, Any] | None = None,
            mass_kg: float | None = None, area_m2: float | None = None,
            area_a_m2: float | None = None, area_b_m2: float | None = None,
            estimate_mass: bool = False, decimate: int = 1,
            plot_path: str | os.PathLike[str] | None = None, rig: Any = None,
            rig_source: str | os.PathLike[str] | None = None) -> Patterns:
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
    rig : RigConfig, optional
        The rig the patterns are made for (a twin from `frictionnet.identification`): its
        mass and piston area are used where ``mass_kg`` / ``area_m2`` are not given (and
        neither ``estimate_mass`` nor a single-rod area pair), and ``PATTERNS.json``
        records the rig (``rig_config``), ``rig_file`` and where mass and area came from.
    rig_source : path-like, optional
        The rig file ``rig`` was read from (recorded; default ``"rig object"``).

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
    from_rig: dict[str, Any] = {}
    if rig is not None:      # mass and area from the rig unless given
        where = f"rig file {rig_source}" if rig_source is not None else "rig object"
        if mass_kg is None and not estimate_mass:
            mass_kg, from_rig["mass_source"] = rig.cylinder.mass_kg, where
        if area_m2 is None and area_a_m2 is None and area_b_m2 is None:
            area_m2, from_rig["area_source"] = rig.cylinder.area_m2, where
    patterns = make_patterns(data, method=method, params=params, mass_kg=mass_kg,
                             area_m2=area_m2, area_a_m2=area_a_m2, area_b_m2=area_b_m2,
                             estimate_mass=estimate_mass, decimate=decimate)
    if rig is not None:      # PATTERNS.json records the rig the patterns were made for
        patterns.metadata.update(from_rig, rig_file=None if rig_source is None
                                 else str(rig_source), rig_config=rig.to_dict())
    if out_path is not None:
        patterns.write(out_path, plot=plot_path)
    return patterns
