"""NumPy-only friction estimator: a trained friction network (any `NetSpec`) as plain arrays.

Imports NumPy and the standard library only (never torch), so a controller can load and
evaluate exported weights inside a real-time loop. `NetworkEstimator` reads and writes the
weights file (``.npz`` or ``.json``, format version 2, docs/SPEC.md §8.5).
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._io import atomic_path, check_input_file
from .._version import __version__
from ..errors import InputError, ParameterError
from ._base import PAPER_INPUTS, EstimatorBase
from ._files import NpzReader, read_json_capped
from ._netspec import NetSpec, network_forward, scalar_forward
from ._sklearn import PredictorMixin, input_columns

__all__ = ["NetworkEstimator", "TABLE1", "FORMAT_VERSION", "WEIGHTS_FORMAT", "MAX_ABS_VALUE"]

#: Version of the weights file format (`NetworkEstimator.save` writes it, `load` reads only it).
FORMAT_VERSION = 2
#: Value of the ``format`` key of a JSON weights file.
WEIGHTS_FORMAT = "frictionnet-weights"

_NORM_KEYS = ("input_offset", "input_scale", "output_offset", "output_scale")
#: Largest magnitude accepted for a weight, bias or normalisation value. Trained weights are
#: O(1–100) and scales O(1e-3–1e4); values beyond this are a corrupt file, and they could
#: overflow to inf − inf = NaN inside the network.
MAX_ABS_VALUE = 1e12

# Paper Table 1 (docs/SPEC.md §6): rows (weight on e1n, weight on e2n, bias); output: 4
# weights, bias.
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


#: Largest network (flat weights) whose scalar forward pass is unrolled (`scalar_forward`);
#: bigger ones call `network_forward` (the same arithmetic, bit-identical, slower).
_MAX_UNROLLED = 2048


def _looped_forward(spec: NetSpec, flat: tuple[float, ...]) -> Any:
    arch, buf = spec.arch, [0.0] * spec.buffer_size

    def f(*x: float) -> float:
        return network_forward(x, flat, arch, buf)

    return f


def _layer_key(k: int) -> str:
    return f"layer{k}_weight"


def _expected_shapes(spec: NetSpec) -> dict[str, tuple[int, ...]]:
    shapes = {_layer_key(k): (n_cur, n_prev + 1)
              for k, (_, n_prev, n_cur) in enumerate(spec.layer_slices())}
    shapes.update({"input_offset": (spec.n_inputs,), "input_scale": (spec.n_inputs,),
                   "output_offset": (), "output_scale": ()})
    return shapes


def _as_float_array(name: str, value: Any, expected: tuple[int, ...], source: str
                    ) -> np.ndarray:
    """Validate one weight array: numeric dtype, expected shape, finite, bounded values."""
    arr = np.asarray(value)
    if arr.dtype == object or arr.dtype.kind not in "fiu":
        raise InputError(f"{source}: key '{name}': expected a numeric array, "
                         f"got dtype {arr.dtype}")
    if arr.shape != expected:
        raise InputError(f"{source}: key '{name}': expected shape {expected}, got {arr.shape}")
    arr = np.array(arr, dtype=np.float64)  # a private, writable copy
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{source}: key '{name}': contains NaN or infinite values")
    if np.any(np.abs(arr) > MAX_ABS_VALUE):
        raise InputError(f"{source}: key '{name}': value {float(np.max(np.abs(arr))):.3g} "
                         f"exceeds {MAX_ABS_VALUE:.0e} in magnitude (not a trained network)")
    arr.setflags(write=False)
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


def _spec_from(value: Any, source: str) -> NetSpec:
    try:
        return NetSpec.from_dict(value)
    except ParameterError as exc:
        raise InputError(f"{source}: key 'spec': {exc}") from None


def _version_from(value: Any, source: str) -> int:
    if isinstance(value, np.ndarray):
        if value.shape != () or value.dtype.kind not in "iu":
            raise InputError(f"{source}: key 'format_version': expected an integer scalar")
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, int) or value != FORMAT_VERSION:
        raise InputError(f"{source}: key 'format_version': unsupported version {value!r} "
                         f"(this frictionnet reads [{FORMAT_VERSION}])")
    return value


@dataclass(frozen=True, eq=False, init=False, repr=False)
class NetworkEstimator(EstimatorBase, PredictorMixin):
    """A friction network (`NetSpec`) with its normalisation, NumPy only.

    Parameters
    ----------
    layers : sequence of arrays
        One array per layer, first hidden layer first, the output neuron last; layer k has
        shape (n_cur, n_prev + 1): row j = weights of neuron j on the previous layer's
        outputs, then its bias. For the paper's net: (4, 3) and (1, 5).
    input_offset, input_scale : array (n_in,)
        Normalisation of each input in ``spec.inputs`` order (force [N], velocity [m/s],
        position [m]); scales must be > 0.
    output_offset : float
        Output offset [N].
    output_scale : float
        Output scale [N]; must be > 0 (with a tanh output the estimate spans offset ± scale).
    spec : NetSpec
        Architecture; default the paper's 2-4-1 (force, velocity) tanh network.
    metadata : dict
        Free JSON-serialisable information (training data, stopping reason, ...).
    source : str
        Where the weights came from (a file name, or ``"<memory>"``), used in error messages.

    Notes
    -----
    `estimate` (the paper's call) and `estimate_vector` / `estimate_inputs` are the scalar
    paths for control loops: pure Python floats through `scalar_forward`, bit-identical to
    `network_forward` on `flat_weights`. `estimate_array` is vectorised NumPy (agrees to
    ~1e-13 relative); `predict`, `score` (R²) and `rms_error` [N] are its scikit-learn forms
    (``X`` an (n, n_in) array in ``spec.inputs`` order, or a table with those columns).
    `flat_weights`, `arch` and `input_codes` are what a compiled kernel needs. Instances are
    immutable (read-only arrays; ``dataclasses.replace`` works).
    """

    spec: NetSpec
    layers: tuple[np.ndarray, ...]
    input_offset: np.ndarray
    input_scale: np.ndarray
    output_offset: float
    output_scale: float
    metadata: dict[str, Any]
    source: str

    def __init__(self, *, layers: Sequence[Any], input_offset: Any, input_scale: Any,
                 output_offset: Any, output_scale: Any, spec: NetSpec | None = None,
                 metadata: dict[str, Any] | None = None, source: str = "<memory>") -> None:
        src = str(source)
        spec = NetSpec() if spec is None else spec
        if not isinstance(spec, NetSpec):
            raise InputError(f"{src}: spec must be a NetSpec, got {type(spec).__name__}")
        shapes = _expected_shapes(spec)
        layers = list(layers)
        if len(layers) != len(spec.hidden) + 1:
            raise InputError(f"{src}: expected {len(spec.hidden) + 1} layers for "
                             f"{spec.name}, got {len(layers)}")
        put = object.__setattr__
        put(self, "spec", spec)
        put(self, "layers", tuple(_as_float_array(_layer_key(k), w, shapes[_layer_key(k)], src)
                                  for k, w in enumerate(layers)))
        norm = {}
        for name, value in zip(_NORM_KEYS, (input_offset, input_scale, output_offset,
                                            output_scale), strict=True):
            norm[name] = _as_float_array(name, value, shapes[name], src)
        for name in ("input_scale", "output_scale"):
            if not np.all(norm[name] > 0):
                raise InputError(f"{src}: key '{name}': scales must be > 0, "
                                 f"got {norm[name].tolist()}")
        metadata = {} if metadata is None else metadata
        if not isinstance(metadata, dict):
            raise InputError(f"{src}: key 'metadata': expected a JSON object, "
                             f"got {type(metadata).__name__}")
        try:
            json.dumps(metadata, allow_nan=False)
        except (TypeError, ValueError, RecursionError) as exc:
            raise InputError(f"{src}: key 'metadata': not JSON-serialisable ({exc})") from None
        put(self, "input_offset", norm["input_offset"])
        put(self, "input_scale", norm["input_scale"])
        put(self, "output_offset", float(norm["output_offset"]))
        put(self, "output_scale", float(norm["output_scale"]))
        put(self, "metadata", metadata)
        put(self, "source", src)
        flat = [v for w in self.layers for v in w.ravel().tolist()]
        flat += [*self.input_offset.tolist(), *self.input_scale.tolist(),
                 self.output_offset, self.output_scale]
        put(self, "_flat", tuple(float(v) for v in flat))
        assert len(self._flat) == spec.n_flat
        if spec.n_flat <= _MAX_UNROLLED:
            f = scalar_forward(spec, self._flat)
        else:  # unrolling a big net costs seconds and ~1.5 kB per weight: loop instead
            f = _looped_forward(spec, self._flat)
        put(self, "_f", f)
        paper: Any = None
        if spec.inputs == PAPER_INPUTS:
            paper = f
        elif spec.inputs == ("velocity",):
            paper = lambda force_N, velocity_m_per_s: f(velocity_m_per_s)  # noqa: E731
        elif spec.inputs == ("force",):
            paper = lambda force_N, velocity_m_per_s: f(force_N)  # noqa: E731
        elif spec.inputs == ("velocity", "force"):
            paper = lambda force_N, velocity_m_per_s: f(velocity_m_per_s, force_N)  # noqa: E731
        put(self, "_paper", paper)
        if paper is not None:   # the paper's call without a method in between (control loops)
            put(self, "estimate", paper)

    # ------------------------------------------------------------------ description
    @property
    def inputs(self) -> tuple[str, ...]:  # type: ignore[override]
        """Input names, in the order the network reads them (``spec.inputs``)."""
        return self.spec.inputs

    @property
    def flat_weights(self) -> tuple[float, ...]:
        """The flat weight vector in `NetSpec`'s layout (Python floats, cached)."""
        return self._flat

    @property
    def arch(self) -> tuple[int, ...]:
        """`NetSpec.arch` (what `network_forward` takes)."""
        return self.spec.arch

    @property
    def input_codes(self) -> tuple[int, ...]:
        """`NetSpec.input_codes`: index in `INPUT_NAMES` of each input."""
        return self.spec.input_codes

    # ------------------------------------------------------------------ evaluation
    def estimate(self, force_N: float, velocity_m_per_s: float) -> float:
        """Friction estimate F̂A [N] for one applied force [N] and velocity [m/s] (the
        paper's call; a network that also reads the position refuses it).
        """
        paper = self._paper
        if paper is None:
            raise InputError(f"NetworkEstimator: {self.spec.name} reads "
                             f"{', '.join(self.inputs)}; use estimate_inputs(...) or "
                             "estimate_vector(...)")
        return paper(force_N, velocity_m_per_s)

    def _scalar(self, *x: float) -> float:
        return self._f(*x)

    def estimate_vector(self, x: Sequence[float]) -> float:
        """F̂A [N] from the inputs as one sequence, in ``spec.inputs`` order."""
        if len(x) != self.spec.n_inputs:
            raise InputError(f"NetworkEstimator: expected {self.spec.n_inputs} inputs "
                             f"({', '.join(self.inputs)}), got {len(x)}")
        return self._f(*x)

    def predict(self, X: Any) -> np.ndarray:
        """Friction estimate F̂A [N] for every row of ``X`` (an (n, n_in) array whose columns
        are ``spec.inputs`` in order, or a table with those columns).
        """
        return self._columns(list(np.broadcast_arrays(
            *input_columns(X, self.inputs, who="NetworkEstimator"))))

    def _columns(self, cols: list[np.ndarray]) -> np.ndarray:
        shape = cols[0].shape
        x = np.stack([c.ravel() for c in cols])
        x = (x - self.input_offset[:, None]) / self.input_scale[:, None]
        codes = self.spec.arch[:2]
        last = len(self.layers) - 1
        for k, w in enumerate(self.layers):
            x = w[:, :-1] @ x + w[:, -1:]
            if (codes[0] if k < last else codes[1]) == 0:
                x = np.tanh(x)
        return (self.output_offset + self.output_scale * x[0]).reshape(shape)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_flat(cls, spec: NetSpec, weights: Sequence[float], *,
                  metadata: dict[str, Any] | None = None,
                  source: str = "<memory>") -> NetworkEstimator:
        """From a flat weight vector in `NetSpec`'s layout (e.g. a trained torch module's)."""
        w = np.asarray(weights, dtype=np.float64)
        if w.shape != (spec.n_flat,):
            raise InputError(f"{source}: expected {spec.n_flat} flat weights for "
                             f"{spec.name}, got shape {w.shape}")
        layers = [w[sl].reshape(n_cur, n_prev + 1) for sl, n_prev, n_cur in spec.layer_slices()]
        norm = spec.normalisation_slices()
        return cls(spec=spec, layers=layers, input_offset=w[norm["input_offset"]],
                   input_scale=w[norm["input_scale"]],
                   output_offset=float(w[norm["output_offset"]][0]),
                   output_scale=float(w[norm["output_scale"]][0]),
                   metadata=metadata, source=source)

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
        return cls(spec=NetSpec(), layers=[np.array(_TABLE1_HIDDEN),
                                           np.array([_TABLE1_OUTPUT])],
                   input_offset=np.array(input_offset, dtype=float),
                   input_scale=np.array(input_scale, dtype=float),
                   output_offset=output_offset, output_scale=output_scale,
                   metadata={"source": "paper Table 1",
                             "note": "normalisation scales chosen by frictionnet, "
                                     "not published in the paper"},
                   source="Table 1")

    # ------------------------------------------------------------------ files
    def _arrays(self) -> dict[str, Any]:
        d: dict[str, Any] = {_layer_key(k): w for k, w in enumerate(self.layers)}
        d.update({"input_offset": self.input_offset, "input_scale": self.input_scale,
                  "output_offset": self.output_offset, "output_scale": self.output_scale})
        return d

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (the ``.json`` weights format, version 2)."""
        d: dict[str, Any] = {"format": WEIGHTS_FORMAT, "format_version": FORMAT_VERSION,
                             "spec": self.spec.to_dict()}
        for k, v in self._arrays().items():
            d[k] = v.tolist() if isinstance(v, np.ndarray) else float(v)
        d["metadata"] = self.metadata
        d["software_version"] = __version__
        return d

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the weights atomically (format version 2); the format follows the suffix
        (``.npz`` or ``.json``).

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
                    np.savez(fh, format_version=np.array(FORMAT_VERSION),
                             spec=np.array(json.dumps(self.spec.to_dict())), **arrays,
                             metadata=np.array(json.dumps(self.metadata, allow_nan=False)))
            else:
                tmp.write_text(json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n")
        return p

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> NetworkEstimator:
        """Read a weights file (``.npz`` or ``.json``, format version 2), validating
        every key; memory and time stay bounded whatever the file holds.

        Raises
        ------
        InputError
            Missing file or key, wrong shape or dtype (checked from the array header before
            any data is read), object array (which would need pickle), NaN/inf, value beyond
            `MAX_ABS_VALUE`, non-positive scale, bad ``spec``, unsupported
            ``format_version``, metadata that is not a JSON object, an oversized entry, or a
            file that is not a weights file at all.
        """
        p = check_input_file(path)
        suffix = p.suffix.lower()
        if suffix == ".json":
            return cls.from_dict(read_json_capped(p), source=str(p))
        if suffix == ".npz":
            return cls._load_npz(p)
        raise InputError(f"{p}: unsupported weights file suffix '{p.suffix}' "
                         "(expected .npz or .json)")

    @classmethod
    def from_dict(cls, raw: Any, *, source: str = "<memory>") -> NetworkEstimator:
        """From the JSON form (`to_dict`), validating every key."""
        src = source
        if not isinstance(raw, dict):
            raise InputError(f"{src}: expected a JSON object at top level")
        if raw.get("format", WEIGHTS_FORMAT) != WEIGHTS_FORMAT:
            raise InputError(f"{src}: key 'format': expected '{WEIGHTS_FORMAT}', "
                             f"got {raw.get('format')!r}")
        if "format_version" not in raw:
            raise InputError(f"{src}: missing key 'format_version'")
        _version_from(raw["format_version"], src)
        if "spec" not in raw:
            raise InputError(f"{src}: missing key 'spec'")
        spec = _spec_from(raw["spec"], src)
        shapes = _expected_shapes(spec)
        arrays: dict[str, np.ndarray] = {}
        for key, shape in shapes.items():
            if key not in raw:
                raise InputError(f"{src}: missing key '{key}'")
            if not _json_numbers(raw[key]):
                raise InputError(f"{src}: key '{key}': expected numbers of shape {shape} "
                                 "(JSON numbers, not strings, booleans or null)")
            try:
                arrays[key] = np.array(raw[key], dtype=np.float64)
            except (TypeError, ValueError, OverflowError):
                raise InputError(f"{src}: key '{key}': expected numbers of shape "
                                 f"{shape}") from None
        if "metadata" not in raw:
            raise InputError(f"{src}: missing key 'metadata'")
        return cls._build(spec, arrays, raw["metadata"], src)

    @classmethod
    def _build(cls, spec: NetSpec, arrays: dict[str, np.ndarray], metadata: Any, src: str
               ) -> NetworkEstimator:
        if not isinstance(metadata, dict):
            raise InputError(f"{src}: key 'metadata': expected a JSON object")
        norm = {k: arrays[k] for k in _NORM_KEYS}
        layers = [arrays[_layer_key(k)] for k in range(len(spec.hidden) + 1)]
        return cls(spec=spec, layers=layers, **norm, metadata=metadata, source=src)

    @classmethod
    def _load_npz(cls, p: Path) -> NetworkEstimator:
        src = str(p)
        with NpzReader(p) as npz:
            _version_from(npz.read("format_version", kinds="iu", shape=()), src)
            spec = _spec_from(npz.read_json("spec"), src)
            shapes = _expected_shapes(spec)
            arrays = {key: npz.read(key, kinds="fiu", shape=shape)
                      for key, shape in shapes.items()}
            metadata = npz.read_json("metadata")
        return cls._build(spec, arrays, metadata, src)

    def __repr__(self) -> str:
        return (f"NetworkEstimator(spec={self.spec.name!r}, source={self.source!r}, "
                f"input_scale={self.input_scale.tolist()}, output_scale={self.output_scale})")


#: The paper's Table 1 weights with the default documented normalisation (see `table1`).
TABLE1 = NetworkEstimator.table1()
