"""Private: the JSON sidecars the toolkit reads beside a data file (``LOG.json``,
``PATTERNS.json``), validated before any value is used.

A sidecar without the toolkit's ``format`` key (a data logger's own JSON, say), or of another
of its formats, is ignored with a warning. One of the expected format is checked key by key
(types, and the plausibility bounds of `frictionnet.bounds` for physical values); the first
bad key is refused in one line naming the file and the key (``rig.mass_kg``). Keys the toolkit does
not read are left alone; a null is an absent key.
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from .bounds import implausible
from .errors import InputError

__all__ = ["LOG_FORMAT", "PATTERNS_FORMAT", "read_sidecar", "check_sidecar"]

LOG_FORMAT = "frictionnet-log"
PATTERNS_FORMAT = "frictionnet-patterns"
_MAX_DELAY = 1000
_log = logging.getLogger("frictionnet.sidecar")

Check = Callable[[Any, str], str | None]   # (value, key) -> problem or None


def _number(quantity: str | None = None, *, low: float | None = None,
            positive: bool = False) -> Check:
    def check(v: Any, key: str) -> str | None:
        if isinstance(v, bool) or not isinstance(v, int | float):
            return f"expected a number, got {_show(v)}"
        try:
            x = float(v)
        except OverflowError:
            return f"{_short(v)} is not a finite number"
        if not math.isfinite(x):
            return f"{x!r} is not a finite number"
        if positive and not x > 0:
            return f"must be > 0, got {x:g}"
        if low is not None and x < low:
            return f"must be ≥ {low:g}, got {x:g}"
        return implausible(quantity, x) if quantity is not None else None
    return check


def _integer(low: int, high: int | None = None) -> Check:
    def check(v: Any, key: str) -> str | None:
        if isinstance(v, bool) or not isinstance(v, int):
            return f"expected an integer, got {_show(v)}"
        if v < low or (high is not None and v > high):
            top = f", ≤ {high}" if high is not None else ""
            return f"must be an integer ≥ {low}{top}, got {_short(v)}"
        return None
    return check


def _string(v: Any, key: str) -> str | None:
    return None if isinstance(v, str) else f"expected a string, got {_show(v)}"


def _boolean(v: Any, key: str) -> str | None:
    return None if isinstance(v, bool) else f"expected true or false, got {_show(v)}"


def _table(schema: Mapping[str, Check] | None = None, *, values: Check | None = None
           ) -> Check:
    """A JSON object; ``schema`` checks named keys, ``values`` every other key's value."""
    def check(v: Any, key: str) -> str | None:
        if not isinstance(v, dict):
            return f"expected an object, got {_show(v)}"
        for k, item in v.items():
            if item is None:
                continue
            sub = (schema or {}).get(k, values)
            if sub is None:
                continue
            problem = sub(item, f"{key}.{k}")
            if problem is not None:
                raise _Bad(f"{key}.{k}", problem)
        return None
    return check


def _numbers(v: Any, key: str) -> str | None:
    if not isinstance(v, list):
        return f"expected a list of numbers, got {_show(v)}"
    for i, x in enumerate(v):
        problem = _number()(x, key)
        if problem is not None:
            return f"item {i}: {problem}"
    return None


def _trajectory(v: Any, key: str) -> str | None:
    if isinstance(v, str):
        return None
    return _table({"t_knots_s": _numbers, "y_knots_m": _numbers, "name": _string})(v, key)


def _string_list(v: Any, key: str) -> str | None:
    if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
        return f"expected a list of strings, got {_show(v)}"
    return None


class _Bad(Exception):
    def __init__(self, key: str, problem: str) -> None:
        super().__init__(key, problem)
        self.key, self.problem = key, problem


_RIG = _table({
    "mass_kg": _number("mass_kg"), "area_m2": _number("area_m2"),
    "volume_m3": _number("volume_m3"), "bulk_modulus_Pa": _number("bulk_modulus_Pa"),
    "supply_pressure_Pa": _number("pressure_Pa"), "return_pressure_Pa": _number("pressure_Pa"),
    "valve_gain": _number(low=0.0), "leakage_m3_per_s_Pa": _number(low=0.0),
    "load_force_N": _number("force_N"), "delay_samples": _integer(0, _MAX_DELAY),
    "substeps": _integer(1), "y0_m": _number("position_m"),
})
_UNITS = _table(values=_string)

