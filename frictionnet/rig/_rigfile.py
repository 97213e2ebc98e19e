"""The rig file (docs/SPEC.md §8.9): one TOML file describing an actuator, its sensors and its
controller, one table per parameter dataclass. Read with `tomllib` (``tomli`` on Python
3.10), written with ``tomli-w`` plus one comment line per key (its description and unit,
from the dataclass docstring).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import os
import re
import sys
import textwrap
from collections.abc import Mapping
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np

from ..bounds import AXIS_LIMITS, bound_of, implausible
from ..control import CascadeGains
from ..errors import InputError, ParameterError
from ..params import CylinderParams, ValveParams
from ._config import (
    FRICTION_MODELS,
    MAX_DELAY_SAMPLES,
    RIG_FORMAT_VERSION,
    Provenance,
    RigConfig,
    _table,
)
from ._sensors import SensorParams

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = ["load_rig", "save_rig", "rig_from_dict", "dumps_rig"]

#: table -> key -> quantity of `frictionnet.bounds.BOUNDS` its value must lie in (beyond the
#: dataclasses' own sign and ordering checks); a key not listed has no plausibility bound yet.
_BOUNDED: dict[str, dict[str, str]] = {
    "cylinder": {"mass_kg": "mass_kg", "area_m2": "area_m2", "volume_m3": "volume_m3",
                 "bulk_modulus_Pa": "bulk_modulus_Pa", "supply_pressure_Pa": "pressure_Pa",
                 "return_pressure_Pa": "pressure_Pa", "valve_gain": "valve_gain",
                 "leakage_m3_per_s_Pa": "leakage_m3_per_s_Pa", "load_force_N": "force_N"},
    "valve": {"ce_V": "voltage_V", "cd_V": "voltage_V", "u_max_V": "voltage_V",
              "spool_bandwidth_rad_per_s": "frequency_rad_per_s",
              "spool_damping": "damping_ratio"},
    "friction": {"coulomb_N": "force_N", "static_N": "force_N",
                 "stribeck_velocity_m_per_s": "velocity_m_per_s",
                 "smooth_sign_m_per_s": "velocity_m_per_s",
                 "stick_velocity_m_per_s": "velocity_m_per_s",
                 "sigma0_N_per_m": "stiffness_N_per_m", "sigma1_N_s_per_m": "damping_N_s_per_m",
                 "sigma2_N_s_per_m": "damping_N_s_per_m",
                 "viscous_N_s_per_m": "damping_N_s_per_m",
                 "stick_damping_N_s_per_m": "damping_N_s_per_m"},
    "sensors": {"position_noise_m": "position_m", "position_quantum_m": "position_m",
                "pressure_noise_Pa": "pressure_Pa", "pressure_quantum_Pa": "pressure_Pa",
                "pressure_filter_rad_per_s": "frequency_rad_per_s",
                "position_filter_rad_per_s": "frequency_rad_per_s",
                "velocity_filter_rad_per_s": "frequency_rad_per_s"},
    "controller": {"ts_s": "time_step_s", "eps_p_Pa": "pressure_Pa",
                   "v_fault_m_per_s": "velocity_m_per_s", "kp_per_s": "rate_per_s",
                   "lambda_per_s": "rate_per_s", "kd_N_s_per_m": "damping_N_s_per_m",
                   "lc_V": "voltage_V"},
}
_log = logging.getLogger(__name__)


def _derived(rig: RigConfig, ctx: _Context) -> None:
    """What the parameters imply, against `frictionnet.bounds.AXIS_LIMITS` (natural frequency,
    stroke, maximum speed) and `BOUNDS` (maximum force): exit 2 for an implausible one, a
    warning for a suspicious one; each names the keys it follows from.
    """
    c, v = rig.cylinder, rig.valve
    with np.errstate(all="ignore"):
        try:
            f_n = c.natural_frequency_rad_per_s / (2.0 * math.pi)
        except (OverflowError, ValueError, ZeroDivisionError):
            f_n = math.inf
        try:
            speed = c.max_speed_m_per_s(v.u_max_V - v.cd_V)
        except (OverflowError, ValueError, ZeroDivisionError):
            speed = math.inf
        stroke = 2.0 * c.volume_m3 / (2.0 * c.area_m2)
        force = c.area_m2 * (c.supply_pressure_Pa - c.return_pressure_Pa)
    keys_f = "bulk_modulus_Pa, volume_m3, area_m2 and mass_kg"
    checks = [
        ("natural_frequency_Hz", f_n, f"a hydraulic natural frequency of {f_n:.4g} Hz at "
                                      f"mid-stroke (from {keys_f})"),
        ("natural_frequency_low_Hz", f_n, f"a hydraulic natural frequency of {f_n:.4g} Hz "
                                          f"at mid-stroke (from {keys_f})"),
        ("stroke_m", stroke, f"a geometric stroke volume_m3/area_m2 of {stroke:.4g} m"),
        ("speed_m_per_s", speed, f"a maximum speed Ks·(u_max − cd)·√(ps − p0)/A of "
                                 f"{speed:.4g} m/s (from valve_gain, supply_pressure_Pa and "
                                 "area_m2, [valve] u_max_V, cd_V)"),
    ]
    problem = implausible("force_N", force)
    if problem is not None:
        ctx.fail("cylinder", None, f"the maximum force area_m2·(supply_pressure_Pa − "
                                   f"return_pressure_Pa): {problem}")
    suspicious = []
    for quantity, value, text in checks:       # every refusal before any warning
        lim = AXIS_LIMITS[quantity]
        level = lim.level(value) if math.isfinite(value) else "error"
        if level == "error":
            ctx.fail("cylinder", None, f"{text} is not plausible ({lim.why})")
        if level == "warn":
            suspicious.append(f"{text} is suspicious ({lim.why})")
    for text in suspicious:
        _log.warning("%s: [cylinder]: %s", ctx.source, text)


# -- reading -----------------------------------------------------------------------------

def load_rig(path: str | os.PathLike[str]) -> RigConfig:
    """Read a rig file.

    Parameters
    ----------
    path : path-like
        The TOML file.

    Returns
    -------
    RigConfig

    Raises
    ------
    InputError
        File missing or unreadable (or a pipe), TOML syntax error (with its line), unknown key,
        missing table or key, wrong type or non-physical value; the message names the file,
        the ``table.key`` and its line.
    """
    from .._io import check_input_file

    p = check_input_file(path, what="rig file")
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{p}: cannot read the rig file ({exc})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        # Python ≥ 3.14 has exc.lineno / exc.msg; before, the position ends the message
        msg = getattr(exc, "msg", None) or str(exc)
        line = getattr(exc, "lineno", None)
        m = re.search(r"\s*\(at line (\d+), column \d+\)$", msg)
        if m:
            line = line or int(m.group(1))
            msg = msg[: m.start()]
        where = f"line {line}: " if line else ""
        raise InputError(f"{p}: {where}TOML syntax error: {msg}") from None
    return rig_from_dict(data, source=str(p), text=text)


def rig_from_dict(data: Mapping[str, Any], *, source: str = "<rig>",
                  text: str | None = None) -> RigConfig:
    """Build a `RigConfig` from the rig-file layout (`RigConfig.to_dict`), checking it.

    Parameters
    ----------
    data : mapping
        The parsed file (tables as nested mappings).
    source : str
        File name for the messages.
    text : str, optional
        The file text, to give line numbers in the messages.

    Raises
    ------
    InputError
        As `load_rig`.
    """
    ctx = _Context(source, text)
    if not isinstance(data, Mapping):
        raise InputError(f"{source}: expected a table of tables")
    top_known = {"format_version", "cylinder", "valve", "friction", "sensors", "controller",
                 "identification"}
    for key in data:
        if key not in top_known:
            ctx.fail(None, key, f"unknown table or key (known: {', '.join(sorted(top_known))})")
    version = data.get("format_version", RIG_FORMAT_VERSION)
    if isinstance(version, bool) or not isinstance(version, int):
        ctx.fail(None, "format_version", f"must be an integer, got {version!r}")
    if version != RIG_FORMAT_VERSION:
        ctx.fail(None, "format_version",
                 f"unsupported version {version} (this frictionnet reads {RIG_FORMAT_VERSION})")
    for table in ("cylinder", "valve", "friction", "sensors", "controller"):
        if table not in data:
            ctx.fail(table, None, "missing table")
        if not isinstance(data[table], Mapping):
            ctx.fail(None, table, "must be a table")

    cylinder = ctx.build(CylinderParams, "cylinder", data["cylinder"])
    valve = ctx.build(ValveParams, "valve", data["valve"])
    fr = dict(data["friction"])
    model = fr.pop("model", None)
    if model is None:
        ctx.fail("friction", "model", f"missing key (one of {', '.join(FRICTION_MODELS)})")
    if not isinstance(model, str) or model not in FRICTION_MODELS:
        ctx.fail("friction", "model",
                 f"expected one of {', '.join(map(repr, FRICTION_MODELS))}, got {model!r}")
    friction = ctx.build(FRICTION_MODELS[model], "friction", fr)
    sensors = ctx.build(SensorParams, "sensors", data["sensors"])

    ctl = dict(data["controller"])
    believed_cyl = ctl.pop("cylinder", None)
    believed_valve = ctl.pop("valve", None)
    delay = ctl.pop("delay_samples", None)
    if delay is None:
        ctx.fail("controller", "delay_samples", "missing key")
    if isinstance(delay, bool) or not isinstance(delay, int):
        ctx.fail("controller", "delay_samples", f"must be an integer, got {delay!r}")
    if not 0 <= delay <= MAX_DELAY_SAMPLES:
        ctx.fail("controller", "delay_samples",
                 f"must be in [0, {MAX_DELAY_SAMPLES}] control periods, got {delay}")
    extra = ("delay_samples", "cylinder", "valve")
    gains = ctx.build(CascadeGains, "controller", ctl, extra_known=extra)
    controller_cylinder = None
    if believed_cyl is not None:
        controller_cylinder = ctx.override(cylinder, "controller.cylinder", believed_cyl)
    controller_valve = None
    if believed_valve is not None:
        controller_valve = ctx.override(valve, "controller.valve", believed_valve)

    provenance = None
    if "identification" in data:
        provenance = ctx.provenance(data["identification"])
    rig = RigConfig(cylinder=cylinder, valve=valve, friction=friction, sensors=sensors,
                    gains=gains, delay_samples=delay, controller_cylinder=controller_cylinder,
                    controller_valve=controller_valve, provenance=provenance)
    _derived(rig, ctx)
    return rig


class _Context:
    """Error messages naming the file, ``table.key`` and (when the text is known) the line."""

    def __init__(self, source: str, text: str | None) -> None:
        self.source = source
        self.lines = _key_lines(text) if text is not None else {}

    def fail(self, table: str | None, key: str | None, message: str) -> None:
        name = ".".join(v for v in (table, key) if v)
        # the key's line, else the line of a table of that name, else its table's header
        line = (self.lines.get((table or "", key or "")) or self.lines.get((name, ""))
                or (self.lines.get((table, "")) if table else None))
        where = f"line {line}: " if line else ""
        raise InputError(f"{self.source}: {where}{name}: {message}")

    def _values(self, cls: type, table: str, values: Mapping[str, Any],
                extra_known: tuple[str, ...] = ()) -> dict[str, Any]:
        """Checked keyword arguments of ``cls`` from ``values`` (types; unknown keys)."""
        if not isinstance(values, Mapping):
            self.fail(None, table, "must be a table")
        known = {f.name: f for f in fields(cls)}
        for key in values:
            if key not in known and key not in extra_known:
                self.fail(table, key, f"unknown key (known: {', '.join(known)})")
        return {key: self._value(table, key, known[key], values[key])
                for key in values if key in known}

    def _value(self, table: str, key: str, f: dataclasses.Field, value: Any) -> Any:
        kind = _field_kind(f)
        if kind == "int":
            if isinstance(value, bool) or not isinstance(value, int):
                self.fail(table, key, f"must be an integer, got {_show(value)}")
            return value
        if kind == "float":
            if isinstance(value, bool) or not isinstance(value, int | float):
                self.fail(table, key, f"must be a number, got {_show(value)}")
            try:
                out = float(value)
            except OverflowError:       # an integer of hundreds of digits
                self.fail(table, key, f"must be finite, got an integer of "
                                      f"{len(str(abs(value)))} digits")
            if not math.isfinite(out):
                self.fail(table, key, f"must be finite, got {value}")
            quantity = _BOUNDED.get(table.removeprefix("controller."), {}).get(key)
            if quantity is not None:
                b = bound_of(quantity)
                if not bool(b.contains(np.array([out]))[0]):
                    self.fail(table, key, f"{out:g} {b.unit} is not plausible (expected "
                                          f"{b.describe()}: {b.why})")
            return out
        return value  # pragma: no cover - every parameter field is int or float

    def build(self, cls: type, table: str, values: Mapping[str, Any],
              extra_known: tuple[str, ...] = ()) -> Any:
        """``cls(**values)`` with every required key present; errors name ``table.key``."""
        kwargs = self._values(cls, table, values, extra_known)
        for f in fields(cls):
            if f.name in kwargs:
                continue
            if not _optional(f):
                self.fail(table, f.name, "missing key")
            kwargs[f.name] = None  # an optional parameter that is absent is off
        return self._construct(cls, table, kwargs)

    def override(self, base: Any, table: str, values: Mapping[str, Any]) -> Any:
        """``base`` with the keys of ``values`` changed (a partial table)."""
        kwargs = self._values(type(base), table, values)
        return self._construct(type(base), table, {**_table(base), **kwargs})

    def _construct(self, cls: type, table: str, kwargs: dict[str, Any]) -> Any:
        try:
            obj = cls(**kwargs)
        except ParameterError as exc:
            key = exc.name.rsplit(".", 1)[-1]
            self.fail(table, key if key in kwargs or key in _names(cls) else None,
                      str(exc).split(": ", 1)[-1])
        return obj

    def provenance(self, values: Any) -> Provenance:
        if not isinstance(values, Mapping):
            self.fail(None, "identification", "must be a table")
        known = ("identified", "assumed", "source", "std")
        for key in values:
            if key not in known:
                self.fail("identification", key, f"unknown key (known: {', '.join(known)})")
        for key in ("identified", "assumed"):
            items = values.get(key, [])
            if not isinstance(items, list) or not all(isinstance(v, str) for v in items):
                self.fail("identification", key, "must be a list of \"table.key\" strings")
        source = values.get("source", "")
        if not isinstance(source, str):
            self.fail("identification", "source", f"must be a string, got {_show(source)}")
        std = values.get("std", {})
        if not isinstance(std, Mapping):
            self.fail("identification", "std", "must be a table of \"table.key\" = σ")
        for key, sigma in std.items():
            if isinstance(sigma, bool) or not isinstance(sigma, int | float):
                self.fail("identification.std", key, f"must be a number, got {_show(sigma)}")
        try:
            return Provenance(identified=tuple(values.get("identified", [])),
                              assumed=tuple(values.get("assumed", [])), source=source,
                              std=std)
        except ParameterError as exc:
            table, _, key = exc.name.rpartition(".")
            self.fail(table or None, key, str(exc).split(": ", 1)[-1])
            raise  # pragma: no cover


def _show(value: Any) -> str:
    return f"{type(value).__name__} {value!r}"


def _names(cls: type) -> set[str]:
    return {f.name for f in fields(cls)}


def _field_kind(f: dataclasses.Field) -> str:
    ann = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
    base = ann.replace("| None", "").replace("None |", "").strip()
    return {"float": "float", "int": "int"}.get(base, base)


def _optional(f: dataclasses.Field) -> bool:
    """A field that may be None (None = off): an absent key in the file."""
    ann = f.type if isinstance(f.type, str) else str(f.type)
    return "None" in ann


_HEADER = re.compile(r"^\s*\[\s*([A-Za-z0-9_.\-\" ]+?)\s*\]\s*(#.*)?$")
_KEY = re.compile(r"^\s*(\"[^\"]*\"|[A-Za-z0-9_\-]+)\s*=")


def _key_lines(text: str) -> dict[tuple[str, str], int]:
    """(table, key) -> 1-based line of its definition; (table, "") the table header."""
    out: dict[tuple[str, str], int] = {}
    table = ""
    for i, line in enumerate(text.splitlines(), start=1):
        m = _HEADER.match(line)
        if m:
            table = m.group(1).replace('"', "").replace(" ", "")
            out.setdefault((table, ""), i)
            continue
        m = _KEY.match(line)
        if m:
            out.setdefault((table, m.group(1).strip('"')), i)
    return out


# -- writing -----------------------------------------------------------------------------

def save_rig(rig: RigConfig, path: str | os.PathLike[str]) -> Path:
    """Write ``rig`` as a complete, commented rig file, atomically; returns the path."""
    from .._io import atomic_path

    if not isinstance(rig, RigConfig):
        raise ParameterError("rig", f"expected RigConfig, got {type(rig).__name__}")
    p = Path(path)
    with atomic_path(p) as tmp:
        tmp.write_text(rig.to_toml(), encoding="utf-8")
    return p


_TABLE_TITLES = {
    "cylinder": "Cylinder and valve flow (frictionnet.params.CylinderParams)",
    "valve": "Valve card: dead zone, saturation, spool dynamics (frictionnet.params.ValveParams)",
    "friction": "Friction of the rig (model = \"lugre\" | \"stribeck\", then its parameters)",
    "sensors": "Sensor noise, quantisation and filters (frictionnet.rig.SensorParams)",
    "controller": "Cascade controller: gains, control period, guards "
                  "(frictionnet.control.CascadeGains) and computation delay",
    "controller.cylinder": "What the controller believes about the cylinder, where it differs "
                           "from [cylinder]",
    "controller.valve": "What the controller believes about the valve, where it differs "
                        "from [valve]",
    "identification": "Provenance: which parameters were identified from data, which assumed",
    "identification.std": "Standard deviation of identified parameters (same units)",
}


def dumps_rig(rig: RigConfig) -> str:
    """The rig file text of ``rig`` (`RigConfig.to_toml`)."""
    import tomli_w

    def line(key: str, value: Any, comment: str | None) -> list[str]:
        text = tomli_w.dumps({key: value}).rstrip("\n")
        notes = textwrap.wrap(comment, width=96) if comment else []
        return [f"# {n}" for n in notes] + [text]

    def table(name: str, values: Mapping[str, Any], docs: Mapping[str, str],
              cls: type | None = None) -> list[str]:
        out = ["", f"# {_TABLE_TITLES[name]}", f"[{name}]"]
        for key, value in values.items():
            out += line(key, value, docs.get(key))
        for f in fields(cls) if cls is not None else ():
            if f.name not in values and _optional(f):  # an optional parameter that is off
                notes = textwrap.wrap(f"(optional, absent = off) {docs.get(f.name, '')}",
                                      width=96)
                out += [f"# {n}" for n in notes] + [f"# {f.name} = <{_field_kind(f)}>"]
        return out

    d = rig.to_dict()
    lines = ["# frictionnet rig file: one actuator, its sensors and its controller.",
             "# Keys are the parameter dataclass field names, SI units; an optional "
             "parameter that is off",
             "# (None) is an absent key. Read with frictionnet.rig.load_rig.",
             *line("format_version", d["format_version"], None)]
    lines += table("cylinder", d["cylinder"], _field_docs(CylinderParams))
    lines += table("valve", d["valve"], _field_docs(ValveParams), ValveParams)
    fr_docs = {"model": "Friction model: \"lugre\" (LuGre with Stribeck curve) or "
                        "\"stribeck\" (static Stribeck + viscous with a stick rule).",
               **_field_docs(type(rig.friction))}
    lines += table("friction", d["friction"], fr_docs)
    lines += table("sensors", d["sensors"], _field_docs(SensorParams), SensorParams)
    ctl = dict(d["controller"])
    believed = {k: ctl.pop(k) for k in ("cylinder", "valve") if k in ctl}
    ctl_docs = {**_field_docs(CascadeGains),
                "delay_samples": "Computation delay [whole control periods]: the command "
                                 "computed at sample k reaches the valve at k + delay_samples."}
    lines += table("controller", ctl, ctl_docs)
    if "cylinder" in believed:
        lines += table("controller.cylinder", believed["cylinder"], _field_docs(CylinderParams))
    if "valve" in believed:
        lines += table("controller.valve", believed["valve"], _field_docs(ValveParams))
    if "identification" in d:
        ident = dict(d["identification"])
        std = ident.pop("std", None)
        docs = {"identified": "Estimated from data (table.key).",
                "assumed": "Kept from the starting file or a datasheet, not estimated.",
                "source": "What the identified values come from."}
        lines += table("identification", ident, docs)
        if std:
            lines += table("identification.std", std, {})
    return "\n".join(lines) + "\n"


def _field_docs(cls: type) -> dict[str, str]:
    """Field name -> one-line description from the numpydoc ``Parameters`` section."""
    doc = cls.__doc__ or ""
    out: dict[str, str] = {}
    lines = doc.splitlines()
    names = _names(cls)
    i = 0
    while i < len(lines):
        m = re.match(r"^\s*([A-Za-z_][A-Za-z0-9_]*(?:\s*,\s*[A-Za-z_][A-Za-z0-9_]*)*)\s*:",
                     lines[i])
        if m and all(n.strip() in names for n in m.group(1).split(",")):
            indent = len(lines[i]) - len(lines[i].lstrip())
            body: list[str] = []
            j = i + 1
            while j < len(lines) and (not lines[j].strip()
                                      or len(lines[j]) - len(lines[j].lstrip()) > indent):
                if not lines[j].strip():
                    break
                body.append(lines[j].strip())
                j += 1
            text = " ".join(body)
            for n in m.group(1).split(","):
                out.setdefault(n.strip(), text)
            i = j
        else:
            i += 1
    return out
