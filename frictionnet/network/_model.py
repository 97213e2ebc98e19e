"""The 2-4-1 tanh network as a torch module, and its closed-form training gradient."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from ..estimator import NetworkEstimator

__all__ = ["FrictionNet", "Normaliser"]


@dataclass(frozen=True)
class Normaliser:
    """Input and output normalisation of the network, in physical units.

    Parameters
    ----------
    input_offset : (float, float)
        Offsets of hydraulic force [N] and velocity [m/s].
    input_scale : (float, float)
        Scales of hydraulic force [N] and velocity [m/s] (> 0).
    output_offset : float
        Friction offset [N].
    output_scale : float
        Friction scale [N] (> 0); the tanh output spans offset ± scale.
    """

    input_offset: tuple[float, float] = (0.0, 0.0)
    input_scale: tuple[float, float] = (1.0, 1.0)
    output_offset: float = 0.0
    output_scale: float = 1.0

    @classmethod
    def fit(cls, force_N: np.ndarray, velocity_m_per_s: np.ndarray, friction_N: np.ndarray,
            *, output_margin: float = 1.25) -> Normaliser:
        """Fit the normalisation on training data.

        Inputs are mapped to [−1, 1] over their training range (offset = mid-range,
        scale = half-range). The output offset is the mid-range of the friction target and the
        output scale is ``output_margin`` × its half-range (default 1.25), so that every
        training target lies inside ±0.8 of the tanh output and the network can represent it
        without saturating the output node.

        Parameters
        ----------
        force_N, velocity_m_per_s, friction_N : ndarray
            Training inputs [N], [m/s] and friction target [N].
        output_margin : float
            Head-room factor (≥ 1) of the output scale over the target half-range.
        """
        def mid_half(x: np.ndarray) -> tuple[float, float]:
            lo, hi = float(np.min(x)), float(np.max(x))
            half = 0.5 * (hi - lo)
            return 0.5 * (hi + lo), half if half > 0 else 1.0

        o1, s1 = mid_half(np.asarray(force_N, dtype=float))
        o2, s2 = mid_half(np.asarray(velocity_m_per_s, dtype=float))
        oy, sy = mid_half(np.asarray(friction_N, dtype=float))
        return cls((o1, o2), (s1, s2), oy, sy * float(output_margin))


class FrictionNet(torch.nn.Module):
    """2 inputs → 4 tanh → 1 tanh (Eq. 12), with the normalisation as registered buffers.

    ``forward`` takes physical units: a tensor ``(..., 2)`` of (hydraulic force [N],
    velocity [m/s]) and returns the friction estimate [N] of shape ``(...)``.

    Parameters
    ----------
    normaliser : Normaliser, optional
        Initial normalisation (identity by default); see `set_normaliser`.
    dtype : torch.dtype
        Floating type of parameters and buffers.

    Notes
    -----
    Parameters ``hidden`` (4×3: e1 weight, e2 weight, bias) and ``output`` (5: four weights,
    bias) have exactly the layout of the weights file, so export is a copy.
    """

    def __init__(self, normaliser: Normaliser | None = None, *,
                 dtype: torch.dtype = torch.float32) -> None:
        super().__init__()
        # Uniform(−1/√fan_in, 1/√fan_in) as torch.nn.Linear does, from the global generator
        # (seeded by lightning.seed_everything).
        bound_h = 1.0 / np.sqrt(2.0)
        bound_o = 1.0 / np.sqrt(4.0)
        self.hidden = torch.nn.Parameter(torch.empty(4, 3, dtype=dtype).uniform_(-bound_h,
                                                                                 bound_h))
        self.output = torch.nn.Parameter(torch.empty(5, dtype=dtype).uniform_(-bound_o,
                                                                              bound_o))
        self.register_buffer("input_offset", torch.zeros(2, dtype=dtype))
        self.register_buffer("input_scale", torch.ones(2, dtype=dtype))
        self.register_buffer("output_offset", torch.zeros((), dtype=dtype))
        self.register_buffer("output_scale", torch.ones((), dtype=dtype))
        if normaliser is not None:
            self.set_normaliser(normaliser)

    def set_normaliser(self, normaliser: Normaliser) -> None:
        """Copy a `Normaliser` into the buffers."""
        with torch.no_grad():
            self.input_offset.copy_(torch.tensor(normaliser.input_offset, dtype=torch.float64))
            self.input_scale.copy_(torch.tensor(normaliser.input_scale, dtype=torch.float64))
            self.output_offset.fill_(float(normaliser.output_offset))
            self.output_scale.fill_(float(normaliser.output_scale))

    @property
    def normaliser(self) -> Normaliser:
        """The current normalisation."""
        io = self.input_offset.detach().double().tolist()
        sc = self.input_scale.detach().double().tolist()
        return Normaliser((io[0], io[1]), (sc[0], sc[1]), float(self.output_offset),
                          float(self.output_scale))

    def normalised_forward(self, xn: torch.Tensor) -> torch.Tensor:
        """Normalised output for normalised inputs ``xn`` of shape ``(..., 2)``."""
        h = torch.tanh(xn @ self.hidden[:, :2].T + self.hidden[:, 2])
        return torch.tanh(h @ self.output[:4] + self.output[4])

    def forward(self, inputs: torch.Tensor) -> torch.Tensor:
        """Friction estimate [N] for ``inputs[..., 0]`` = force [N], ``inputs[..., 1]`` = m/s."""
        xn = (inputs - self.input_offset) / self.input_scale
        return self.output_offset + self.output_scale * self.normalised_forward(xn)

    def to_estimator(self, metadata: dict[str, Any] | None = None) -> NetworkEstimator:
        """The NumPy estimator with these weights (float64 copies)."""
        def a(t: torch.Tensor) -> np.ndarray:
            return t.detach().cpu().double().numpy().copy()

        return NetworkEstimator(hidden=a(self.hidden), output=a(self.output),
                                input_offset=a(self.input_offset),
                                input_scale=a(self.input_scale),
                                output_offset=float(self.output_offset),
                                output_scale=float(self.output_scale),
                                metadata=dict(metadata or {}))

    @classmethod
    def from_estimator(cls, estimator: NetworkEstimator, *,
                       dtype: torch.dtype = torch.float64) -> FrictionNet:
        """A module holding the weights and normalisation of a `NetworkEstimator`."""
        net = cls(dtype=dtype)
        with torch.no_grad():
            net.hidden.copy_(torch.tensor(estimator.hidden.tolist(), dtype=torch.float64))
            net.output.copy_(torch.tensor(estimator.output.tolist(), dtype=torch.float64))
        io, sc = estimator.input_offset, estimator.input_scale
        net.set_normaliser(Normaliser((float(io[0]), float(io[1])), (float(sc[0]), float(sc[1])),
                                      estimator.output_offset, estimator.output_scale))
        return net


def _augment(xn: np.ndarray | torch.Tensor, dtype: torch.dtype) -> torch.Tensor:
    """Features-major training layout: a contiguous 3×N tensor (e1n; e2n; ones)."""
    x = torch.as_tensor(np.asarray(xn), dtype=dtype)
    return torch.cat([x, torch.ones(1, x.shape[1], dtype=dtype)], 0).contiguous()


@torch.no_grad()
def _loss_and_grad(hidden: torch.Tensor, output: torch.Tensor, xa: torch.Tensor,
                   y: torch.Tensor, scale: float, grad_hidden: torch.Tensor,
                   grad_output: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Closed-form backpropagation for the 2-4-1 tanh net on a features-major batch.

    With ``H = tanh(hidden @ xa)`` (4×n), ``o = tanh(output[:4] @ H + output[4])`` and the
    loss ``L = (scale/2) · Σ (o − y)²`` (``scale = 2/n`` gives the mean squared error), the
    exact gradients are written into ``grad_hidden`` (4×3) and ``grad_output`` (5).

    Parameters
    ----------
    hidden, output : Tensor
        Weights (4×3 and 5).
    xa : Tensor
        3×n normalised inputs with a row of ones (the bias input).
    y : Tensor
        n normalised targets.
    scale : float
        Gradient scale, 2/n for the mean squared error over n samples.
    grad_hidden, grad_output : Tensor
        Outputs (overwritten).

    Returns
    -------
    (Tensor, Tensor)
        0-d sums over the batch of |o − y| and (o − y)².
    """
    h = torch.tanh(hidden @ xa)                      # 4×n
    o = torch.tanh(torch.addmv(output[4:5].expand(h.shape[1]), h.T, output[:4]))
    d = o - y
    abs_sum = d.abs().sum()
    sq_sum = d.dot(d)
    g = torch.addcmul(d, d, o.mul_(o), value=-1.0).mul_(scale)   # dL/dz_out = s·d·(1 − o²)
    torch.mv(h, g, out=grad_output[:4])
    grad_output[4] = g.sum()
    wg = torch.outer(output[:4], g)                  # 4×n
    dh = torch.addcmul(wg, wg, h.mul_(h), value=-1.0)    # (1 − H²)·(w ⊗ g)
    torch.mm(dh, xa.T, out=grad_hidden)
    return abs_sum, sq_sum
