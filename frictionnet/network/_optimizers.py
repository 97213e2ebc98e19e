"""Full-batch second-order trainers, run without the Lightning Trainer: L-BFGS
(``torch.optim.LBFGS``) and Levenberg–Marquardt (``scipy.optimize.least_squares`` with the
residual Jacobian: the closed form for one-hidden-layer tanh networks, ``torch.func.jacfwd``
otherwise). Both work in float64 on the normalised least-squares problem
``min ½ Σ (o(x_n; w) − y_n)²`` and leave the trained weights in the module.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

from ._model import FrictionNet, _loss_and_grad, closed_form_supported

__all__: list[str] = []

STOP_CONVERGED = "converged"
STOP_MAX_ITERATIONS = "max_iterations"
STOP_TARGET = "target_error"


@dataclass
class DirectFit:
    """Outcome of a full-batch trainer: stop reason, iterations and the error history."""

    reason: str
    iterations: int
    evaluations: int
    history: list[float] = field(default_factory=list)
    message: str = ""


def _closed_form_jacobian(net: FrictionNet, w: torch.Tensor, xa: torch.Tensor) -> torch.Tensor:
    """D o_n / d w (n × n_layer_weights) for a one-hidden-layer tanh net, in the spec's layout.

    ``o = act(v · H + c)``, ``H = tanh(W xa)``: ∂o/∂v_j = a'·H_j, ∂o/∂c = a',
    ∂o/∂W_ji = a'·v_j·(1 − H_j²)·xa_i with ``a' = 1 − o²`` (tanh) or 1 (linear).
    """
    spec = net.spec
    (sl_h, n_prev, width), (sl_o, _, _) = spec.layer_slices()
    hidden = w[sl_h].view(width, n_prev + 1)
    out = w[sl_o]
    n = xa.shape[1]
    jt = torch.empty(spec.n_layer_weights, n, dtype=w.dtype)     # P×n, rows in layout order
    h = torch.tanh(hidden @ xa)                                    # W×n
    z = torch.addmv(out[width:width + 1].expand(n), h.T, out[:width])
    ap = jt[-1]
    if spec.output_activation == "tanh":
        torch.tanh(z, out=ap)
        ap.mul_(ap).neg_().add_(1.0)                               # a' = 1 − o²
    else:
        ap.fill_(1.0)
    torch.mul(h, ap, out=jt[sl_o.start:sl_o.stop - 1])            # ∂o/∂v_j = a'·H_j
    dh = h.mul_(h).neg_().add_(1.0).mul_(ap).mul_(out[:width, None])   # a'·v_j·(1 − H_j²)
    torch.mul(dh[:, None, :], xa[None, :, :],
              out=jt[sl_h].view(width, n_prev + 1, n))             # ∂o/∂W_ji
    return jt.T                                                    # n×P, column-major


def residual_jacobian(net: FrictionNet, w: torch.Tensor, xa: torch.Tensor) -> torch.Tensor:
    """Jacobian of the normalised outputs with respect to the layer weights (n × P)."""
    if closed_form_supported(net.spec):
        return _closed_form_jacobian(net, w, xa)
    xn = xa[:-1].T
    return torch.func.jacfwd(lambda ww: net.normalised_forward(xn, ww))(w)


def train_lm(net: FrictionNet, xa: torch.Tensor, y: torch.Tensor, *, max_iterations: int,
             method: str = "lm") -> DirectFit:
    """Levenberg–Marquardt (``scipy.optimize.least_squares``) on the normalised residuals.

    Parameters
    ----------
    net : FrictionNet
        Initialised network (its weights are the start point; overwritten with the result).
    xa, y : Tensor
        (n_in + 1)×n normalised inputs with a ones row, n normalised targets.
    max_iterations : int
        Limit on Jacobian evaluations (= LM iterations).
    method : {"lm", "trf"}
        MINPACK's Levenberg–Marquardt or scipy's trust-region reflective.
    """
    from scipy.optimize import least_squares

    xa64, y64 = xa.double(), y.double()
    xn = xa64[:-1].T
    history: list[float] = []
    n = y64.shape[0]

    def fun(w: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            r = (net.normalised_forward(xn, torch.from_numpy(w)) - y64).numpy()
        history.append(float(np.abs(r).sum() / n))
        return r

    def jac(w: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return np.asfortranarray(residual_jacobian(net, torch.from_numpy(w), xa64).numpy())

    w0 = net.weights.detach().double().numpy().copy()
    n_jev = max(1, int(max_iterations))
    res = least_squares(fun, w0, jac=jac, method=method, max_nfev=n_jev)
    with torch.no_grad():
        net.weights.copy_(torch.from_numpy(res.x))
    reason = STOP_MAX_ITERATIONS if res.status == 0 else STOP_CONVERGED
    return DirectFit(reason=reason, iterations=int(res.njev or 0), evaluations=int(res.nfev),
                     history=history, message=str(res.message))


def train_lbfgs(net: FrictionNet, xa: torch.Tensor, y: torch.Tensor, *, max_iterations: int,
                target_error: float) -> DirectFit:
    """Full-batch ``torch.optim.LBFGS`` (strong-Wolfe line search) on the mean squared error.

    Stops at ``max_iterations`` L-BFGS iterations, when the optimizer's own tolerances are
    met, or — checked between blocks of 20 iterations — when the paper's total output error
    Σ|err|/N falls below ``target_error``.
    """
    xa64, y64 = xa.double(), y.double()
    n = y64.shape[0]
    w = net.weights
    if w.dtype != torch.float64:
        raise TypeError("train_lbfgs needs a float64 network")
    grad = torch.zeros_like(w)
    w.grad = grad
    history: list[float] = []
    closed = closed_form_supported(net.spec)

    def closure() -> torch.Tensor:
        if closed:
            gh = net.layer(0, grad)
            go = net.layer(1, grad).view(-1)
            a, s = _loss_and_grad(net.hidden, net.output, xa64, y64, 2.0 / n, gh, go,
                                  net.spec.output_activation)
        else:
            wd = w.detach().requires_grad_(True)
            with torch.enable_grad():
                d = net.normalised_forward(xa64[:-1].T, wd) - y64
                s = d.dot(d)
                (g,) = torch.autograd.grad(s / n, wd)
            grad.copy_(g)
            a = d.detach().abs().sum()
            s = s.detach()
        w.grad = grad
        history.append(float(a) / n)
        return s / n

    block = 20
    opt = torch.optim.LBFGS([w], lr=1.0, max_iter=block, history_size=20,
                            tolerance_grad=1e-10, tolerance_change=1e-14,
                            line_search_fn="strong_wolfe")
    done = 0
    reason = STOP_MAX_ITERATIONS
    while done < max_iterations:
        opt.param_groups[0]["max_iter"] = min(block, max_iterations - done)
        before = opt.state[w].get("n_iter", 0)
        opt.step(closure)
        step_iters = opt.state[w].get("n_iter", 0) - before
        done += step_iters
        if history and history[-1] < target_error:
            reason = STOP_TARGET
            break
        if step_iters < opt.param_groups[0]["max_iter"]:
            reason = STOP_CONVERGED
            break
    evaluations = len(history)
    return DirectFit(reason=reason, iterations=int(done), evaluations=evaluations,
                     history=history)
