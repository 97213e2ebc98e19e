"""``frictionnet rig init|show``: write and inspect rig files; the ``--rig`` option of the other
commands (`add_rig_option`, `rig_from_args`).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from ..errors import InputError
from ._common import nonnegative_float

__all__ = ["add_parser", "run", "add_rig_option", "rig_from_args", "GAIN_OPTIONS",
           "friction_override",
           "reference_from_option", "derived_figures"]

#: ``--preset`` name -> description
_PRESETS = {"paper": "the paper's test bench (SPEC §2-3): 20.66 kg, LuGre friction, no delay"}


def add_rig_option(p: argparse.ArgumentParser, what: str = "the simulated rig") -> None:
    """Add ``--rig RIG.toml`` to a sub-command's parser."""
    p.add_argument("--rig", metavar="RIG.toml", default=None,
                   help=f"rig file for {what} (default: the paper's rig; see `frictionnet rig "
                        f"init`); options given on the command line override it")


def rig_from_args(args: argparse.Namespace,
                  gain_options: dict[str, tuple[str, str]] | None = None) -> Any:
    """The rig of ``--rig`` (or the paper's), with the gain options that were given applied.

    Parameters
    ----------
    args : Namespace
        Parsed options; ``args.rig`` is the file or None.
    gain_options : dict, optional
        `CascadeGains` field -> (attribute of ``args``, option name), e.g.
        ``{"lambda_per_s": ("lam", "--lambda")}``; an attribute that is None (option not
        given) keeps the file's value.

    Returns
    -------
    RigConfig
    """
    from ..errors import ParameterError
    from ..rig import load_rig, paper_rig

    rig = paper_rig() if getattr(args, "rig", None) is None else load_rig(args.rig)
    options = gain_options or {}
    changes = {name: getattr(args, attr) for name, (attr, _) in options.items()
               if getattr(args, attr, None) is not None}
    if changes:
        try:
            rig = rig.with_gains(**changes)
        except ParameterError as exc:
            field = exc.name.rsplit(".", 1)[-1]
            option = options[field][1] if field in options else field
            text = str(exc).split(": ", 1)[-1]
            if field not in changes and "ts_s" in changes:   # a gain × ts rule broken by --ts
                raise InputError(f"{options['ts_s'][1]} {changes['ts_s']:g}: the rig's "
                                 f"{field} {text}") from None
            raise InputError(f"{option}: {text}") from None
    return rig


#: The gain options of simulate / evaluate: CascadeGains field -> (attribute, option).
GAIN_OPTIONS = {"lambda_per_s": ("lam", "--lambda"), "ts_s": ("ts", "--ts"),
                "kp_per_s": ("kp", "--kp"), "kd_N_s_per_m": ("kd", "--kd")}


def friction_override(rig: Any, model: str | None) -> Any:
    """``rig`` with the ``--friction`` model: kept when it is the rig's, else its defaults."""
    from ..rig import FRICTION_MODELS

    if model is None or rig.friction.name == model:
        return rig
    return rig.replace(friction=FRICTION_MODELS[model]())


def reference_from_option(value: str, rig: Any) -> Any:
    """The ``--trajectory REF.csv`` reference, checked against the rig (stroke, speed, force)."""
    from ..trajectory import read_reference_csv

    path = Path(value)
    if path.suffix.lower() != ".csv":
        raise InputError(f"--trajectory {value!r}: expected paper, excitation or a .csv file "
                         f"of t [s], yd [m]")
    traj = read_reference_csv(path)
    traj.check_within(rig.cylinder, rig.valve)
    return traj


