"""The single description of a friction network (`NetSpec`) and its one forward pass.

`network_forward` is written once, in plain Python over flat sequences, so that numba can
compile it inside the rig's kernel and the C export can mirror it loop for loop;
`scalar_forward` is the same arithmetic unrolled for one weight set. Standard library only.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

__all__ = ["NetSpec", "INPUT_NAMES", "INPUT_UNITS", "ACTIVATIONS", "network_forward",
           "scalar_forward"]

#: Inputs a friction network may take, in the order the kernel codes them (0, 1, 2).
#: ``force`` is the applied (hydraulic) force A·(pa − pb) [N] (paper Eq. 12, e1);
#: ``velocity`` the piston velocity [m/s] (e2); ``position`` the piston position [m].
INPUT_NAMES: tuple[str, ...] = ("force", "velocity", "position")
INPUT_UNITS: dict[str, str] = {"force": "N", "velocity": "m/s", "position": "m"}
#: Activation name -> code used in `NetSpec.arch` (0 tanh, 1 linear/identity).
ACTIVATIONS: dict[str, int] = {"tanh": 0, "linear": 1}

_MAX_WIDTH = 256
_MAX_DEPTH = 4


@dataclass(frozen=True)
class NetSpec:
    """Architecture of a friction network: named inputs, hidden widths, activations.

    Parameters
    ----------
    inputs : tuple of str
        Input names, each one of `INPUT_NAMES`, no repeats. Default the paper's
        (force [N], velocity [m/s]).
    hidden : tuple of int
        Widths of the hidden layers (1–4 layers of 1–256 neurons). Default ``(4,)``.
    activation : {"tanh", "linear"}
        Activation of the hidden neurons.
    output_activation : {"tanh", "linear"}
        Activation of the output neuron (the paper's is tanh, so the estimate spans
        ``output_offset ± output_scale``).

    Notes
    -----
    Inputs are normalised as ``x_n = (x − input_offset) / input_scale`` and the output
    de-normalised as ``F̂A = output_offset + output_scale · out``. ``NetSpec()`` is the
    paper's network (docs/SPEC.md §6, Eq. 12).

    Every consumer (the NumPy estimator, the torch module, the compiled closed-loop kernel
    and the C export) uses one flat float64 vector laid out by the spec (docs/SPEC.md §8.5):

    1. for each layer (first hidden … output), for each neuron of that layer: its weights on
       the previous layer's outputs, then its bias;
    2. ``input_offset`` (n_in), ``input_scale`` (n_in) [units of each input];
    3. ``output_offset`` [N], ``output_scale`` [N].

    For the paper's 2-4-1 net that is 23 floats (`n_flat`).
    """

    inputs: tuple[str, ...] = ("force", "velocity")
    hidden: tuple[int, ...] = (4,)
    activation: str = "tanh"
    output_activation: str = "tanh"

    def __post_init__(self) -> None:
        from ..errors import ParameterError

        inputs = tuple(self.inputs) if not isinstance(self.inputs, str) else (self.inputs,)
        hidden = tuple(self.hidden) if not isinstance(self.hidden, int) else (self.hidden,)
        object.__setattr__(self, "inputs", inputs)
        object.__setattr__(self, "hidden", hidden)
        if not inputs:
            raise ParameterError("inputs", "needs at least one input")
        for name in inputs:
            if name not in INPUT_NAMES:
                raise ParameterError("inputs", f"unknown input {name!r} "
                                               f"(expected some of {', '.join(INPUT_NAMES)})")
        if len(set(inputs)) != len(inputs):
            raise ParameterError("inputs", f"repeated input in {','.join(inputs)}")
        if not 1 <= len(hidden) <= _MAX_DEPTH:
            raise ParameterError("hidden", f"expected 1 to {_MAX_DEPTH} hidden layers, "
                                           f"got {len(hidden)}")
        for width in hidden:
            if isinstance(width, bool) or not isinstance(width, int) \
                    or not 1 <= width <= _MAX_WIDTH:
                raise ParameterError("hidden", f"layer widths must be integers 1–{_MAX_WIDTH}, "
                                               f"got {width!r}")
        for field_name in ("activation", "output_activation"):
            if getattr(self, field_name) not in ACTIVATIONS:
                raise ParameterError(field_name, f"expected one of {sorted(ACTIVATIONS)}, "
                                                 f"got {getattr(self, field_name)!r}")

    # -- derived sizes -------------------------------------------------------------------
    @property
    def n_inputs(self) -> int:
        """Number of inputs."""
        return len(self.inputs)

    @property
    def layer_sizes(self) -> tuple[int, ...]:
        """(n_in, hidden widths…, 1)."""
        return (self.n_inputs, *self.hidden, 1)

    @property
    def n_layer_weights(self) -> int:
        """Number of weights and biases of all layers (before the normalisation block)."""
        s = self.layer_sizes
        return sum(s[k + 1] * (s[k] + 1) for k in range(len(s) - 1))

    @property
    def n_flat(self) -> int:
        """Length of the flat weight vector (layers, then 2·n_in + 2 normalisation values)."""
        return self.n_layer_weights + 2 * self.n_inputs + 2

    @property
    def arch(self) -> tuple[int, ...]:
        """Integer description for `network_forward`:
        (hidden activation code, output activation code, n_in, widths…, 1).
        """
        return (ACTIVATIONS[self.activation], ACTIVATIONS[self.output_activation],
                *self.layer_sizes)

    @property
    def buffer_size(self) -> int:
        """Length of the scratch buffer `network_forward` needs (2 × widest layer)."""
        return 2 * max(self.layer_sizes)

    @property
    def input_codes(self) -> tuple[int, ...]:
        """Index of each input in `INPUT_NAMES` (what a compiled kernel feeds it)."""
        return tuple(INPUT_NAMES.index(name) for name in self.inputs)

    @property
    def is_paper(self) -> bool:
        """True for the paper's 2-4-1 tanh network on (force, velocity)."""
        return self == NetSpec()

    @property
    def name(self) -> str:
        """Short label, e.g. ``"force,velocity-4-1"`` or ``"velocity-8-8-1"``."""
        return ",".join(self.inputs) + "-" + "-".join(str(h) for h in self.hidden) + "-1"

    # -- layout --------------------------------------------------------------------------
    def layer_slices(self) -> list[tuple[slice, int, int]]:
        """(slice of the flat vector, n_prev, n_cur) for each layer, first hidden first.

        Within a slice the values are neuron-major: row j = (weights on the previous layer,
        bias), i.e. the slice reshapes to ``(n_cur, n_prev + 1)``.
        """
        out = []
        pos = 0
        s = self.layer_sizes
        for k in range(len(s) - 1):
            n = s[k + 1] * (s[k] + 1)
            out.append((slice(pos, pos + n), s[k], s[k + 1]))
            pos += n
        return out

    def normalisation_slices(self) -> dict[str, slice]:
        """Slices of the flat vector holding the normalisation values."""
        nw, n_in = self.n_layer_weights, self.n_inputs
        return {"input_offset": slice(nw, nw + n_in),
                "input_scale": slice(nw + n_in, nw + 2 * n_in),
                "output_offset": slice(nw + 2 * n_in, nw + 2 * n_in + 1),
                "output_scale": slice(nw + 2 * n_in + 1, nw + 2 * n_in + 2)}

    # -- serialisation -------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description (stored in weights files, format version 2)."""
        return {"inputs": list(self.inputs), "hidden": list(self.hidden),
                "activation": self.activation, "output_activation": self.output_activation}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> NetSpec:
        """Inverse of `to_dict` (raises `ParameterError` naming a bad field)."""
        from ..errors import ParameterError

        if not isinstance(d, dict):
            raise ParameterError("spec", "expected a JSON object")
        unknown = set(d) - {"inputs", "hidden", "activation", "output_activation"}
        if unknown:
            raise ParameterError("spec", f"unknown key(s) {sorted(unknown)}")
        inputs, hidden = d.get("inputs", ["force", "velocity"]), d.get("hidden", [4])
        if not isinstance(inputs, list) or not all(isinstance(v, str) for v in inputs):
            raise ParameterError("spec.inputs", "expected a list of input names")
        if not isinstance(hidden, list):
            raise ParameterError("spec.hidden", "expected a list of layer widths")
        return cls(inputs=tuple(inputs), hidden=tuple(hidden),
                   activation=d.get("activation", "tanh"),
                   output_activation=d.get("output_activation", "tanh"))

    @classmethod
    def parse(cls, *, inputs: str = "force,velocity", hidden: str = "4") -> NetSpec:
        """From command-line strings: ``inputs="velocity,position"``, ``hidden="8,8"``."""
        from ..errors import ParameterError

        names = tuple(s.strip() for s in inputs.split(","))
        if not all(names):      # "force,,velocity" or a trailing comma: a typo, not a name
            raise ParameterError("inputs", f"expected comma-separated names with nothing "
                                           f"empty between the commas, got {inputs!r}")
        parts = [s.strip() for s in hidden.split(",")]
        try:
            widths = tuple(int(s) for s in parts)
        except ValueError:
            raise ParameterError("hidden", f"expected comma-separated integers with nothing "
                                           f"empty between the commas, got {hidden!r}"
                                 ) from None
        return cls(inputs=names, hidden=widths)


