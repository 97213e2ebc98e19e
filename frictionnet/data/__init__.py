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
from ._like import LikeSettings, like_settings, prepared_differently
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
    "LikeSettings",
    "LogData",
    "Patterns",
    "check_output_path",
    "choose_cutoff",
    "data_warnings",
    "differentiator_names",
    "get_differentiator",
    "like_settings",
    "make_patterns",
    "noise_floor_cutoff_hz",
    "prepare",
    "prepared_differently",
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
            method: str | None = None, params: Mapping[str, Any] | None = None,
            mass_kg: float | None = None, area_m2: float | None = None,
            area_a_m2: float | None = None, area_b_m2: float | None = None,
            estimate_mass: bool = False, decimate: int | None = None,
            plot_path: str | os.PathLike[str] | None = None, rig: Any = None,
            rig_source: str | os.PathLike[str] | None = None,
            like: str | os.PathLike[str] | Patterns | None = None) -> Patterns:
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
        As in `make_patterns` (default method `DEFAULT_METHOD`, decimate 1).
    plot_path : path-like, optional
        The figure (needs ``out_path``).
    rig : RigConfig, optional
        The rig the patterns are made for (a twin from `frictionnet.identification`): its
        mass and piston area are used where ``mass_kg`` / ``area_m2`` are not given (and
        neither ``estimate_mass`` nor a single-rod area pair), and ``PATTERNS.json``
        records the rig (``rig_config``), ``rig_file`` and where mass and area came from.
    rig_source : path-like, optional
        The rig file ``rig`` was read from (recorded; default ``"rig object"``).
    like : path-like or Patterns, optional
        Prepare this record as another one was: a ``PATTERNS.json`` (or the patterns file
        beside it) gives the method and its resolved parameters (the cut-off chosen on the
        first record, not re-chosen), the mass, the area(s), the decimation, the force
        filtering, and the column mapping and units (``columns``/``units`` override those;
        a unit the log's own sidecar declares wins over the first record's). Not with
        ``method``, ``params``, ``mass_kg``, an area, ``estimate_mass`` or ``decimate``.

    Returns
    -------
    Patterns
        Nothing is written when anything fails.
    """
    settings = None
    filter_force = True
    if like is not None:
        settings = like_settings(like)
        given = [opt for opt, v in (("--method", method), ("--mass", mass_kg),
                                    ("--area", area_m2), ("--area-a", area_a_m2),
                                    ("--area-b", area_b_m2), ("--decimate", decimate))
                 if v is not None]
        given += [{"order": "--filter-order"}.get(k, f"--{k.replace('_', '-')}")
                  for k in (params or {})]
        given += ["--estimate-mass"] if estimate_mass else []
        if given:
            raise InputError(f"{settings.path}: --like sets the method and its parameters, "
                             f"the mass, the area(s) and the decimation; {given[0]} "
                             "conflicts with it (give one or the other)")
        method, params, mass_kg = settings.method, settings.params, settings.mass_kg
        decimate, filter_force = settings.decimate, settings.filter_force
        area_m2 = settings.areas.get("area_m2")
        area_a_m2, area_b_m2 = settings.areas.get("area_a_m2"), settings.areas.get("area_b_m2")
        columns = {**settings.columns, **dict(columns or {})}
    method = DEFAULT_METHOD if method is None else method
    decimate = 1 if decimate is None else decimate
    in_memory = isinstance(log, LogData) or not isinstance(log, str | os.PathLike)
    if out_path is not None:
        check_prepare_outputs(None if in_memory else log, out_path, plot_path)
    elif plot_path is not None:
        raise InputError("prepare: plot_path needs out_path")
    data = log if isinstance(log, LogData) else read_log(
        log, columns=columns, units=units, drop_invalid=drop_invalid, resample=resample,
        default_units=settings.units if settings is not None else None)
    if settings is not None and data.input_kind != settings.input:
        kind = {"pressures": "chamber pressures", "force": "a force column"}
        raise InputError(f"{data.source}: --like {settings.path}: that record was prepared "
                         f"from {kind[settings.input]}, this log gives "
                         f"{kind[data.input_kind]} (map the same input with --column)")
    from_rig: dict[str, Any] = {}
    if rig is not None:      # mass and area from the rig unless given (or set by ``like``)
        where = f"rig file {rig_source}" if rig_source is not None else "rig object"
        if mass_kg is None and not estimate_mass:
            mass_kg, from_rig["mass_source"] = rig.cylinder.mass_kg, where
        if area_m2 is None and area_a_m2 is None and area_b_m2 is None:
            area_m2, from_rig["area_source"] = rig.cylinder.area_m2, where
    patterns = make_patterns(data, method=method, params=params, mass_kg=mass_kg,
                             area_m2=area_m2, area_a_m2=area_a_m2, area_b_m2=area_b_m2,
                             estimate_mass=estimate_mass, decimate=decimate,
                             filter_force=filter_force)
    if rig is not None:      # PATTERNS.json records the rig the patterns were made for
        patterns.metadata.update(from_rig, rig_file=None if rig_source is None
                                 else str(rig_source), rig_config=rig.to_dict())
    if settings is not None:
        md = patterns.metadata
        md["like"] = str(settings.path)
        md["mass_source"] = f"--like {settings.path} (there: {settings.mass_source})"
        if "area_source" in md:
            md["area_source"] = f"--like {settings.path}"
        if md.get("cutoff_source") == "option":
            md["cutoff_source"] = f"--like {settings.path}"
    if out_path is not None:
        patterns.write(out_path, plot=plot_path)
    return patterns
