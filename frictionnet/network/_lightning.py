"""Lightning pieces of the paper's SGD training: the data module (time-block split), the module
(chunks of full-batch iterations, manual SGD + momentum) and the paper's stopping rule. How a
Lightning step relates to the paper's iterations: docs/SPEC.md §6, *SGD in Lightning*.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import lightning as L
import numpy as np
import pandas as pd
import torch

from ..errors import InputError, ParameterError
from ..estimators import NetSpec
from ._model import (
    FrictionNet,
    Normaliser,
    _augment,
    _closed_form_step,
    _ClosedFormWorkspace,
    closed_form_supported,
)

__all__ = ["FrictionDataModule", "FrictionLightningModule", "PaperStoppingRule"]

STOP_TARGET = "target_error"
STOP_MAX_ITERATIONS = "max_iterations"


class _Repeat(torch.utils.data.Dataset):
    """A dataset whose every item is the same tuple of tensors (one full batch)."""

    def __init__(self, tensors: Sequence[torch.Tensor], length: int) -> None:
        self.tensors = tuple(tensors)
        self.length = int(length)

    def __len__(self) -> int:
        return self.length

    def __getitem__(self, index: int) -> tuple[torch.Tensor, ...]:
        return self.tensors


def _dtype(name: str | torch.dtype) -> torch.dtype:
    if isinstance(name, torch.dtype):
        return name
    try:
        return {"float32": torch.float32, "float64": torch.float64}[name]
    except KeyError:
        raise ParameterError("dtype", f"expected 'float32' or 'float64', got {name!r}") from None


class FrictionDataModule(L.LightningDataModule):
    """Training patterns → normalised, features-major tensors, with a held-out time block.

    Parameters
    ----------
    patterns : DataFrame
        Columns of the spec's inputs (default ``force`` [N], ``velocity`` [m/s]) and
        ``friction`` [N] (the target FAc), optionally ``t`` [s] and ``true_friction`` [N], in
        time order (as `frictionnet.data` writes them).
    spec : NetSpec, optional
        Network whose inputs are read (default the paper's, Eq. 12).
    validation_fraction : float
        Fraction of the rows, taken as the LAST block in file order — the end of the log in
        time, not at random: neighbouring samples are strongly correlated — held out for
        validation; 0 < f < 1 (`frictionnet.selection.holdout_split`). Rows are not re-sorted
        by ``t``: patterns of several logs joined one after another (each starting at t = 0)
        keep their order, and the held-out block is the end of the last log.
    validation : DataFrame, optional
        The validation block itself (same columns): every row of ``patterns`` is then
        trained on and ``validation_fraction`` is not used.
    batch_size : int or None
        None (default) = full batch, the paper's rule; otherwise mini-batches of this size,
        reshuffled each pass (one paper iteration is still one pass over all patterns).
    steps_per_epoch : int
        Lightning steps per epoch; validation and checkpointing happen at epoch ends.
    output_margin : float
        Output-scale head-room, see `Normaliser.fit`.
    dtype : str
        ``"float32"`` (default, faster) or ``"float64"``.

    Notes
    -----
    The normalisation is fitted on the training block only. Under DDP each process takes an
    interleaved share (rows rank, rank + world, ...) of the training block; full-batch
    gradients are then summed exactly, and with mini-batches every process draws
    ``batch_size`` rows of its share per step (effective batch ``world × batch_size``).
    """

    def __init__(self, patterns: pd.DataFrame, *, spec: NetSpec | None = None,
                 validation_fraction: float = 0.2, validation: pd.DataFrame | None = None,
                 batch_size: int | None = None,
                 steps_per_epoch: int = 10, output_margin: float = 1.25,
                 dtype: str = "float32") -> None:
        super().__init__()
        from ..selection import holdout_split

        self.spec = NetSpec() if spec is None else spec
        if not 0.0 < validation_fraction < 1.0:
            raise ParameterError("validation_fraction", f"must be in (0, 1), "
                                 f"got {validation_fraction}")
        if batch_size is not None and batch_size < 1:
            raise ParameterError("batch_size", f"must be ≥ 1 or None, got {batch_size}")
        if steps_per_epoch < 1:
            raise ParameterError("steps_per_epoch", f"must be ≥ 1, got {steps_per_epoch}")
        for frame in (patterns, validation):
            for col in (*self.spec.inputs, "friction"):
                if frame is not None and col not in frame.columns:
                    raise InputError(f"patterns: missing column '{col}'"
                                     + (f" (the network's inputs are "
                                        f"{','.join(self.spec.inputs)})"
                                        if col != "friction" else ""))
        if validation is None:
            train, val = holdout_split(patterns, fraction=validation_fraction)
        else:
            train, val = patterns.reset_index(drop=True), validation
        if len(train) < 8 or len(val) < 2:
            raise InputError(f"patterns: {len(patterns)} rows are too few to train and "
                             "validate")
        self.validation_fraction = float(len(val) / (len(train) + len(val)))
        self.batch_size = batch_size
        self.steps_per_epoch = int(steps_per_epoch)
        self.dtype = _dtype(dtype)
        self.train_frame = train
        self.val_frame = val
        self.normaliser = Normaliser.fit(*(train[c].to_numpy() for c in self.spec.inputs),
                                         train["friction"].to_numpy(),
                                         output_margin=output_margin)
        self.n_train_total = len(self.train_frame)
        self._train: tuple[torch.Tensor, torch.Tensor] | None = None
        self._val: tuple[torch.Tensor, torch.Tensor] | None = None

    def normalise(self, frame: pd.DataFrame) -> tuple[torch.Tensor, torch.Tensor]:
        """((n_in + 1)×n inputs with a ones row, n targets) normalised, as training tensors."""
        nz = self.normaliser
        x = np.stack([(frame[c].to_numpy(float) - nz.input_offset[i]) / nz.input_scale[i]
                      for i, c in enumerate(self.spec.inputs)])
        y = (frame["friction"].to_numpy(float) - nz.output_offset) / nz.output_scale
        return _augment(x, self.dtype), torch.as_tensor(y, dtype=self.dtype).contiguous()

    def setup(self, stage: str | None = None) -> None:
        """Build the (local) training tensors and the validation tensors."""
        rank, world = 0, 1
        trainer = getattr(self, "trainer", None)
        if trainer is not None:
            rank, world = trainer.global_rank, trainer.world_size
        local = self.train_frame.iloc[rank::world] if world > 1 else self.train_frame
        self._train = self.normalise(local)
        self._val = self.normalise(self.val_frame)

    def train_dataloader(self) -> torch.utils.data.DataLoader:
        """``steps_per_epoch`` items, each the full local training block."""
        if self._train is None:
            self.setup("fit")
        return torch.utils.data.DataLoader(_Repeat(self._train, self.steps_per_epoch),
                                           batch_size=None, shuffle=False)

    def val_dataloader(self) -> torch.utils.data.DataLoader:
        """One item: the whole held-out time block."""
        if self._val is None:
            self.setup("fit")
        return torch.utils.data.DataLoader(_Repeat(self._val, 1), batch_size=None,
                                           shuffle=False)


class PaperStoppingRule(L.Callback):
    """The paper's stopping rule: target total output error, or an iteration limit.

    The total output error is Σ|o − y| / N on the normalised output over all training
    patterns (over all processes under DDP). Training stops after the first iteration whose
    error is below ``target_error`` (reason ``"target_error"``) or after ``max_iterations``
    iterations (reason ``"max_iterations"``).

    Parameters
    ----------
    target_error : float
        Threshold on the total output error (paper: 0.01).
    max_iterations : int
        Iteration limit (paper: 10000).

    Attributes
    ----------
    iterations : int
        Iterations done.
    reason : str or None
        ``"target_error"``, ``"max_iterations"`` or None while running.
    history : list of float
        Total output error of every iteration.
    """

    def __init__(self, target_error: float = 0.01, max_iterations: int = 10000) -> None:
        if not target_error >= 0:
            raise ParameterError("target_error", f"must be ≥ 0, got {target_error}")
        if int(max_iterations) < 1:
            raise ParameterError("max_iterations", f"must be ≥ 1, got {max_iterations}")
        self.target_error = float(target_error)
        self.max_iterations = int(max_iterations)
        self.reset()

    def reset(self) -> None:
        """Forget the progress of a previous fit."""
        self.iterations = 0
        self.reason: str | None = None
        self.history: list[float] = []

    @property
    def stopped(self) -> bool:
        """True once the rule has fired."""
        return self.reason is not None

    def record(self, error: float) -> bool:
        """Record the error of one finished iteration; return True if training must stop."""
        self.iterations += 1
        self.history.append(error)
        if error < self.target_error:
            self.reason = STOP_TARGET
        elif self.iterations >= self.max_iterations:
            self.reason = STOP_MAX_ITERATIONS
        return self.reason is not None

    def setup(self, trainer: L.Trainer, pl_module: L.LightningModule, stage: str) -> None:
        """Attach the rule to the module, which calls `record` after every iteration."""
        self.reset()
        pl_module.stopping_rule = self

    def on_train_batch_end(self, trainer: L.Trainer, pl_module: L.LightningModule,
                           outputs: Any, batch: Any, batch_idx: int) -> None:
        """Stop the trainer once the rule has fired inside the step's chunk."""
        if self.stopped:
            trainer.should_stop = True

    def state_dict(self) -> dict[str, Any]:
        """Progress, stored in checkpoints."""
        return {"iterations": self.iterations, "reason": self.reason,
                "target_error": self.target_error, "max_iterations": self.max_iterations}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        """Restore progress from a checkpoint."""
        self.iterations = int(state_dict["iterations"])
        self.reason = state_dict["reason"]


class FrictionLightningModule(L.LightningModule):
    """Trains `FrictionNet` by backpropagation with momentum (SGD + momentum).

    Parameters
    ----------
    spec : NetSpec, optional
        Network architecture (default the paper's 2-4-1, Eq. 12).
    lr : float
        Learning rate of the mean-squared-error gradient on the normalised output.
    momentum : float
        Momentum factor (0 ≤ momentum < 1).
    iterations_per_step : int
        Paper iterations run inside one Lightning step (docs/SPEC.md §6).
    dtype : str
        ``"float32"`` or ``"float64"``.
    seed : int
        Seed of the mini-batch shuffling generator.
    log_figures : bool
        Log an estimated-vs-computed friction figure at the final validation.
    gradient : {"auto", "closed_form", "autograd"}
        ``"auto"`` uses the closed form where it applies (`closed_form_supported`), autograd
        otherwise.

    Notes
    -----
    Logged: ``train/loss`` (MSE, normalised), ``train/total_output_error`` (Σ|err|/N,
    normalised), ``train/lr``; at validation ``val/total_output_error``, ``val/rms_error_N``
    (against the target FAc) and ``val/rms_true_error_N`` (against ``true_friction`` when the
    patterns have it); a figure ``val/friction`` at the final validation.
    """

    def __init__(self, *, spec: NetSpec | None = None, lr: float = 0.5, momentum: float = 0.9,
                 iterations_per_step: int = 100, dtype: str = "float32", seed: int = 0,
                 log_figures: bool = True, gradient: str = "auto") -> None:
        super().__init__()
        if not lr > 0:
            raise ParameterError("lr", f"must be > 0, got {lr}")
        if not 0.0 <= momentum < 1.0:
            raise ParameterError("momentum", f"must be in [0, 1), got {momentum}")
        if iterations_per_step < 1:
            raise ParameterError("iterations_per_step", f"must be ≥ 1, got {iterations_per_step}")
        spec = NetSpec() if spec is None else spec
        if gradient not in ("auto", "closed_form", "autograd"):
            raise ParameterError("gradient", f"expected auto, closed_form or autograd, "
                                             f"got {gradient!r}")
        if gradient == "closed_form" and not closed_form_supported(spec):
            raise ParameterError("gradient", f"the closed form needs one tanh hidden layer, "
                                             f"not {spec.name}")
        self.save_hyperparameters({"spec": spec.to_dict(), "lr": lr, "momentum": momentum,
                                   "iterations_per_step": iterations_per_step, "dtype": dtype,
                                   "seed": seed, "log_figures": log_figures,
                                   "gradient": gradient})
        self.automatic_optimization = False
        self.spec = spec
        self.closed_form = gradient != "autograd" and closed_form_supported(spec)
        self.net = FrictionNet(spec=spec, dtype=_dtype(dtype))
        self.stopping_rule: PaperStoppingRule | None = None
        self.val_history: list[tuple[int, float]] = []
        self.last_val: dict[str, float] = {}
        self._figure_logged = False
        self.figure_rgba: tuple[int, np.ndarray] | None = None
        self._gbuf: torch.Tensor | None = None
        self._n_total: int | None = None
        self._gen: torch.Generator | None = None
        self.iteration = 0
        self._opt_steps = 0
        self._ws: _ClosedFormWorkspace | None = None

    # ------------------------------------------------------------------ setup
    def setup(self, stage: str) -> None:
        """Copy the data module's normalisation into the network buffers."""
        dm = getattr(self.trainer, "datamodule", None) if self._trainer is not None else None
        if dm is not None and getattr(dm, "normaliser", None) is not None:
            self.net.set_normaliser(dm.normaliser)

    def configure_optimizers(self) -> torch.optim.Optimizer:
        """SGD with momentum."""
        return torch.optim.SGD(self.net.parameters(), lr=self.hparams.lr,
                               momentum=self.hparams.momentum)

    def _dist(self) -> Any:
        dist = torch.distributed
        if dist.is_available() and dist.is_initialized() and dist.get_world_size() > 1:
            return dist
        return None

    def _prepare(self, n_local: int) -> None:
        dtype = self.net.weights.dtype
        # One flat buffer (one all-reduce under DDP): the layer-weight gradients in the spec's
        # layout, then Σ|err| and Σerr².
        self._nw = self.spec.n_layer_weights
        self._gbuf = torch.zeros(self._nw + 2, dtype=dtype)
        self._attach_grads()
        n = torch.tensor([float(n_local)], dtype=torch.float64)
        dist = self._dist()
        if dist is not None:
            dist.all_reduce(n)
        self._n_total = int(n.item())
        self._gen = torch.Generator().manual_seed(int(self.hparams.seed) + self.global_rank)

    def _attach_grads(self) -> None:
        # Lightning may reset .grad to None between epochs; point it back at the buffer.
        grad = self._gbuf[:self._nw]
        self.net.weights.grad = grad
        if self.closed_form:
            self._grad_views = (self.net.layer(0, grad), self.net.layer(1, grad).view(-1))

    # ------------------------------------------------------------------ training
    def _loss_and_grad(self, xa: torch.Tensor, y: torch.Tensor, scale: float
                       ) -> tuple[torch.Tensor, torch.Tensor]:
        """Σ|err|, Σerr² of the batch; the gradient of (scale/2)·Σerr² into the buffer."""
        net = self.net
        if self.closed_form:
            gh, go = self._grad_views                   # called under torch.no_grad()
            return _closed_form_step(self._hidden, self._output, xa, y, scale, gh, go,
                                     self.spec.output_activation)
        w = net.weights.detach().requires_grad_(True)
        with torch.enable_grad():
            d = net.normalised_forward(xa[:-1].T, w) - y
            sq = d.dot(d)
            (g,) = torch.autograd.grad(sq * (0.5 * scale), w)
        self._gbuf[:self._nw].copy_(g)
        d = d.detach()
        return d.abs().sum(), sq.detach()

    def _update(self, opt: torch.optim.Optimizer) -> None:
        """One SGD + momentum update, the operations of ``torch.optim.SGD.step`` in place."""
        p = self.net.weights                            # called under torch.no_grad()
        state = opt.state[p]
        buf = state.get("momentum_buffer")
        if self._momentum == 0.0:
            p.add_(p.grad, alpha=-self._lr)
        elif buf is None:
            state["momentum_buffer"] = torch.clone(p.grad).detach()
            p.add_(state["momentum_buffer"], alpha=-self._lr)
        else:
            buf.mul_(self._momentum).add_(p.grad)
            p.add_(buf, alpha=-self._lr)

    def _workspace(self, xa: torch.Tensor, y: torch.Tensor) -> _ClosedFormWorkspace | None:
        """The preallocated closed-form step for this full batch (None for autograd)."""
        if not self.closed_form:
            return None
        ws = self._ws
        if ws is None or ws.xa is not xa or ws.y is not y:
            ws = self._ws = _ClosedFormWorkspace(self.spec.hidden[0], xa, y,
                                                 self.spec.output_activation)
        return ws

    def _full_batch_iteration(self, opt: Any, xa: torch.Tensor, y: torch.Tensor,
                              dist: Any) -> tuple[float, float, int]:
        buf = self._gbuf
        ws = self._ws
        if ws is not None:
            a, s = ws.step(self._hidden, self._output, 2.0 / self._n_total, *self._grad_views)
        else:
            a, s = self._loss_and_grad(xa, y, 2.0 / self._n_total)
        if dist is not None:
            buf[self._nw] = a
            buf[self._nw + 1] = s
            dist.all_reduce(buf)
            a_sum, s_sum = buf[self._nw].item(), buf[self._nw + 1].item()
        else:
            a_sum, s_sum = a.item(), s.item()
        self._update(opt)
        return a_sum / self._n_total, s_sum / self._n_total, 1

    def _mini_batch_iteration(self, opt: Any, xa: torch.Tensor, y: torch.Tensor,
                              dist: Any) -> tuple[float, float, int]:
        buf = self._gbuf
        n = y.shape[0]
        world = dist.get_world_size() if dist is not None else 1
        n_batches = max(1, math.ceil(self._n_total / world / self.trainer.datamodule.batch_size))
        a_sum = s_sum = 0.0
        steps = 0
        for idx in torch.tensor_split(torch.randperm(n, generator=self._gen), n_batches):
            a, s = self._loss_and_grad(xa[:, idx], y[idx], 2.0 / (max(len(idx), 1) * world))
            if dist is not None:
                buf[self._nw] = a
                buf[self._nw + 1] = s
                dist.all_reduce(buf)      # local grads were scaled by 1/world: sum = mean
                a, s = buf[self._nw], buf[self._nw + 1]
            a_sum += a.item()
            s_sum += s.item()
            self._update(opt)
            steps += 1
        return a_sum / self._n_total, s_sum / self._n_total, steps

    def _closed_form_chunk(self, opt: torch.optim.Optimizer, record: Any
                           ) -> tuple[int, int, float, float, float]:
        """`_full_batch_iteration` up to ``iterations_per_step`` times, in one process, with
        the closed-form gradient: the same operations in the same order, with the loop's
        Python overhead out of the way (the workspace's step bound to its operands once per
        chunk, locals for every attribute, the scalars as 0-d tensors, one ``.item()`` per
        iteration: the squared errors are read once at the end of the chunk).

        Returns (iterations, optimizer steps, last error, Σ error, Σ mean squared error).
        """
        n = self._n_total
        p = self.net.weights
        grad = p.grad
        state = opt.state[p]
        lr, momentum = self._lr, self._momentum
        neg_lr = -lr
        buf = state.get("momentum_buffer")
        # the first update's momentum buffer, a normal tensor (one made inside inference mode
        # could not be updated in place outside it, e.g. by SGD.step after training)
        fresh = torch.empty_like(grad) if buf is None and momentum != 0.0 else None
        squares = []
        append = squares.append
        err_sum = err = 0.0
        k = 0
        # inference mode: the kernels of no_grad (same results) without the autograd
        # dispatch, ~1 µs less per operation; every tensor made inside stays inside
        with torch.inference_mode():
            step = self._ws.bind(self._hidden, self._output, 2.0 / n, *self._grad_views)
            # buf·μ with μ a 0-d tensor of the weights' dtype: the float's product
            momentum_t = torch.tensor(momentum, dtype=p.dtype)
            for k in range(1, self.hparams.iterations_per_step + 1):  # noqa: B007
                a, sq = step()
                err = a.item() / n
                append(sq)
                # the update of `_update`, i.e. of torch.optim.SGD.step
                if buf is not None:
                    buf.mul_(momentum_t).add_(grad)
                    p.add_(buf, alpha=neg_lr)
                elif fresh is None:                     # momentum 0
                    p.add_(grad, alpha=neg_lr)
                else:                                   # buf = clone(grad) on the first step
                    buf = state["momentum_buffer"] = fresh.copy_(grad)
                    p.add_(buf, alpha=neg_lr)
                err_sum += err
                if record(err):
                    break
            mse = torch.stack(squares).tolist()
        mse_sum = 0.0
        for x in mse:
            mse_sum += x / n
        return k, k, err, err_sum, mse_sum

    def training_step(self, batch: tuple[torch.Tensor, torch.Tensor], batch_idx: int) -> None:
        """Run up to ``iterations_per_step`` paper iterations on the full (local) batch."""
        xa, y = batch
        if self._gbuf is None:
            self._prepare(y.shape[0])
        elif self.net.weights.grad is None:
            self._attach_grads()
        opt = self.optimizers(use_pl_optimizer=False)       # torch SGD, no hooks (SPEC §6)
        group = opt.param_groups[0]
        if group.get("nesterov") or group.get("dampening") or group.get("weight_decay") \
                or group.get("maximize"):
            raise ParameterError("optimizer", "the in-place update implements plain SGD with "
                                              "momentum only")
        self._lr, self._momentum = float(group["lr"]), float(group["momentum"])
        dist = self._dist()
        mini = getattr(self.trainer.datamodule, "batch_size", None) is not None
        step = self._mini_batch_iteration if mini else self._full_batch_iteration
        rule = self.stopping_rule
        record = rule.record if rule is not None else (lambda e: False)
        if self.closed_form:
            self._hidden, self._output = self.net.hidden, self.net.output
        self._ws = None if mini else self._workspace(xa, y)
        err_sum = mse_sum = 0.0
        k = steps = 0
        # counters are locals inside the chunk (nn.Module.__setattr__ costs ~1 µs a call)
        if self._ws is not None and dist is None:
            k, steps, err, err_sum, mse_sum = self._closed_form_chunk(opt, record)
        else:
            with torch.no_grad():
                for k in range(1, self.hparams.iterations_per_step + 1):  # noqa: B007
                    err, mse, n_steps = step(opt, xa, y, dist)
                    err_sum += err
                    mse_sum += mse
                    steps += n_steps
                    if record(err):
                        break
        self.iteration += k
        self._opt_steps += steps
        self._advance_global_step(steps)
        self._log_scalars({"train/total_output_error": err_sum / k, "train/loss": mse_sum / k,
                           "train/lr": self._lr})
        if self._trainer.progress_bar_callback is not None:
            # for the bar only (~1 ms a call: with the bar off, a tenth of the chunk's time);
            # the checkpoint names take ``iteration`` from validation_step
            self.log("error", err, prog_bar=True, logger=False, on_step=True, batch_size=1)
            self.log("iteration", self.iteration, prog_bar=True, logger=False,
                     on_step=True, batch_size=1)

    def _advance_global_step(self, n: int) -> None:
        # The torch optimizer was stepped directly; tell Lightning's progress tracker (what
        # its LightningOptimizer wrapper does per call) so global_step counts those steps.
        try:
            progress = self.trainer.fit_loop.epoch_loop.manual_optimization.optim_step_progress
        except AttributeError:      # pragma: no cover - a Lightning without this tracker
            return
        for _ in range(n):
            progress.increment_ready()
            progress.increment_completed()

    def _log_scalars(self, metrics: dict[str, float]) -> None:
        # Straight to the logger with the paper iteration as the step axis (Lightning's own
        # step-based logging would count chunks, and epoch logging epochs).
        if self.logger is not None and self.global_rank == 0:
            self.logger.log_metrics(metrics, step=int(self.iteration))

    # ------------------------------------------------------------------ validation
    def validation_step(self, batch: tuple[torch.Tensor, torch.Tensor], batch_idx: int) -> None:
        """Held-out error on the validation time block (normalised and in newtons)."""
        xa, y = batch
        with torch.no_grad():
            o = self.net.normalised_forward(xa[:-1].T)
        d = (o - y).double()
        scale = float(self.net.output_scale)
        metrics = {"val/total_output_error": float(d.abs().mean()),
                   "val/rms_error_N": float(d.pow(2).mean().sqrt()) * scale}
        dm = getattr(self.trainer, "datamodule", None)
        frame = getattr(dm, "val_frame", None)
        if frame is not None and "true_friction" in frame.columns and len(frame) == len(y):
            est = float(self.net.output_offset) + scale * o.double().numpy()
            true = frame["true_friction"].to_numpy(float)
            metrics["val/rms_true_error_N"] = float(np.sqrt(np.mean((est - true) ** 2)))
        # for ModelCheckpoint's monitor; identical on every process (each evaluates the whole
        # block), so no sync is needed
        # ``iteration`` for ModelCheckpoint's file name (best-iterN.ckpt)
        self.log_dict({**metrics, "iteration": float(self.iteration)}, on_step=False,
                      on_epoch=True, batch_size=1, logger=False)
        self._log_scalars(metrics)
        self.last_val = metrics
        self.val_history.append((self.iteration, metrics["val/total_output_error"]))
        final = (self.trainer.should_stop or (self.stopping_rule is not None
                                              and self.stopping_rule.stopped)
                 or self.current_epoch + 1 >= (self.trainer.max_epochs or 0))
        if final and self.hparams.log_figures and not self._figure_logged \
                and frame is not None and self.global_rank == 0:
            self._log_figure(frame, o.double().numpy())

    def _log_figure(self, frame: pd.DataFrame, out_n: np.ndarray) -> None:
        experiment = getattr(self.logger, "experiment", None) if self.logger else None
        if experiment is None or not hasattr(experiment, "add_figure"):
            return
        from ._plots import friction_figure

        est = float(self.net.output_offset) + float(self.net.output_scale) * out_n
        fig = friction_figure(frame, est)
        experiment.add_figure("val/friction", fig, global_step=self.iteration, close=True)
        self._figure_logged = True
        # the rendered image, so that train_network can write friction_validation.png of the
        # same final network without drawing the figure a second time (~0.15 s)
        canvas = getattr(fig, "canvas", None)
        if canvas is not None and hasattr(canvas, "buffer_rgba"):
            self.figure_rgba = (self.iteration, np.asarray(canvas.buffer_rgba()).copy())

