"""``frictionnet fleet``: every log of every actuator to a twin, a compensator and a trend."""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from ..errors import InputError
from . import _common as c
from ._engine import add_engine_options

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    """Register the ``fleet`` sub-command."""
    p = sub.add_parser(
        "fleet", help="every log of every actuator: twin, compensator, trend, drift (Dask)",
        description="For every log of a fleet — a manifest CSV (actuator,date,log[,rig]"
                    "[,column][,unit]) or a folder ACTUATOR/DATE.csv (+ ACTUATOR/rig.toml) — "
                    "run the chain of the single commands: identify the twin, prepare "
                    "patterns with its mass and area, compare and select a friction model, "
                    "evaluate CC vs CCNN on the twin, export the selected estimator (npz or "
                    "JSON, and a C header). Then per actuator the trend of every parameter "
                    "with its σ and drift flags, fleet outliers, OUT/fleet.parquet, "
                    "OUT/drift.json and OUT/report.md. Unchanged logs are not recomputed.")
    p.add_argument("source", metavar="MANIFEST.csv|FOLDER",
                   help="manifest CSV or fleet folder (relative paths in a manifest are "
                        "relative to its folder)")
    p.add_argument("--out", required=True, metavar="OUT",
                   help="output folder (new, empty, or an earlier fleet run's: rows are "
                        "added, changed logs recomputed)")
    p.add_argument("--rig", metavar="START.toml", default=None,
                   help="starting rig for logs without their own (manifest column rig, or "
                        "ACTUATOR/rig.toml); default: the paper's rig")
    p.add_argument("--column", action="append", metavar="NAME=SOURCE",
                   help="column mapping for every log (as identify/prepare); a manifest "
                        "row's own 'column' entries override it; repeatable")
    p.add_argument("--unit", action="append", metavar="NAME=UNIT",
                   help="unit mapping for every log; repeatable")
    p.add_argument("--force", action="store_true",
                   help="recompute every log, even those whose inputs, settings and "
                        "software version did not change")
    ch = p.add_argument_group("per-log chain (the single commands' options)")
    ch.add_argument("--models", metavar="A,B,...",
                    help="compare: model names (see `frictionnet compare --list`; default: "
                         "its default models)")
    ch.add_argument("--restarts", type=c.positive_int, default=None, metavar="N",
                    help="compare: seeds per network (default: each model's own)")
    ch.add_argument("--holdout", type=c.open_unit_interval, default=0.2, metavar="FRACTION",
                    help="compare: held-out last block (0.2)")
    ch.add_argument("--inner", type=c.open_unit_interval, default=0.2, metavar="FRACTION",
                    help="compare: inner validation block (0.2)")
    ch.add_argument("--free", default=None, metavar="LIST",
                    help="identify: parameter groups to estimate (default: all)")
    ch.add_argument("--no-validate", action="store_true",
                    help="identify: skip the open- and closed-loop replays")
    ch.add_argument("--no-refine", action="store_true",
                    help="identify: skip the simulation-error refinement")
    ch.add_argument("--window", type=c.positive_float, default=1.0, metavar="S",
                    help="identify: open-loop replay window [s] (1)")
    ch.add_argument("--trajectory", default="paper", metavar="paper|REF.csv",
                    help="evaluate: the reference, the paper trajectory or REF.csv of t [s], "
                         "yd [m] (default paper)")
    ch.add_argument("--amplitude", type=c.positive_float, default=0.3, metavar="M",
                    help="evaluate: paper-trajectory plateau Y [m] (0.3)")
    ch.add_argument("--no-second", action="store_true",
                    help="evaluate: skip the paper's second experiment (λ=30, ts=0.5 ms)")
    dr = p.add_argument_group("drift and outliers")
    dr.add_argument("--drift-k", type=c.positive_float, default=3.0, metavar="K",
                    help="a change must exceed K·σ_combined (3)")
    dr.add_argument("--drift-threshold", action="append", metavar="NAME=VALUE",
                    help="practical threshold of a parameter: a fraction of its earlier "
                         "value ('coulomb_N=5%%') or an amount in its unit ('ce_V=0.05'); "
                         "repeatable (defaults: docs/SPEC.md §10)")
    dr.add_argument("--outlier-z", type=c.positive_float, default=3.5, metavar="Z",
                    help="|robust z| of a fleet outlier (3.5)")
    add_engine_options(p)
    return p


def _thresholds(values: list[str] | None) -> dict[str, Any]:
    from ..fleet import DEFAULT_THRESHOLDS, Threshold

    out = dict(DEFAULT_THRESHOLDS)
    for name, text in c.name_value_pairs(values, "--drift-threshold").items():
        rel = text.endswith("%")
        try:
            v = float(text[:-1] if rel else text)
        except ValueError:
            v = math.nan
        if not (math.isfinite(v) and v > 0):
            raise InputError(f"--drift-threshold {name}={text}: expected a fraction like "
                             "'10%' or a positive amount in the parameter's unit")
        why = "--drift-threshold"
        out[name] = Threshold(relative=v / 100.0, why=why) if rel else \
            Threshold(absolute=v, why=why)
    return out


