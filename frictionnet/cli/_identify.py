"""``frictionnet identify``: one logged run → the actuator's parameters (a twin rig file)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..errors import InputError, ParameterError
from . import _common as c
from ._common import name_value_pairs

__all__ = ["add_parser", "run"]

#: IdentifySettings field (or identify argument) -> the option that sets it
_OPTION_OF = {"free": "--free", "IdentifySettings.window_s": "--window", "seed": "--seed",
              "IdentifySettings.refine_window_s": "--refine-window",
              "IdentifySettings.refine_min_speed_m_per_s": "--refine-min-speed",
              "IdentifySettings.max_delay_samples": "--max-delay",
              "delay_samples": "--delay"}

#: CascadeGains field -> (attribute, option) of the logged run's controller gains
_GAIN_OPTIONS = {"kp_per_s": ("kp", "--kp"), "kd_N_s_per_m": ("kd", "--kd"),
                 "lambda_per_s": ("lam", "--lambda")}
_GAIN_HELP = {"kp_per_s": "pressure-loop gain KP [1/s]",
              "kd_N_s_per_m": "Slotine–Li damping KD [N·s/m]",
              "lambda_per_s": "sliding-surface bandwidth λ [1/s]"}


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register the ``identify`` sub-command."""
    from ..identification import FREE_GROUPS
    from ._rig import add_rig_option

    p = subparsers.add_parser(
        "identify", help="log → the actuator's parameters (a twin rig file) with a validation",
        description="Estimate mass and friction (mechanical equation), bulk modulus, valve "
                    "gain, leakage and dead-zone edges (chamber pressure equations) from one "
                    "logged run with columns t, y, pa, pb and the valve command uc (or u); "
                    "validate the twin by open-loop replay of the command and closed-loop "
                    "replay of the reference yd. Parameters one log cannot separate (volume, "
                    "LuGre σ0/σ1, FL vs friction offset) are kept from the starting rig and "
                    "reported as assumed.")
    p.add_argument("log", metavar="LOG.csv", help="the log (a LOG.json beside it is read)")
    add_rig_option(p, "the starting parameters (fixed ones are kept)")
    p.add_argument("--out", required=True, metavar="TWIN.toml", help="the twin's rig file")
    p.add_argument("--json", metavar="REPORT.json",
                   help="identification report: estimates ± σ, assumed, validation")
    p.add_argument("--plot", metavar="OUT.png",
                   help="figure of the validation (open-loop velocity and load pressure, "
                        "closed-loop tracking error, log vs twin); default with --json: "
                        "REPORT.png beside it")
    p.add_argument("--free", default=",".join(FREE_GROUPS), metavar="LIST",
                   help=f"parameter groups to estimate, comma-separated (default: all: "
                        f"{','.join(FREE_GROUPS)})")
    p.add_argument("--column", action="append", metavar="NAME=SOURCE",
                   help="map canonical column NAME (t, y, pa, pb, uc, u, yd, fault) to the "
                        "log's SOURCE column; repeatable")
    p.add_argument("--unit", action="append", metavar="NAME=UNIT",
                   help="unit of canonical column NAME in the log (as prepare: m, mm, um; "
                        "Pa, kPa, bar, MPa, psi; s, ms; uc/u: V, mV; yd: y's unit unless "
                        "given); repeatable")
    p.add_argument("--no-validate", action="store_true",
                   help="skip the open- and closed-loop replays")
    p.add_argument("--window", type=c.positive_float, default=1.0, metavar="S",
                   help="open-loop replay window [s] (default 1)")
    p.add_argument("--seed", type=c.seed, default=0, help="noise seed of the closed-loop replay")
    p.add_argument("--no-refine", action="store_true",
                   help="keep the equation-error mass and bulk modulus (skip their "
                        "refinement by simulation error over short open-loop windows)")
    p.add_argument("--refine-window", type=c.positive_float, default=0.1, metavar="S",
                   help="length of the refinement's open-loop windows [s] (default 0.1)")
    p.add_argument("--refine-min-speed", type=c.positive_float, default=0.05, metavar="V",
                   help="the refinement's windows slide at least this fast throughout [m/s] "
                        "(default 0.05; lower it for a slow rig)")
    p.add_argument("--delay", default="auto", metavar="auto|N",
                   help="computation delay of the logged rig [samples]: 'auto' (default) finds "
                        "it from the log (the whole-sample delay whose chamber fit leaves the "
                        "smallest residual; every candidate's residual in the report), N "
                        "forces it; a declared delay (LOG.json, --rig) the log contradicts "
                        "is warned about")
    p.add_argument("--max-delay", type=int, default=5, metavar="N",
                   help="longest delay the search tries [samples] (default 5)")
    for field, (attr, option) in _GAIN_OPTIONS.items():
        p.add_argument(option, dest=attr, type=float, default=None, metavar="X",
                       help=f"the logged run's controller: {_GAIN_HELP[field]} (default: "
                            "LOG.json's, else --rig's; the closed-loop validation replays "
                            "that controller)")
    p.add_argument("--iv", action="store_true",
                   help="re-solve mass, viscous coefficient and offset by instrumental "
                        "variables from a noise-free closed-loop simulation of the twin "
                        "(IDIM-IV; needs yd; off by default: measured gain small, see SPEC §9)")
    return p


