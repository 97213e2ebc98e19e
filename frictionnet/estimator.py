"""NumPy-only friction estimator: the trained 2-4-1 network (Eq. 12) as plain arrays.

This module imports NumPy and the standard library only (never torch), so a controller can
load and evaluate exported weights inside a real-time loop.

Weights file format (docs/SPEC.md §8), version 1
----------------------------------------
``.npz`` (loaded with ``allow_pickle=False``):

=================  ========  ==========================================================
key                shape     meaning
=================  ========  ==========================================================
``hidden``         (4, 3)    row j: weight on e1n, weight on e2n, bias of hidden node j
``output``         (5,)      four hidden-node weights, then the output bias
``input_offset``   (2,)      offsets of e1 = hydraulic force [N] and e2 = velocity [m/s]
``input_scale``    (2,)      scales of e1 [N] and e2 [m/s] (> 0)
``output_offset``  ()        output offset [N]
``output_scale``   ()        output scale [N] (> 0)
``format_version`` ()        integer, 1
``metadata``       ()        JSON object as a 0-d unicode string
=================  ========  ==========================================================

Normalisation: ``e_n = (e − input_offset) / input_scale`` and
``F̂A = output_offset + output_scale · tanh(...)``.

``.json``: one object with the same keys (arrays as nested lists, ``metadata`` as an object)
plus ``"format": "frictionnet-weights"``.
"""

from __future__ import annotations

import json
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ._io import atomic_path
from ._network_math import N_FLAT_WEIGHTS, network_forward
from ._version import __version__
from .errors import InputError

__all__ = ["NetworkEstimator", "TABLE1", "FORMAT_VERSION", "SUPPORTED_FORMAT_VERSIONS"]

FORMAT_VERSION = 1
SUPPORTED_FORMAT_VERSIONS = (1,)
_FORMAT_NAME = "frictionnet-weights"

_SHAPES: dict[str, tuple[int, ...]] = {
    "hidden": (4, 3),
    "output": (5,),
    "input_offset": (2,),
    "input_scale": (2,),
    "output_offset": (),
    "output_scale": (),
}
_REQUIRED_KEYS = (*_SHAPES, "format_version", "metadata")
#: Largest magnitude accepted for a weight, bias or normalisation value. Trained weights are
#: O(1–100) and scales O(1e-3–1e4); values beyond this are a corrupt file, and they could
#: overflow to inf − inf = NaN inside the network.
MAX_ABS_VALUE = 1e12

# Paper Table 1 (docs/SPEC.md §6): rows (weight on e1n, weight on e2n, bias);
# output: 4 weights, bias.
_TABLE1_HIDDEN = ((2.090, 0.6337, 2.326),
                  (-0.038, 3.712, -0.067),
                  (-3.085, -0.942, 3.561),
                  (0.675, 3.048, -0.198))
_TABLE1_OUTPUT = (1.093, -0.872, -1.812, 1.099, 0.872)

#: Default normalisation scales for the Table 1 weights (the paper does not publish them):
#: e1 scale = A·ps = 7.6576e-4 m² · 10 MPa [N], e2 scale = 0.7 m/s (≈ the paper trajectory's
#: 0.66 m/s peak speed), output scale = 400 N (≈ 1.15 × the default rig's 350 N breakaway).
TABLE1_FORCE_SCALE_N = 7.6576e-4 * 10e6
TABLE1_VELOCITY_SCALE_M_PER_S = 0.7
TABLE1_OUTPUT_SCALE_N = 400.0


def _as_float_array(name: str, value: Any, source: str) -> np.ndarray:
    """Validate one weight array: numeric dtype, expected shape, finite values."""
    arr = np.asarray(value)
    if arr.dtype == object or arr.dtype.kind not in "fiu":
        raise InputError(f"{source}: key '{name}': expected a numeric array, "
                         f"got dtype {arr.dtype}")
    expected = _SHAPES[name]
    if arr.shape != expected:
        raise InputError(f"{source}: key '{name}': expected shape {expected}, got {arr.shape}")
    arr = arr.astype(np.float64)
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{source}: key '{name}': contains NaN or infinite values")
    if np.any(np.abs(arr) > MAX_ABS_VALUE):
        raise InputError(f"{source}: key '{name}': value {float(np.max(np.abs(arr))):.3g} "
                         f"exceeds {MAX_ABS_VALUE:.0e} in magnitude (not a trained network)")
    return arr