def _line(row: dict[str, Any], done: int, total: int) -> str:
    head = f"[{done}/{total}] {row['actuator']} {row['date']}"
    if row["status"] != "ok":
        where = f" in {row['stage']}" if row.get("stage") else ""
        return f"{head}: {row['status']}{where}: {row['error']}"
    return (f"{head}: ok in {row['wall_s']:.1f} s — {row['selected_model']}, CCNN/CC "
            f"{row['ccnn_cc_ratio']:.3f} (CC {1e3 * row['cc_rms_error_m']:.3f} mm, CCNN "
            f"{1e3 * row['ccnn_rms_error_m']:.4f} mm)")


def run(args: argparse.Namespace) -> int:
    """Execute ``fleet``."""
    from ..errors import ParameterError
    from ..fleet import DriftSettings, FleetSettings, run_fleet

    models = None
    if args.models is not None:
        from ..selection import MODEL_FAMILIES

        models = tuple(m.strip() for m in args.models.split(",") if m.strip())
        unknown = [m for m in models if m not in MODEL_FAMILIES]
        if not models or unknown:
            raise InputError(f"--models: unknown model {unknown[0]!r} (known: "
                             f"{', '.join(MODEL_FAMILIES)})" if unknown else
                             "--models: expected a comma list of model names")
    if args.free is not None:
        from ..identification import FREE_GROUPS

        bad = [g for g in args.free.split(",") if g.strip() not in FREE_GROUPS]
        if bad:
            raise InputError(f"--free: unknown group {bad[0]!r} (known: "
                             f"{', '.join(FREE_GROUPS)})")
    if args.trajectory not in ("paper",) and not args.trajectory.lower().endswith(".csv"):
        raise InputError(f"--trajectory {args.trajectory!r}: expected paper or a .csv file of "
                         "t [s], yd [m]")
    if args.trajectory != "paper":
        from .._io import check_input_file

        check_input_file(args.trajectory, option="--trajectory")
    try:
        settings = FleetSettings(models=models, restarts=args.restarts,
                                 holdout_fraction=args.holdout, inner_fraction=args.inner,
                                 validate=not args.no_validate, refine=not args.no_refine,
                                 window_s=args.window, free=args.free,
                                 trajectory=args.trajectory, amplitude_m=args.amplitude,
                                 second=not args.no_second)
        drift = DriftSettings(k_sigma=args.drift_k, thresholds=_thresholds(args.drift_threshold),
                              outlier_z=args.outlier_z)
    except ParameterError as exc:
        raise InputError(str(exc)) from None
    progress = c.progress_enabled(args)
    bar: Any = None

    def on_result(row: dict[str, Any], done: int, total: int) -> None:
        nonlocal bar
        if args.verbose:
            print(_line(row, done, total), file=sys.stderr, flush=True)
        elif progress:
            if bar is None:
                from tqdm.auto import tqdm

                bar = tqdm(total=total, desc="fleet", unit="log", file=sys.stderr)
            bar.update(1)

    try:
        result = run_fleet(args.source, args.out, settings=settings, drift=drift, rig=args.rig,
                           columns=c.name_value_pairs(args.column, "--column"),
                           units=c.name_value_pairs(args.unit, "--unit"),
                           scheduler=args.scheduler, workers=args.workers, force=args.force,
                           on_result=on_result)
    finally:
        if bar is not None:
            bar.close()
    _summary(result)
    if result.interrupted:
        print(f"frictionnet fleet: interrupted; kept the {result.computed} log(s) that "
              f"finished (and the {result.reused} unchanged), written to {result.out}; run "
              "the same command again to do the rest", file=sys.stderr)
        from . import _interrupt_status

        return _interrupt_status()
    return 0


def _summary(result: Any) -> None:
    table, drift = result.table, result.drift
    n_ok = int((table["status"] == "ok").sum())
    others = table.loc[table["status"] != "ok", "status"].value_counts().sort_index()
    # "error": the log itself was refused (bad input); "failed": the chain or its worker
    not_ok = "".join(f", {n} {status}" for status, n in others.items())
    n_act = table["actuator"].nunique()
    print(f"{result.out}: {len(table)} log{'s' if len(table) != 1 else ''} of {n_act} "
          f"actuator{'s' if n_act != 1 else ''}, "
          f"{n_ok} complete{not_ok}; this run computed {result.computed}, "
          f"reused {result.reused} unchanged, {result.wall_s:.1f} s ({result.engine})")
    flags = drift.get("flags", [])
    if flags:
        for f in flags:
            rel = f["relative_change"]
            print(f"drift: {f['actuator']} {f['parameter']} {f['value_from']:.4g} → "
                  f"{f['value_to']:.4g} ({100 * rel:+.1f} %, {f['z']:.1f}σ) "
                  f"{f['from']} → {f['to']}")
    else:
        print("drift: none")
    for o in drift.get("outliers", []):
        print(f"outlier: {o['actuator']} {o['date']} {o['parameter']} = {o['value']:.4g} "
              f"(fleet median {o['median']:.4g}, robust z {o['robust_z']:+.1f})")
    for _, r in table[table["status"] != "ok"].iterrows():
        print(f"{r['status']}: {r['actuator']} {r['date']}"
              + (f" ({r['stage']})" if r["stage"] else "") + f": {r['error']}")
    print(f"wrote {result.out / 'fleet.parquet'}, {result.out / 'drift.json'}, "
          f"{result.out / 'report.md'} (figures in {result.out / 'figures'}/)")