def run(args: argparse.Namespace) -> int:
    """Execute ``identify``."""
    from .._io import check_output_file
    from ..data import EXTRA_COLUMNS, read_log
    from ..identification import IdentifySettings, identify
    from ._rig import rig_from_args

    log = Path(args.log)
    out = check_output_file(args.out, option="--out", inputs=(log, args.rig))
    js = check_output_file(args.json, option="--json", inputs=(log, args.rig, out)) \
        if args.json else None
    if args.plot is not None and args.no_validate:
        raise InputError("--plot: the figure shows the validation; drop --no-validate")
    png_arg = args.plot if args.plot is not None else (
        Path(args.json).with_suffix(".png") if js is not None and not args.no_validate
        else None)
    png = check_output_file(png_arg, option="--plot", inputs=(log, args.rig, out, js)) \
        if png_arg is not None else None
    start = rig_from_args(args) if args.rig else None
    delay = _delay_option(args.delay)
    try:
        settings = IdentifySettings(window_s=args.window, refine=not args.no_refine,
                                    refine_window_s=args.refine_window,
                                    refine_min_speed_m_per_s=args.refine_min_speed,
                                    instrumental_variables=args.iv,
                                    max_delay_samples=args.max_delay)
        gains = _gains(args)
        data = read_log(log, columns=name_value_pairs(args.column, "--column"),
                        units=name_value_pairs(args.unit, "--unit"), extra=EXTRA_COLUMNS)
        res = identify(data, start=start, free=args.free, validate=not args.no_validate,
                       seed=args.seed, delay_samples=delay, controller=gains,
                       settings=settings)
    except ParameterError as exc:
        field = exc.name.rsplit(".", 1)[-1]
        option = _OPTION_OF.get(exc.name) or (
            _GAIN_OPTIONS[field][1] if exc.name.startswith("CascadeGains.")
            and field in _GAIN_OPTIONS else None)
        if option is None:
            raise
        raise InputError(f"{option} ({exc})") from None
    # all or none: the rig file, the report and the figure are renamed into place together
    res.write(out, json_path=js, plot_path=png, log=log, start_rig=args.rig)
    for name, e in res.estimates.items():
        print(f"{name:28s} {e['value']:12.6g} ± {e['std']:.3g} {e['unit']}  "
              f"(start {e['start']:.6g})")
    print(f"assumed: {', '.join(sorted(res.assumed))}")
    _print_choices(res)
    se = res.details.get("simulation_error")
    if se is not None:
        print("simulation-error refinement: " + (se["rejected"] if "rejected" in se else (
            f"{', '.join(se['values'])} from {se['windows']} open-loop windows of "
            f"{se['window_s']:.3g} s (replay RMS error "
            f"{100.0 * ((se['cost_end'] / se['cost_start']) ** 0.5 - 1.0):+.1f} % against "
            "the equation-error values)")))
    ol = res.validation.get("open_loop", {})
    cl = res.validation.get("closed_loop", {})
    if "velocity_fit_percent" in ol:
        print(f"open loop ({ol['windows']} windows of {ol['window_s']:.3g} s): fit velocity "
              f"{ol['velocity_fit_percent']:.1f} %, load pressure "
              f"{ol['load_pressure_fit_percent']:.1f} %")
    if "tracking_error_fit_percent" in cl:
        src = cl["controller_sources"]
        print(f"closed loop: fit tracking error {cl['tracking_error_fit_percent']:.1f} %, pΔ "
              f"{cl['load_pressure_fit_percent']:.1f} %, uc {cl['command_fit_percent']:.1f} %; "
              f"tracking-error RMS log {1e3 * cl['tracking_error_rms_log_m']:.3f} mm, twin "
              f"{1e3 * cl['tracking_error_rms_twin_m']:.3f} mm (twin/log "
              f"{cl['tracking_error_rms_ratio']:.2f}); controller replayed: gains "
              f"{src['gains']}, beliefs {src['beliefs']}")
    elif cl:
        print(f"closed loop: {cl.get('skipped') or cl.get('failed')}")
    print(f"{out}: twin rig file" + (f"; {js}: report" if js else "")
          + (f"; {png}: validation figure" if png else ""))
    return 0


def _delay_option(value: str) -> str | int:
    """``--delay auto|N``."""
    if value.strip().lower() == "auto":
        return "auto"
    try:
        n = int(value)
    except ValueError:
        n = -1
    if n < 0:
        raise InputError(f"--delay: expected 'auto' or a whole number of samples ≥ 0, got "
                         f"{value!r}")
    return n


def _gains(args: argparse.Namespace) -> dict[str, float] | None:
    """The --kp/--kd/--lambda given (CascadeGains fields), None when none is."""
    changes = {f: getattr(args, attr) for f, (attr, _) in _GAIN_OPTIONS.items()
               if getattr(args, attr) is not None}
    return changes or None


def _print_choices(res: Any) -> None:
    """The automatic choices: delay, controller, sensor noise (the values of the report)."""
    d = res.details.get("delay", {})
    if d:
        r = dict(zip(d["candidates"], d["relative_residual"], strict=True))
        how = {"auto": "found from the log", "forced": "forced (--delay)",
               "declared": "declared"}[d["method"]]
        others = ", ".join(f"{c}: {100 * v:.3g} %" for c, v in r.items() if c != d["chosen"])
        print(f"computation delay: {d['chosen']} sample(s), {how} (chamber-fit residual "
              f"{100 * r[d['chosen']]:.3g} %; other delays {others or 'none'})")
    c = res.details.get("controller", {})
    if c:
        print(f"twin controller: {c['twin']}")
    n = res.details.get("sensor_noise")
    if n:
        e = res.estimates
        print(f"sensor noise (measured, {n['band_Hz'][0]:.4g}–{n['band_Hz'][1]:.4g} Hz floor): "
              f"position {n['raw']['position_noise_m']:.3g} m, pressure "
              f"{n['raw']['pressure_noise_Pa']:.3g} Pa; the twin: "
              f"{e['position_noise_m']['value']:.3g} m, {e['pressure_noise_Pa']['value']:.3g} Pa")
