"""Private: preparing a record like another (``prepare --like PATTERNS.json``), and telling
when two patterns files were prepared differently (`prepared_differently`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .._io import sidecar_json
from .._sidecar import PATTERNS_FORMAT, check_sidecar, read_sidecar
from ..errors import InputError

__all__ = ["LikeSettings", "like_settings", "prepared_differently"]

#: Canonical columns whose mapping and unit a record prepared ``--like`` another inherits
#: (truth columns are looked up under their own name, extra columns are not prepare's).
_MEASURED = ("t", "y", "pa", "pb", "force", "v")
_AREAS = ("area_m2", "area_a_m2", "area_b_m2")


@dataclass(frozen=True)
class LikeSettings:
    """How a patterns file was prepared, to prepare another record the same way.

    Attributes
    ----------
    path : Path
        The ``PATTERNS.json`` read.
    method : str
        Differentiation method.
    params : dict
        Its resolved parameters (the cut-off chosen from the first record, fixed).
    mass_kg : float
        Moving mass M [kg] (never re-estimated on the second record).
    areas : dict
        ``area_m2`` or ``area_a_m2``/``area_b_m2`` [m²] of a pressure log; empty for a force
        log.
    columns, units : dict
        Canonical column -> source column / unit, for the measured columns.
    decimate : int
        Decimation factor.
    filter_force : bool
        Whether the force channel was low-passed.
    input : str
        ``"pressures"`` or ``"force"``.
    mass_source : str
        Where the first record's mass came from.
    """

    path: Path
    method: str
    params: dict[str, Any]
    mass_kg: float
    areas: dict[str, float]
    columns: dict[str, str]
    units: dict[str, str]
    decimate: int
    filter_force: bool
    input: str
    mass_source: str


def _json_path(source: str | os.PathLike[str]) -> Path:
    p = Path(source)
    return p if p.suffix.lower() == ".json" else sidecar_json(p)


def like_settings(source: str | os.PathLike[str] | Any) -> LikeSettings:
    """The settings of a patterns file, from its ``PATTERNS.json`` (or a `Patterns`).

    Parameters
    ----------
    source : path-like or Patterns
        ``PATTERNS.json``, or the patterns file beside it, or patterns in memory.

    Raises
    ------
    InputError
        No such file, not the toolkit's patterns settings, or a key missing.
    """
    if isinstance(source, str | os.PathLike):
        path = _json_path(source)
        if not path.is_file():
            raise InputError(f"{path}: --like: file not found (the PATTERNS.json written "
                             "beside a patterns file by prepare)")
        meta = read_sidecar(path, expected=PATTERNS_FORMAT, what="--like's patterns settings")
        label = str(path)
    else:
        meta = dict(getattr(source, "metadata", source) or {})
        path, label = Path("patterns"), "patterns"
        meta = check_sidecar(meta, source=label, expected=PATTERNS_FORMAT, what="--like")
    if not meta:
        raise InputError(f"{label}: --like: not a frictionnet PATTERNS.json")
    for key in ("method", "params", "mass_kg", "input"):
        if meta.get(key) is None:
            raise InputError(f"{label}: --like: key {key!r} missing (a PATTERNS.json written "
                             "by prepare has it)")
    params = {k: v for k, v in meta["params"].items() if v is not None}
    if meta["method"] == "butter-central" and "cutoff_hz" not in params:
        raise InputError(f"{label}: --like: key 'params.cutoff_hz' missing")
    areas = {k: float(meta[k]) for k in _AREAS if meta.get(k) is not None}
    if meta["input"] == "pressures" and not areas:
        raise InputError(f"{label}: --like: a pressure log's patterns without 'area_m2' (or "
                         "'area_a_m2'/'area_b_m2')")
    pick = {"columns": meta.get("columns_mapping") or {}, "units": meta.get("units") or {}}
    return LikeSettings(
        path=path, method=str(meta["method"]), params=params, mass_kg=float(meta["mass_kg"]),
        areas=areas if meta["input"] == "pressures" else {},
        columns={k: v for k, v in pick["columns"].items() if k in _MEASURED},
        units={k: v for k, v in pick["units"].items() if k in _MEASURED},
        decimate=int(meta.get("decimate") or 1),
        filter_force=bool(meta.get("filter_force", True)), input=str(meta["input"]),
        mass_source=str(meta.get("mass_source") or "unknown"))


def _metadata(source: Any) -> tuple[dict[str, Any], str, str | None]:
    """(validated metadata, name, its PATTERNS.json) of a path, `Patterns` or mapping."""
    if isinstance(source, str | os.PathLike):
        side = _json_path(source)
        meta = read_sidecar(side, expected=PATTERNS_FORMAT, what="the patterns' settings")
        return meta, str(source), str(side)
    meta = getattr(source, "metadata", source)
    return (dict(meta) if isinstance(meta, Mapping) else {}), "patterns", None


def _differ(a: Any, b: Any) -> bool:
    if isinstance(a, int | float) and isinstance(b, int | float) \
            and not isinstance(a, bool) and not isinstance(b, bool):
        return not math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=0.0)
    return a != b


def _show(value: Any, unit: str = "") -> str:
    if value is None:
        return "none"
    if isinstance(value, float):
        return f"{value:.6g}{unit}"
    return f"{value}{unit}"


def prepared_differently(reference: Any, other: Any, *,
                         names: tuple[str, str] | None = None) -> str | None:
    """One sentence naming how ``other`` was prepared unlike ``reference``, or None.

    Compared (from each ``PATTERNS.json``): the differentiation method and its parameters
    (cut-off, order, window), whether the force was filtered, the mass, the area(s), the
    input (pressures or force), the units of the measured columns and the decimation; and
    whether ``other``'s mass was fitted on ``other`` itself (``prepare --estimate-mass``),
    which makes scores on it not held-out.

    Parameters
    ----------
    reference, other : path-like, Patterns or mapping
        The training patterns and the validation patterns (a file, its ``PATTERNS.json``,
        patterns in memory or their metadata).
    names : (str, str), optional
        How to name them in the sentence (default: their paths).

    Returns
    -------
    str or None
        ``"--validate Q.csv was prepared differently from P.csv: cut-off 30 Hz, not
        84.57 Hz; mass 26.9 kg, not 20.66 kg (prepare it with --like P.json)"``.
    """
    ref, ref_name, ref_json = _metadata(reference)
    oth, oth_name, _ = _metadata(other)
    if names is not None:
        ref_name, oth_name = names
    if not ref:
        return None     # nothing to compare with
    if not oth:
        return (f"--validate {oth_name} has no PATTERNS.json: how it was prepared (filter, "
                f"mass, units) cannot be compared with {ref_name}")
    diffs: list[str] = []

    def compare(label: str, a: Any, b: Any, unit: str = "") -> None:
        if _differ(a, b):
            diffs.append(f"{label} {_show(b, unit)}, not {_show(a, unit)}")

    compare("method", ref.get("method"), oth.get("method"))
    rp, op = ref.get("params") or {}, oth.get("params") or {}
    for key, label, unit in (("cutoff_hz", "cut-off", " Hz"), ("order", "filter order", ""),
                             ("window", "window", " samples"),
                             ("polyorder", "polynomial order", "")):
        if key in rp or key in op:
            compare(label, rp.get(key), op.get(key), unit)
    compare("force filtering", ref.get("filter_force", True), oth.get("filter_force", True))
    compare("mass", ref.get("mass_kg"), oth.get("mass_kg"), " kg")
    for key in _AREAS:
        if ref.get(key) is not None or oth.get(key) is not None:
            compare(key.replace("_m2", "").replace("_", " "), ref.get(key), oth.get(key),
                    " m²")
    compare("input", ref.get("input"), oth.get("input"))
    ru, ou = ref.get("units") or {}, oth.get("units") or {}
    for col in _MEASURED:
        if col in ru and col in ou:
            compare(f"unit of {col!r}", ru[col], ou[col])
    compare("decimation", ref.get("decimate", 1), oth.get("decimate", 1))
    source = str(oth.get("mass_source") or "")
    if source.startswith("estimated"):
        diffs.append("its mass was fitted on the validation record itself "
                     "(prepare --estimate-mass): scores on it are not held-out")
    if not diffs:
        return None
    like = f" (prepare it with --like {ref_json})" if ref_json else ""
    return (f"--validate {oth_name} was prepared differently from {ref_name}: "
            f"{'; '.join(diffs)}{like}")