def _json_numbers(value: Any, depth: int = 0) -> bool:
    """True if ``value`` is a JSON number or (nested, at most 3 deep) lists of numbers."""
    if isinstance(value, bool):
        return False
    if isinstance(value, int | float):
        return True
    if isinstance(value, list) and depth < 3:
        return all(_json_numbers(v, depth + 1) for v in value)
    return False


@dataclass(frozen=True, eq=False)
class NetworkEstimator:
    """The 2-4-1 tanh friction network (Eq. 12) with its normalisation, NumPy only.

    Parameters
    ----------
    hidden : array (4, 3)
        Hidden layer; row j = (weight on e1n, weight on e2n, bias).
    output : array (5,)
        Output layer: four hidden-node weights, then the bias.
    input_offset : array (2,)
        Offsets of the inputs: hydraulic force e1 [N], velocity e2 [m/s].
    input_scale : array (2,)
        Scales of the inputs [N], [m/s]; must be > 0.
    output_offset : float
        Output offset [N].
    output_scale : float
        Output scale [N]; must be > 0 (the network output tanh spans offset ± scale).
    metadata : dict
        Free JSON-serialisable information (training data, stopping reason, ...).
    source : str
        Where the weights came from (a file name, or ``"<memory>"``), used in error messages.

    Notes
    -----
    `estimate` is the scalar path for control loops (pure Python floats through
    `frictionnet._network_math.network_forward`); `estimate_array` is vectorised NumPy.
    `flat_weights` is the 23-float vector of ``_network_math`` for compiled kernels.
    """

    hidden: np.ndarray
    output: np.ndarray
    input_offset: np.ndarray
    input_scale: np.ndarray
    output_offset: float
    output_scale: float
    metadata: dict[str, Any] = field(default_factory=dict)
    source: str = "<memory>"

    def __post_init__(self) -> None:
        src = self.source
        values = {}
        for name in _SHAPES:
            values[name] = _as_float_array(name, getattr(self, name), src)
        for name in ("input_scale", "output_scale"):
            if not np.all(values[name] > 0):
                raise InputError(f"{src}: key '{name}': scales must be > 0, "
                                 f"got {values[name].tolist()}")
        if not isinstance(self.metadata, dict):
            raise InputError(f"{src}: key 'metadata': expected a JSON object, "
                             f"got {type(self.metadata).__name__}")
        try:
            json.dumps(self.metadata, allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise InputError(f"{src}: key 'metadata': not JSON-serialisable ({exc})") from None
        for name, arr in values.items():
            arr.setflags(write=False)
            if arr.ndim == 0:
                object.__setattr__(self, name, float(arr))
            else:
                object.__setattr__(self, name, arr)
        flat = (*self.hidden.ravel().tolist(), *self.output.tolist(),
                *self.input_offset.tolist(), *self.input_scale.tolist(),
                self.output_offset, self.output_scale)
        assert len(flat) == N_FLAT_WEIGHTS
        object.__setattr__(self, "_flat", tuple(float(v) for v in flat))

    # ------------------------------------------------------------------ evaluation
    @property
    def flat_weights(self) -> tuple[float, ...]:
        """The 23 floats in the layout of `frictionnet._network_math` (cached)."""
        return self._flat  # type: ignore[attr-defined]

    def estimate(self, force_N: float, velocity_m_per_s: float) -> float:
        """Friction estimate F̂A [N] for one hydraulic force [N] and velocity [m/s]."""
        return network_forward(force_N, velocity_m_per_s, self._flat)  # type: ignore[attr-defined]

    def estimate_array(self, force_N: np.ndarray, velocity_m_per_s: np.ndarray) -> np.ndarray:
        """Vectorised friction estimate F̂A [N] (broadcasts ``force_N`` and velocity)."""
        e1, e2 = np.broadcast_arrays(np.asarray(force_N, dtype=np.float64),
                                     np.asarray(velocity_m_per_s, dtype=np.float64))
        shape = e1.shape
        x = np.stack([(e1.ravel() - self.input_offset[0]) / self.input_scale[0],
                      (e2.ravel() - self.input_offset[1]) / self.input_scale[1]])
        h = np.tanh(self.hidden[:, :2] @ x + self.hidden[:, 2:3])
        out = np.tanh(self.output[:4] @ h + self.output[4])
        return (self.output_offset + self.output_scale * out).reshape(shape)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def table1(cls, *, input_offset: tuple[float, float] = (0.0, 0.0),
               input_scale: tuple[float, float] = (TABLE1_FORCE_SCALE_N,
                                                   TABLE1_VELOCITY_SCALE_M_PER_S),
               output_offset: float = 0.0,
               output_scale: float = TABLE1_OUTPUT_SCALE_N) -> NetworkEstimator:
        """The paper's Table 1 weights (docs/SPEC.md §6) as a built-in example weight set.

        The paper trained on normalised data but did not publish its normalisation, so the
        scales here are a documented choice, not the paper's: by default e1 is divided by the
        largest hydraulic force A·ps = 7657.6 N, e2 by 0.7 m/s (about the paper trajectory's
        peak speed) and the output is multiplied by 400 N (about 1.15 × the default rig's
        breakaway friction), all offsets zero.

        Parameters
        ----------
        input_offset : (float, float)
            Offsets of hydraulic force [N] and velocity [m/s].
        input_scale : (float, float)
            Scales of hydraulic force [N] and velocity [m/s].
        output_offset : float
            Output offset [N].
        output_scale : float
            Output scale [N].
        """
        return cls(hidden=np.array(_TABLE1_HIDDEN), output=np.array(_TABLE1_OUTPUT),
                   input_offset=np.array(input_offset, dtype=float),
                   input_scale=np.array(input_scale, dtype=float),
                   output_offset=output_offset, output_scale=output_scale,
                   metadata={"source": "paper Table 1",
                             "note": "normalisation scales chosen by frictionnet, "
                                     "not published in the paper"},
                   source="Table 1")

    # ------------------------------------------------------------------ files
    def _arrays(self) -> dict[str, Any]:
        return {"hidden": self.hidden, "output": self.output,
                "input_offset": self.input_offset, "input_scale": self.input_scale,
                "output_offset": self.output_offset, "output_scale": self.output_scale}

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (the ``.json`` weights format)."""
        d: dict[str, Any] = {"format": _FORMAT_NAME, "format_version": FORMAT_VERSION}
        for k, v in self._arrays().items():
            d[k] = v.tolist() if isinstance(v, np.ndarray) else float(v)
        d["metadata"] = self.metadata
        d["software_version"] = __version__
        return d

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the weights atomically; the format follows the suffix (``.npz`` or ``.json``).

        Returns
        -------
        Path
            The written file.
        """
        p = Path(path)
        suffix = p.suffix.lower()
        if suffix not in (".npz", ".json"):
            raise InputError(f"{p}: unsupported weights file suffix '{p.suffix}' "
                             "(expected .npz or .json)")
        with atomic_path(p) as tmp:
            if suffix == ".npz":
                arrays = {k: np.asarray(v, dtype=np.float64) for k, v in self._arrays().items()}
                with open(tmp, "wb") as fh:
                    np.savez(fh, **arrays, format_version=np.array(FORMAT_VERSION),
                             metadata=np.array(json.dumps(self.metadata, allow_nan=False)))
            else:
                tmp.write_text(json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n")
        return p

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> NetworkEstimator:
        """Read a weights file (``.npz`` or ``.json``), validating every key.

        Raises
        ------
        InputError
            Missing file or key, wrong shape, non-numeric or object array (which would need
            pickle), NaN/inf, non-positive scale, unsupported ``format_version``, metadata that
            is not a JSON object, or a file that is not a weights file at all.
        """
        p = Path(path)
        if p.is_dir():
            raise InputError(f"{p}: is a folder, expected a weights file (.npz or .json)")
        if not p.is_file():
            raise InputError(f"{p}: file not found")
        suffix = p.suffix.lower()
        if suffix == ".json":
            raw = cls._read_json(p)
        elif suffix == ".npz":
            raw = cls._read_npz(p)
        else:
            raise InputError(f"{p}: unsupported weights file suffix '{p.suffix}' "
                             "(expected .npz or .json)")
        for key in _REQUIRED_KEYS:
            if key not in raw:
                raise InputError(f"{p}: missing key '{key}'")
        version = raw["format_version"]
        if isinstance(version, np.ndarray):
            if version.shape != () or version.dtype.kind not in "iu":
                raise InputError(f"{p}: key 'format_version': expected an integer scalar")
            version = int(version)
        if isinstance(version, bool) or not isinstance(version, int) \
                or version not in SUPPORTED_FORMAT_VERSIONS:
            raise InputError(f"{p}: key 'format_version': unsupported version {version!r} "
                             f"(this frictionnet reads {list(SUPPORTED_FORMAT_VERSIONS)})")
        metadata = raw["metadata"]
        if not isinstance(metadata, dict):
            raise InputError(f"{p}: key 'metadata': expected a JSON object")
        return cls(**{k: raw[k] for k in _SHAPES}, metadata=metadata, source=str(p))

    @staticmethod
    def _read_json(p: Path) -> dict[str, Any]:
        try:
            raw = json.loads(p.read_text(encoding="utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise InputError(f"{p}: not a valid JSON weights file ({exc})") from None
        except RecursionError:
            raise InputError(f"{p}: not a valid JSON weights file (nested too deeply)") from None
        except ValueError as exc:  # e.g. an integer literal with thousands of digits
            raise InputError(f"{p}: not a valid JSON weights file ({exc})") from None
        if not isinstance(raw, dict):
            raise InputError(f"{p}: expected a JSON object at top level")
        if raw.get("format", _FORMAT_NAME) != _FORMAT_NAME:
            raise InputError(f"{p}: key 'format': expected '{_FORMAT_NAME}', "
                             f"got {raw.get('format')!r}")
        for key in _SHAPES:
            if key in raw:
                if not _json_numbers(raw[key]):
                    raise InputError(f"{p}: key '{key}': expected numbers of shape "
                                     f"{_SHAPES[key]} (JSON numbers, not strings, booleans "
                                     "or null)")
                try:
                    raw[key] = np.array(raw[key], dtype=np.float64)
                except (TypeError, ValueError, OverflowError):
                    raise InputError(f"{p}: key '{key}': expected numbers of shape "
                                     f"{_SHAPES[key]}") from None
        return raw

    @staticmethod
    def _read_npz(p: Path) -> dict[str, Any]:
        raw: dict[str, Any] = {}
        try:
            loaded = np.load(p, allow_pickle=False)
            if not isinstance(loaded, np.lib.npyio.NpzFile):
                raise InputError(f"{p}: not a valid .npz weights file (a single .npy array, "
                                 "expected a .npz archive of named arrays)")
            with loaded as npz:
                names = list(npz.files)
                for key in names:
                    try:
                        raw[key] = npz[key]
                    except ValueError as exc:
                        if "pickle" in str(exc).lower():
                            raise InputError(f"{p}: key '{key}': object array refused "
                                             "(loading it would need pickle)") from None
                        raise InputError(f"{p}: key '{key}': unreadable ({exc})") from None
        except InputError:
            raise
        except (zipfile.BadZipFile, OSError, EOFError, ValueError, KeyError) as exc:
            raise InputError(f"{p}: not a valid .npz weights file ({exc})") from None
        if "metadata" in raw:
            meta = raw["metadata"]
            if meta.shape != () or meta.dtype.kind != "U":
                raise InputError(f"{p}: key 'metadata': expected a 0-d JSON string, "
                                 f"got dtype {meta.dtype} shape {meta.shape}")
            try:
                raw["metadata"] = json.loads(str(meta))
            except json.JSONDecodeError as exc:
                raise InputError(f"{p}: key 'metadata': invalid JSON ({exc.msg})") from None
        return raw

    def __repr__(self) -> str:
        return (f"NetworkEstimator(source={self.source!r}, "
                f"input_scale={self.input_scale.tolist()}, output_scale={self.output_scale})")


#: The paper's Table 1 weights with the default documented normalisation (see `table1`).
TABLE1 = NetworkEstimator.table1()

