"""`load_estimator`: read any estimator file, network weights or parametric model."""

from __future__ import annotations

import os
from typing import Any

from .._io import check_input_file
from ..errors import InputError
from ._files import read_json_capped

__all__ = ["load_estimator"]


def load_estimator(path: str | os.PathLike[str]) -> Any:
    """Load a friction estimator from a file, whatever its kind.

    ``.npz`` files and JSON files with ``"format": "frictionnet-weights"`` (or no
    ``format``) are network weights (`NetworkEstimator.load`, versions 1 and 2); JSON files
    with ``"format": "frictionnet-estimator"`` are parametric baselines
    (`ParametricBaseline.save`, ``fit-baseline --json``), dispatched on their ``family``.

    Parameters
    ----------
    path : path-like
        The estimator file.

    Returns
    -------
    NetworkEstimator or ParametricBaseline
        Ready to use (``estimate``, ``estimate_array``, ``inputs``).

    Raises
    ------
    InputError
        Missing or unreadable file, unknown format, any invalid key (named in the message).
    """
    from ._baselines import baseline_from_dict
    from ._network import WEIGHTS_FORMAT, NetworkEstimator
    from ._parametric import ESTIMATOR_FORMAT

    p = check_input_file(path)
    suffix = p.suffix.lower()
    if suffix == ".npz":
        return NetworkEstimator.load(p)
    if suffix != ".json":
        raise InputError(f"{p}: unsupported estimator file suffix '{p.suffix}' "
                         "(expected .npz or .json)")
    raw = read_json_capped(p, what="estimator file")
    if not isinstance(raw, dict):
        raise InputError(f"{p}: expected a JSON object at top level")
    fmt = raw.get("format", WEIGHTS_FORMAT)
    if fmt == WEIGHTS_FORMAT:
        return NetworkEstimator.from_dict(raw, source=str(p))
    if fmt == ESTIMATOR_FORMAT:
        return baseline_from_dict(raw, source=str(p))
    raise InputError(f"{p}: key 'format': expected '{WEIGHTS_FORMAT}' (network weights) or "
                     f"'{ESTIMATOR_FORMAT}' (parametric model), got {fmt!r}")
