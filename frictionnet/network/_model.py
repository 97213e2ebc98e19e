"""The friction network of a `NetSpec` as a torch module (`FrictionNet`: one flat parameter in
the spec's layout, the normalisation as buffers), and the exact closed-form gradient of the
mean squared error for one-hidden-layer tanh networks, the fast path of SGD training
(autograd is the reference for every spec).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from ..estimators import NetSpec

__all__ = ["FrictionNet", "Normaliser", "closed_form_supported"]


@dataclass(frozen=True)
class Normaliser:
    """Input and output normalisation of the network, in physical units.

    Parameters
    ----------
    input_offset : tuple of float
        Offset of each input, in the spec's units (e.g. force [N], velocity [m/s]).
    input_scale : tuple of float
        Scale of each input (> 0), same units.
    output_offset : float
        Friction offset [N].
    output_scale : float
        Friction scale [N] (> 0); a tanh output spans offset ± scale.
    """

    input_offset: tuple[float, ...] = (0.0, 0.0)
    input_scale: tuple[float, ...] = (1.0, 1.0)
    output_offset: float = 0.0
    output_scale: float = 1.0

    @classmethod
    def fit(cls, *arrays: np.ndarray, output_margin: float = 1.25) -> Normaliser:
        """Fit the normalisation on training data: ``fit(x_1, …, x_k, friction_N)``.

        Inputs are mapped to [−1, 1] over their training range (offset = mid-range,
        scale = half-range). The output offset is the mid-range of the friction target (the
        last array) and the output scale is ``output_margin`` × its half-range (default 1.25),
        so that every training target lies inside ±0.8 of a tanh output and the network can
        represent it without saturating the output node.

        Parameters
        ----------
        *arrays : ndarray
            The training inputs in the spec's order (e.g. force [N], velocity [m/s]), then
            the friction target [N].
        output_margin : float
            Head-room factor (≥ 1) of the output scale over the target half-range.
        """
        if len(arrays) < 2:
            raise TypeError("Normaliser.fit needs at least one input and the target")

        def mid_half(x: np.ndarray) -> tuple[float, float]:
            x = np.asarray(x, dtype=float)
            lo, hi = float(np.min(x)), float(np.max(x))
            half = 0.5 * (hi - lo)
            return 0.5 * (hi + lo), half if half > 0 else 1.0

        ins = [mid_half(a) for a in arrays[:-1]]
        oy, sy = mid_half(arrays[-1])
        return cls(tuple(o for o, _ in ins), tuple(s for _, s in ins), oy,
                   sy * float(output_margin))


def closed_form_supported(spec: NetSpec) -> bool:
    """True if `_loss_and_grad` computes the exact gradient of ``spec`` (one tanh hidden
    layer of any width, tanh or linear output).
    """
    return len(spec.hidden) == 1 and spec.activation == "tanh"


class FrictionNet(torch.nn.Module):
    """The network of a `NetSpec`, with the normalisation as registered buffers.

    ``forward`` takes physical units: a tensor ``(..., n_in)`` of the spec's inputs (for the
    paper's net hydraulic force [N], velocity [m/s]) and returns the friction estimate [N] of
    shape ``(...)``.

    Parameters
    ----------
    normaliser : Normaliser, optional
        Initial normalisation (identity by default); see `set_normaliser`.
    spec : NetSpec
        Architecture (default the paper's 2-4-1 tanh net, Eq. 12).
    dtype : torch.dtype
        Floating type of parameters and buffers.

    Notes
    -----
    Initialisation: each layer Uniform(−1/√fan_in, 1/√fan_in) as ``torch.nn.Linear`` does,
    drawn layer by layer from the global generator (seeded by ``lightning.seed_everything``),
    in the same order as the project's first 2-4-1 module, so seeds give the same networks.
    """

    def __init__(self, normaliser: Normaliser | None = None, *, spec: NetSpec | None = None,
                 dtype: torch.dtype = torch.float32) -> None:
        super().__init__()
        self.spec = NetSpec() if spec is None else spec
        n_in = self.spec.n_inputs
        parts = [_uniform_layer(n_cur, n_prev, dtype)
                 for _, n_prev, n_cur in self.spec.layer_slices()]
        self.weights = torch.nn.Parameter(torch.cat(parts))
        self.register_buffer("input_offset", torch.zeros(n_in, dtype=dtype))
        self.register_buffer("input_scale", torch.ones(n_in, dtype=dtype))
        self.register_buffer("output_offset", torch.zeros((), dtype=dtype))
        self.register_buffer("output_scale", torch.ones((), dtype=dtype))
        if normaliser is not None:
            self.set_normaliser(normaliser)

    # ---------------------------------------------------------------- layers
    def layer(self, k: int, source: torch.Tensor | None = None) -> torch.Tensor:
        """Layer ``k`` (0 = first hidden) as a view ``(n_cur, n_prev + 1)`` of ``source``
        (default the ``weights`` parameter; e.g. its ``.grad``).
        """
        sl, n_prev, n_cur = self.spec.layer_slices()[k]
        return (self.weights if source is None else source)[sl].view(n_cur, n_prev + 1)

    @property
    def hidden(self) -> torch.Tensor:
        """Hidden layer of a one-hidden-layer net, view ``(width, n_in + 1)``: row j =
        (weights on the inputs, bias).
        """
        self._one_hidden()
        return self.layer(0)

    @property
    def output(self) -> torch.Tensor:
        """Output layer of a one-hidden-layer net, view ``(width + 1,)``: weights, bias."""
        self._one_hidden()
        return self.layer(1).view(-1)

    def _one_hidden(self) -> None:
        if len(self.spec.hidden) != 1:
            raise AttributeError(f"{self.spec.name} has {len(self.spec.hidden)} hidden layers; "
                                 "use layer(k)")

    # ---------------------------------------------------------------- normalisation
    def set_normaliser(self, normaliser: Normaliser) -> None:
        """Copy a `Normaliser` into the buffers."""
        n_in = self.spec.n_inputs
        if len(normaliser.input_offset) != n_in or len(normaliser.input_scale) != n_in:
            from ..errors import ParameterError

            raise ParameterError("normaliser", f"expected {n_in} input offsets and scales "
                                               f"for {self.spec.name}")
        with torch.no_grad():
            self.input_offset.copy_(torch.tensor(normaliser.input_offset, dtype=torch.float64))
            self.input_scale.copy_(torch.tensor(normaliser.input_scale, dtype=torch.float64))
            self.output_offset.fill_(float(normaliser.output_offset))
            self.output_scale.fill_(float(normaliser.output_scale))

    @property
    def normaliser(self) -> Normaliser:
        """The current normalisation."""
        return Normaliser(tuple(self.input_offset.detach().double().tolist()),
                          tuple(self.input_scale.detach().double().tolist()),
                          float(self.output_offset), float(self.output_scale))

    # ---------------------------------------------------------------- forward
    def normalised_forward(self, xn: torch.Tensor, weights: torch.Tensor | None = None
                           ) -> torch.Tensor:
        """Normalised output for normalised inputs ``xn`` of shape ``(..., n_in)``.

        ``weights`` (default the parameter) may be any tensor of the layer-weights length,
        e.g. for ``torch.func`` Jacobians.
        """
        w = self.weights if weights is None else weights
        spec = self.spec
        layers = spec.layer_slices()
        h = xn
        for k, (sl, n_prev, n_cur) in enumerate(layers):
            m = w[sl].view(n_cur, n_prev + 1)
            last = k == len(layers) - 1
            z = h @ m[0, :n_prev] + m[0, n_prev] if last else h @ m[:, :n_prev].T + m[:, n_prev]
            act = spec.output_activation if last else spec.activation
            h = torch.tanh(z) if act == "tanh" else z
        return h

    def forward(self, inputs: torch.Tensor) -> torch.Tensor:
        """Friction estimate [N] for ``inputs[..., i]`` = the spec's input i (its units)."""
        xn = (inputs - self.input_offset) / self.input_scale
        return self.output_offset + self.output_scale * self.normalised_forward(xn)

    # ---------------------------------------------------------------- flat layout
    def to_flat(self) -> np.ndarray:
        """The float64 flat weight vector in the spec's layout (layers, then normalisation)."""
        parts = [self.weights, self.input_offset, self.input_scale,
                 self.output_offset.reshape(1), self.output_scale.reshape(1)]
        flat = torch.cat([p.detach().cpu().double().reshape(-1) for p in parts]).numpy().copy()
        assert flat.shape == (self.spec.n_flat,)
        return flat

    @classmethod
    def from_flat(cls, spec: NetSpec, flat: Sequence[float] | np.ndarray, *,
                  dtype: torch.dtype = torch.float64) -> FrictionNet:
        """A module holding the weights and normalisation of a flat vector (spec's layout)."""
        w = np.asarray(flat, dtype=np.float64).reshape(-1)
        if w.shape != (spec.n_flat,):
            from ..errors import ParameterError

            raise ParameterError("weights", f"expected {spec.n_flat} flat weights for "
                                            f"{spec.name}, got {w.size}")
        net = cls(spec=spec, dtype=dtype)
        nw = spec.n_layer_weights
        norm = spec.normalisation_slices()
        with torch.no_grad():
            net.weights.copy_(torch.as_tensor(w[:nw]))
        net.set_normaliser(Normaliser(tuple(w[norm["input_offset"]].tolist()),
                                      tuple(w[norm["input_scale"]].tolist()),
                                      float(w[norm["output_offset"]][0]),
                                      float(w[norm["output_scale"]][0])))
        return net

    def export(self, metadata: dict[str, Any] | None = None
               ) -> tuple[NetSpec, np.ndarray, dict[str, Any]]:
        """(spec, float64 flat weights, metadata): everything an estimator is built from."""
        return self.spec, self.to_flat(), dict(metadata or {})

    def to_estimator(self, metadata: dict[str, Any] | None = None) -> Any:
        """The NumPy estimator with these weights (float64 copies)."""
        from ._convert import make_estimator

        return make_estimator(*self.export(metadata))

    @classmethod
    def from_estimator(cls, estimator: Any, *, dtype: torch.dtype = torch.float64
                       ) -> FrictionNet:
        """A module holding the weights and normalisation of a NumPy network estimator."""
        from ._convert import estimator_spec_and_flat

        return cls.from_flat(*estimator_spec_and_flat(estimator), dtype=dtype)


def _uniform_layer(n_cur: int, n_prev: int, dtype: torch.dtype) -> torch.Tensor:
    """One layer's (n_cur, n_prev + 1) weights, Uniform(±1/√n_prev), flattened row-major.

    Drawing the n_cur·(n_prev + 1) values in one call gives, for a seed, the same values as
    drawing the layer as an (n_cur, n_prev + 1) tensor (the paper net's (4, 3) hidden block and
    (5,) output), so the initialisation does not depend on the flat layout.
    """
    bound = 1.0 / np.sqrt(float(n_prev))
    return torch.empty(n_cur * (n_prev + 1), dtype=dtype).uniform_(-bound, bound)


def _augment(xn: np.ndarray | torch.Tensor, dtype: torch.dtype) -> torch.Tensor:
    """Features-major training layout: a contiguous (n_in + 1)×N tensor (inputs; ones)."""
    x = torch.as_tensor(np.asarray(xn), dtype=dtype)
    return torch.cat([x, torch.ones(1, x.shape[1], dtype=dtype)], 0).contiguous()


def _closed_form_step(hidden: torch.Tensor, output: torch.Tensor, xa: torch.Tensor,
                   y: torch.Tensor, scale: float, grad_hidden: torch.Tensor,
                   grad_output: torch.Tensor, output_activation: str = "tanh"
                   ) -> tuple[torch.Tensor, torch.Tensor]:
    """Closed-form backpropagation for a one-hidden-layer tanh net on a features-major batch.

    With ``H = tanh(hidden @ xa)`` (W×n), ``o = act(output[:W] @ H + output[W])`` (``act``
    tanh or identity) and the loss ``L = (scale/2) · Σ (o − y)²`` (``scale = 2/n`` gives the
    mean squared error), the exact gradients are written into ``grad_hidden`` (W×(n_in+1))
    and ``grad_output`` (W + 1).

    Parameters
    ----------
    hidden, output : Tensor
        Weights (W×(n_in + 1) and W + 1).
    xa : Tensor
        (n_in + 1)×n normalised inputs with a row of ones (the bias input).
    y : Tensor
        n normalised targets.
    scale : float
        Gradient scale, 2/n for the mean squared error over n samples.
    grad_hidden, grad_output : Tensor
        Outputs (overwritten).
    output_activation : {"tanh", "linear"}
        Activation of the output neuron.

    Returns
    -------
    (Tensor, Tensor)
        0-d sums over the batch of |o − y| and (o − y)².
    """
    width = hidden.shape[0]
    h = torch.tanh(hidden @ xa)                      # W×n
    z = torch.addmv(output[width:width + 1].expand(h.shape[1]), h.T, output[:width])
    o = torch.tanh(z) if output_activation == "tanh" else z
    d = o - y
    abs_sum = d.abs().sum()
    sq_sum = d.dot(d)
    if output_activation == "tanh":
        g = torch.addcmul(d, d, o.mul_(o), value=-1.0).mul_(scale)  # dL/dz = s·d·(1 − o²)
    else:
        g = d.mul_(scale)
    torch.mv(h, g, out=grad_output[:width])
    torch.sum(g, 0, keepdim=True, out=grad_output[width:width + 1])
    wg = torch.outer(output[:width], g)              # W×n
    dh = torch.addcmul(wg, wg, h.mul_(h), value=-1.0)    # (1 − H²)·(w ⊗ g)
    torch.mm(dh, xa.T, out=grad_hidden)
    return abs_sum, sq_sum


#: `_closed_form_step` under ``torch.no_grad()`` (the training loop enters no_grad once per
#: chunk and calls `_closed_form_step` directly: the decorator costs a few µs per call).
_loss_and_grad = torch.no_grad()(_closed_form_step)


class _ClosedFormWorkspace:
    """`_closed_form_step` for one fixed batch, with every intermediate preallocated.

    The same kernels on the same operands in the same order as `_closed_form_step` (the
    results are bit-identical, tested), but written into buffers allocated once instead of
    ~10 new tensors per iteration; the full-batch SGD loop calls `step` thousands of times
    on the same (n_in + 1)×n batch. Call under ``torch.no_grad()``.
    """

    def __init__(self, width: int, xa: torch.Tensor, y: torch.Tensor,
                 output_activation: str = "tanh") -> None:
        n = int(xa.shape[1])
        dtype = xa.dtype
        self.width = int(width)
        self.xa, self.y, self.xa_t = xa, y, xa.T
        self.tanh_output = output_activation == "tanh"
        self.h = torch.empty(width, n, dtype=dtype)
        self.wg = torch.empty(width, n, dtype=dtype)
        self.z = torch.empty(n, dtype=dtype)
        self.d = torch.empty(n, dtype=dtype)
        self.g = torch.empty(n, dtype=dtype)
        self.absd = torch.empty(n, dtype=dtype)

    def step(self, hidden: torch.Tensor, output: torch.Tensor, scale: float,
             grad_hidden: torch.Tensor, grad_output: torch.Tensor
             ) -> tuple[torch.Tensor, torch.Tensor]:
        """`_closed_form_step(hidden, output, xa, y, scale, grad_hidden, grad_output)`."""
        return self.bind(hidden, output, scale, grad_hidden, grad_output)()

    def bind(self, hidden: torch.Tensor, output: torch.Tensor, scale: float,
             grad_hidden: torch.Tensor, grad_output: torch.Tensor
             ) -> Callable[[], tuple[torch.Tensor, torch.Tensor]]:
        """`step` with these operands as a function of no arguments, for a loop of many
        iterations: ``hidden``, ``output`` and the gradients are views that the loop updates
        in place, so every slice, transpose and scalar the step needs is made once here
        (each costs 1–7 µs a call, a third of the whole step on a few thousand patterns).
        """
        width = self.width
        h, z, d, g, wg, absd = self.h, self.z, self.d, self.g, self.wg, self.absd
        xa, y, xa_t, h_t = self.xa, self.y, self.xa_t, self.h.T
        w_out = output[:width]
        bias = output[width:width + 1].expand(h.shape[1])
        gw_out, gb_out = grad_output[:width], grad_output[width:width + 1]
        # a 0-d tensor of the batch's dtype multiplies exactly as the Python float does (the
        # kernel casts either to the dtype) without wrapping a new scalar tensor every call
        scale_t = torch.tensor(scale, dtype=xa.dtype)
        mm, mv, addmv, sub, abs_, addcmul, sum_, outer = (
            torch.mm, torch.mv, torch.addmv, torch.sub, torch.abs, torch.addcmul, torch.sum,
            torch.outer)
        tanh_output = self.tanh_output

        def step() -> tuple[torch.Tensor, torch.Tensor]:
            mm(hidden, xa, out=h)
            h.tanh_()                                    # W×n
            addmv(bias, h_t, w_out, out=z)
            if tanh_output:
                z.tanh_()
            sub(z, y, out=d)
            abs_sum = abs_(d, out=absd).sum()
            sq_sum = d.dot(d)
            if tanh_output:
                addcmul(d, d, z.mul_(z), value=-1.0, out=g).mul_(scale_t)
                grad = g
            else:
                grad = d.mul_(scale_t)
            mv(h, grad, out=gw_out)
            sum_(grad, 0, keepdim=True, out=gb_out)
            outer(w_out, grad, out=wg)                   # W×n
            wg.addcmul_(wg, h.mul_(h), value=-1.0)       # (1 − H²)·(w ⊗ g)
            mm(wg, xa_t, out=grad_hidden)
            return abs_sum, sq_sum

        return step