def network_forward(x, w, arch, buf):
    """Evaluate the network: F̂A [N] from the raw inputs ``x`` (the spec's units).

    Parameters
    ----------
    x : sequence of float
        Inputs in the spec's order (e.g. force [N], velocity [m/s]).
    w : sequence of float
        Flat weights in the spec's layout (`NetSpec`).
    arch : sequence of int
        `NetSpec.arch`.
    buf : mutable sequence of float
        Scratch space of at least `NetSpec.buffer_size` floats (a list in Python, an array
        in compiled code); overwritten.

    Returns
    -------
    float
        The friction estimate [N].
    """
    n_sizes = len(arch) - 2
    n_in = arch[2]
    half = len(buf) // 2
    nw = 0
    for k in range(n_sizes - 1):
        nw += arch[3 + k] * (arch[2 + k] + 1)
    for i in range(n_in):
        buf[i] = (x[i] - w[nw + i]) / w[nw + n_in + i]
    src = 0
    dst = half
    pos = 0
    for k in range(n_sizes - 1):
        n_prev = arch[2 + k]
        n_cur = arch[3 + k]
        code = arch[0] if k < n_sizes - 2 else arch[1]
        for j in range(n_cur):
            acc = 0.0
            for i in range(n_prev):
                acc += w[pos + i] * buf[src + i]
            acc += w[pos + n_prev]
            pos += n_prev + 1
            buf[dst + j] = math.tanh(acc) if code == 0 else acc
        src, dst = dst, src
    return w[nw + 2 * n_in] + w[nw + 2 * n_in + 1] * buf[src]


