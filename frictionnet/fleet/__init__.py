"""Fleets of actuators: every log of every axis to a twin, a compensator and a trend, on Dask.

A fleet is a manifest CSV (``actuator``, ``date``, ``log``, optional ``rig``, ``column``,
``unit``) or a folder ``ACTUATOR/DATE.csv`` (+ ``ACTUATOR/rig.toml``). Each log runs the chain
a user would run by hand — identify the twin, prepare patterns with its mass and area,
compare and select a friction model, evaluate CC vs CCNN on the twin, export the selected
estimator — as one Dask task, into its own folder; one table (``fleet.parquet``) holds a row
per log, ``drift.json`` the trends, drift flags and fleet outliers, ``report.md`` the figures
an engineer looks at first (docs/SPEC.md §10).

Public API
----------
run_fleet, FleetResult
    Run a fleet (embedded LocalCluster, an external scheduler, or synchronous).
FleetSettings
    The per-log chain's options.
DriftSettings, Threshold, DEFAULT_THRESHOLDS, analyse_drift, robust_z
    Drift and outlier rules, and the analysis of a fleet table.
LogEntry, read_manifest, read_folder, read_fleet_source
    The fleet's input, checked row by row.
read_table, compare_rows
    Read ``fleet.parquet``; compare two tables leaving out timings.

Dask is imported only when a fleet runs.
"""

from __future__ import annotations

from ._drift import DEFAULT_THRESHOLDS, DriftSettings, Threshold, analyse_drift, robust_z
from ._fleet import FleetResult, compare_rows, run_fleet
from ._manifest import LogEntry, read_fleet_source, read_folder, read_manifest
from ._settings import FleetSettings
from ._table import read_table

__all__ = [
    "DEFAULT_THRESHOLDS",
    "DriftSettings",
    "FleetResult",
    "FleetSettings",
    "LogEntry",
    "Threshold",
    "analyse_drift",
    "compare_rows",
    "read_fleet_source",
    "read_folder",
    "read_manifest",
    "read_table",
    "robust_z",
    "run_fleet",
]