_SCHEMAS: dict[str, dict[str, Check]] = {
    LOG_FORMAT: {
        "format_version": _integer(1), "software_version": _string,
        "sample_period_s": _number("time_step_s"), "columns": _UNITS, "rig": _RIG,
        "controller": _table({"law_params": _table(values=_number()),
                              "deadzone": _table(values=_number())}),
        "valve": _table(), "friction": _table(), "sensors": _table(),
        "trajectory": _trajectory, "seed": _integer(0), "n_samples": _integer(0),
        "rig_config": _table(), "rig_file": _string,
    },
    PATTERNS_FORMAT: {
        "format_version": _integer(1), "software_version": _string,
        "method": _string,
        "params": _table({"cutoff_hz": _number(positive=True), "order": _integer(1, 12),
                          "edge": _integer(1), "window": _integer(3),
                          "polyorder": _integer(0)}),
        "mass_kg": _number("mass_kg"), "mass_std_kg": _number(low=0.0),
        "mass_source": _string,
        "area_m2": _number("area_m2"), "area_a_m2": _number("area_m2"),
        "area_b_m2": _number("area_m2"), "area_source": _string,
        "sample_period_s": _number("time_step_s"),
        "log_sample_period_s": _number("time_step_s"),
        "decimate": _integer(1), "filter_force": _boolean, "input": _string,
        "units": _UNITS, "columns_mapping": _UNITS, "columns": _UNITS,
        "source_log": _string, "force_source": _string, "velocity_source": _string,
        "cutoff_source": _string, "n_patterns": _integer(0), "warnings": _string_list,
        "rig": _RIG, "rig_config": _table(), "rig_file": _string,
    },
}



def check_sidecar(meta: Any, *, source: str | os.PathLike[str], expected: str,
                  what: str) -> dict[str, Any]:
    """The validated metadata, or ``{}`` (with a warning) when it is not the toolkit's.

    Parameters
    ----------
    meta : object
        The parsed JSON.
    source : path-like
        The file, named in messages.
    expected : str
        `LOG_FORMAT` or `PATTERNS_FORMAT`.
    what : str
        What the file is to the command, e.g. ``"the log's metadata"``.

    Raises
    ------
    InputError
        ``"{source}: key 'rig.mass_kg': expected a number, got str 'heavy'"``.
    """
    if not isinstance(meta, dict) or not isinstance(meta.get("format"), str) \
            or not meta["format"].startswith("frictionnet-"):
        found = ("no 'format' key" if isinstance(meta, dict) and "format" not in meta
                 else f"'format' is {_short(meta.get('format'))}" if isinstance(meta, dict)
                 else f"a JSON {type(meta).__name__}, not an object")
        _log.warning("%s: not frictionnet metadata (%s): ignored as %s", source, found, what)
        return {}
    if meta["format"] != expected:
        _log.warning("%s: a %s file, not %s (%r): ignored", source, meta["format"], what,
                     expected)
        return {}
    try:
        for key, check in _SCHEMAS[expected].items():
            value = meta.get(key)
            if value is None:
                continue
            problem = check(value, key)
            if problem is not None:
                raise _Bad(key, problem)
    except _Bad as bad:
        raise InputError(f"{source}: key {bad.key!r}: {bad.problem}") from None
    return meta


def read_sidecar(path: str | os.PathLike[str], *, expected: str, what: str
                 ) -> dict[str, Any]:
    """`check_sidecar` of the JSON file at ``path``; ``{}`` when there is none (a pipe or a
    folder there is refused by `read_json`).
    """
    from ._io import read_json

    p = Path(path)
    if not p.exists():
        return {}
    return check_sidecar(read_json(p), source=p, expected=expected, what=what)


def _show(v: Any) -> str:
    return f"{type(v).__name__} {_short(v)}"


def _short(v: Any) -> str:
    text = repr(v) if not isinstance(v, int) or abs(v) < 10**30 else f"an integer of " \
        f"{len(str(abs(v)))} digits"
    return text if len(text) <= 40 else text[:37] + "..."