def scalar_forward(spec: NetSpec, w: Sequence[float]) -> Callable[..., float]:
    """`network_forward` for one weight set, unrolled into a plain-Python function.

    The returned ``f(x0, x1, …)`` takes the spec's inputs as separate floats and performs
    exactly the operations of `network_forward`, in the same order, on the same values
    (weights written with ``repr``, which round-trips a float exactly): its result is
    bit-identical. It exists because the control loop calls the estimator every period and
    the unrolled form is ~3× faster in CPython.

    Parameters
    ----------
    spec : NetSpec
        The network.
    w : sequence of float
        Its ``spec.n_flat`` flat weights (the spec's layout).
    """
    if len(w) != spec.n_flat:
        from ..errors import ParameterError

        raise ParameterError("weights", f"expected {spec.n_flat} flat weights for "
                                        f"{spec.name}, got {len(w)}")
    wf = [float(v) for v in w]
    if not all(math.isfinite(v) for v in wf):
        from ..errors import ParameterError

        raise ParameterError("weights", "flat weights must be finite")
    r = repr
    n_in = spec.n_inputs
    norm = spec.normalisation_slices()
    off, sc = wf[norm["input_offset"]], wf[norm["input_scale"]]
    lines = [f"def _f({', '.join(f'x{i}' for i in range(n_in))}):"]
    prev = []
    for i in range(n_in):
        lines.append(f"    a{i} = (x{i} - {r(off[i])}) / {r(sc[i])}")
        prev.append(f"a{i}")
    layers = spec.layer_slices()
    codes = spec.arch[:2]
    for k, (sl, n_prev, n_cur) in enumerate(layers):
        block = wf[sl]
        code = codes[0] if k < len(layers) - 1 else codes[1]
        cur = []
        for j in range(n_cur):
            row = block[j * (n_prev + 1):(j + 1) * (n_prev + 1)]
            terms = "".join(f" + {r(row[i])} * {prev[i]}" for i in range(n_prev))
            expr = f"0.0{terms} + {r(row[n_prev])}"
            name = f"h{k}_{j}"
            lines.append(f"    {name} = _tanh({expr})" if code == 0 else f"    {name} = {expr}")
            cur.append(name)
        prev = cur
    o_off, o_sc = wf[norm["output_offset"]][0], wf[norm["output_scale"]][0]
    lines.append(f"    return {r(o_off)} + {r(o_sc)} * {prev[0]}")
    namespace: dict[str, Any] = {"_tanh": math.tanh}
    exec(compile("\n".join(lines), f"<frictionnet {spec.name} forward>", "exec"), namespace)
    return namespace["_f"]