def derived_figures(rig: Any) -> dict[str, float]:
    """Figures that follow from a rig's parameters (for ``rig show`` and the reports)."""
    c, v = rig.cylinder, rig.valve
    omega = c.natural_frequency_rad_per_s
    out = {
        "natural_frequency_rad_per_s": omega,
        "natural_frequency_Hz": omega / (2.0 * math.pi),
        "max_force_N": c.max_force_N,
        "singular_position_m": c.singular_position_m,
        "max_speed_m_per_s": c.max_speed_m_per_s(v.u_max_V - v.cd_V),
        "loop_rate_Hz": 1.0 / rig.gains.ts_s,
        "delay_s": rig.delay_samples * rig.gains.ts_s,
    }
    if v.spool_order > 0:
        out["spool_bandwidth_Hz"] = v.spool_bandwidth_rad_per_s / (2.0 * math.pi)
    return out


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``rig`` with its sub-commands ``init`` and ``show``."""
    p = sub.add_parser("rig", help="write (init) or inspect (show) a rig file (TOML)",
                       description="A rig file describes one actuator (cylinder, valve, "
                                   "friction), its sensors and its controller; --rig FILE "
                                   "makes simulate, evaluate, demo, prepare and stability use "
                                   "it instead of the paper's rig.")
    rs = p.add_subparsers(dest="rig_command", metavar="ACTION", required=True,
                          parser_class=type(p))
    pi = rs.add_parser("init", help="write a complete, commented rig file",
                       description="Write a complete rig file with every key commented "
                                   "(description and unit), from a preset.")
    pi.add_argument("--out", required=True, metavar="RIG.toml", help="file to write (.toml)")
    pi.add_argument("--preset", choices=tuple(_PRESETS), default="paper",
                    help="values to start from: " + "; ".join(f"{k}: {v}"
                                                              for k, v in _PRESETS.items()))
    ps = rs.add_parser("show", help="print a rig file with derived figures and stability",
                       description="Check a rig file and print it with derived figures "
                                   "(natural frequency, max force, singular stroke, max speed) "
                                   "and the Lyapunov stability report for its gains.")
    ps.add_argument("file", metavar="RIG.toml", help="the rig file")
    ps.add_argument("--friction-error", type=nonnegative_float, default=1000.0, metavar="N",
                    help="bound of the friction-estimate error for the stability report [N] "
                         "(default 1000, as `frictionnet stability`)")
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``rig init`` or ``rig show``."""
    if args.rig_command == "init":
        return _init(args)
    return _show(args)


def _init(args: argparse.Namespace) -> int:
    from .._io import check_output_file
    from ..rig import paper_rig, save_rig

    out = Path(args.out)
    if out.suffix.lower() != ".toml":
        raise InputError(f"{out}: --out: expected a .toml file name")
    check_output_file(out, option="--out")
    rig = {"paper": paper_rig}[args.preset]()
    save_rig(rig, out)
    print(f"wrote {out} (preset {args.preset}); check it with `frictionnet rig show {out}`")
    return 0


def _show(args: argparse.Namespace) -> int:
    from ..control import stability_report
    from ..errors import ParameterError
    from ..rig import load_rig

    rig = load_rig(args.file)
    try:
        report = stability_report(rig.gains, rig.cylinder, args.friction_error)
    except ParameterError as exc:
        raise InputError(f"--friction-error: {str(exc).split(': ', 1)[-1]}") from None
    fig = derived_figures(rig)
    print(f"# {args.file} (checked)")
    print(rig.to_toml().rstrip("\n"))
    print("\n# derived figures")
    print(f"hydraulic natural frequency at mid-stroke  {fig['natural_frequency_rad_per_s']:.4g} "
          f"rad/s ({fig['natural_frequency_Hz']:.4g} Hz)")
    print(f"max hydraulic force A·(ps − p0)            {fig['max_force_N']:.6g} N")
    print(f"singular position v/(2A)                   ±{fig['singular_position_m']:.4g} m "
          f"(usable stroke ±{0.9 * fig['singular_position_m']:.4g} m)")
    print(f"no-load speed at full opening              {fig['max_speed_m_per_s']:.4g} m/s")
    print(f"control rate                               {fig['loop_rate_Hz']:.6g} Hz, "
          f"computation delay {rig.delay_samples} sample(s) = {fig['delay_s'] * 1e3:.4g} ms")
    if "spool_bandwidth_Hz" in fig:
        print(f"valve spool                                order {rig.valve.spool_order}, "
              f"{fig['spool_bandwidth_Hz']:.4g} Hz")
    else:
        print("valve spool                                ideal (no dynamics)")
    believed = [name for name, value in (("cylinder", rig.controller_cylinder),
                                         ("valve", rig.controller_valve)) if value is not None]
    print("controller model                           "
          + (f"differs from the rig ({', '.join(believed)})" if believed else "the rig's"))
    if rig.provenance is not None:
        prov = rig.provenance
        print("identified                                 "
              + (", ".join(prov.identified) or "none")
              + (f"  (from {prov.source})" if prov.source else ""))
        print("assumed                                    " + (", ".join(prov.assumed) or "none"))
    print("\n# stability (Eq. 14-22)")
    print(report.format())
    return 0
