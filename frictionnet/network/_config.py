"""`TrainConfig`: how a friction network is trained, in five small frozen groups — optimizer,
stopping rule, validation and restarts, logging, compute — plus the seed and the output
normalisation's head-room. The paper's values are the defaults.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from ..errors import ParameterError

__all__ = ["OptimizerConfig", "StoppingConfig", "ValidationConfig", "LoggingConfig",
           "ComputeConfig", "TrainConfig", "OPTIMIZERS", "DEFAULT_ITERATIONS"]

#: Optimizers `OptimizerConfig.name` accepts.
OPTIMIZERS = ("sgd", "lbfgs", "lm")
#: Iteration limit of each optimizer when `StoppingConfig.max_iterations` is None.
DEFAULT_ITERATIONS = {"sgd": 10000, "lbfgs": 500, "lm": 150}
#: Largest SGD learning rate accepted: on the normalised patterns (inputs and target of
#: order 1) the paper's rule trains with 0.5; a step of 100 already drives every tanh unit
#: into saturation, and beyond the weights overflow.
MAX_LR = 100.0


def _bad(name: str, text: str) -> None:
    raise ParameterError(name, text)


def _count(value: Any) -> bool:
    return not isinstance(value, bool) and isinstance(value, int | float) and int(value) == value


@dataclass(frozen=True)
class OptimizerConfig:
    """The optimizer and its numerics.

    Parameters
    ----------
    name : {"sgd", "lbfgs", "lm"}
        ``"sgd"``: the paper's backpropagation with momentum and stopping rule (Lightning);
        ``"lbfgs"``: torch.optim.LBFGS, full batch, float64; ``"lm"``: Levenberg–Marquardt
        (scipy.optimize.least_squares) with the residual Jacobian from torch, float64.
    lr, momentum : float
        SGD learning rate (in (0, `MAX_LR`]) and momentum (gradient of the MSE on the
        normalised output). The paper does not give them; 0.5 and 0.9 train the default
        simulated log in a few hundred full-batch iterations.
    batch_size : int or None
        SGD only: None = full batch (the paper's iteration); otherwise mini-batches per pass.
    gradient : {"auto", "closed_form", "autograd"}
        SGD/L-BFGS gradient path; ``"auto"`` = closed form for one-hidden-layer tanh nets.
    lm_method : {"lm", "trf"}
        ``scipy.optimize.least_squares`` method of ``name="lm"``.
    dtype : {"float32", "float64"}
        SGD training precision; the weights are float64 either way (L-BFGS and LM always run
        in float64).
    """

    name: str = "sgd"
    lr: float = 0.5
    momentum: float = 0.9
    batch_size: int | None = None
    gradient: str = "auto"
    lm_method: str = "lm"
    dtype: str = "float32"

    def __post_init__(self) -> None:
        if self.name not in OPTIMIZERS:
            _bad("optimizer", f"expected one of {', '.join(OPTIMIZERS)}, got {self.name!r}")
        if not (isinstance(self.lr, int | float) and math.isfinite(self.lr)
                and 0 < self.lr <= MAX_LR):
            _bad("lr", f"must be in (0, {MAX_LR:g}] (normalised data; the paper's rule trains "
                       f"with 0.5), got {self.lr:g}" if isinstance(self.lr, int | float)
                 else f"must be a number in (0, {MAX_LR:g}], got {self.lr!r}")
        if not (isinstance(self.momentum, int | float) and 0.0 <= self.momentum < 1.0):
            _bad("momentum", f"must be in [0, 1), got {self.momentum}")
        if self.batch_size is not None and not (_count(self.batch_size)
                                                and self.batch_size >= 1):
            _bad("batch_size", f"must be ≥ 1 or None, got {self.batch_size}")
        if self.gradient not in ("auto", "closed_form", "autograd"):
            _bad("gradient", f"expected auto, closed_form or autograd, got {self.gradient!r}")
        if self.lm_method not in ("lm", "trf"):
            _bad("lm_method", f"expected lm or trf, got {self.lm_method!r}")
        if self.dtype not in ("float32", "float64"):
            _bad("dtype", f"expected 'float32' or 'float64', got {self.dtype!r}")
        if self.name != "sgd" and self.batch_size is not None:
            _bad("optimizer", f"{self.name} trains full batch (batch_size is an SGD option)")


@dataclass(frozen=True)
class StoppingConfig:
    """When training stops.

    Parameters
    ----------
    max_iterations : int or None
        Iteration limit: SGD passes over the patterns, L-BFGS iterations, LM function
        evaluations. None (default) = the optimizer's own (`DEFAULT_ITERATIONS`: SGD 10000,
        the paper's; L-BFGS 500; LM 150, where a 2-4-1 net has converged to the accuracy of
        the friction target).
    target_error : float
        Target total output error Σ|err|/N on the normalised output (paper 0.01); SGD and
        L-BFGS stop below it.
    """

    max_iterations: int | None = None
    target_error: float = 0.01

    def __post_init__(self) -> None:
        if self.max_iterations is not None and not (_count(self.max_iterations)
                                                    and self.max_iterations >= 1):
            _bad("max_iterations", f"must be ≥ 1, got {self.max_iterations}")
        if not (isinstance(self.target_error, int | float) and self.target_error >= 0
                and math.isfinite(self.target_error)):
            _bad("target_error", f"must be a finite number ≥ 0, got {self.target_error}")


@dataclass(frozen=True)
class ValidationConfig:
    """The held-out block and the restarts.

    Parameters
    ----------
    fraction : float
        The held-out last block in time that `train_network` scores and never trains on
        (`NetworkRegressor.fit` trains on all the rows it is given).
    restarts : int
        Independent trainings from seeds ``seed, seed + 1, …``. With more than one, each is
        trained on the rows minus their inner validation rows and the one with the lowest
        RMS friction error on those is kept; the held-out block never takes part.
    inner_fraction : float
        Share of the training rows held for the inner validation, in blocks spread across
        them (`frictionnet.selection.inner_split`).
    """

    fraction: float = 0.2
    restarts: int = 1
    inner_fraction: float = 0.2

    def __post_init__(self) -> None:
        if not (isinstance(self.fraction, int | float) and 0.0 < self.fraction < 1.0):
            _bad("validation_fraction", f"must be in (0, 1), got {self.fraction}")
        if not (_count(self.restarts) and self.restarts >= 1):
            _bad("restarts", f"must be ≥ 1, got {self.restarts}")
        if not (isinstance(self.inner_fraction, int | float) and 0.0 < self.inner_fraction < 1.0):
            _bad("inner_validation_fraction", f"must be in (0, 1), got {self.inner_fraction}")


@dataclass(frozen=True)
class LoggingConfig:
    """What a run shows and records.

    Parameters
    ----------
    progress_bar : bool or None
        Lightning's TQDM progress bar on stderr (SGD); None (default): only when stderr is a
        terminal.
    log_figures : bool
        Log the estimated-vs-computed friction figure to TensorBoard (SGD, `train_network`).
    validate_every_iterations : int
        SGD validation (TensorBoard, checkpoint) interval in iterations.
    """

    progress_bar: bool | None = None
    log_figures: bool = True
    validate_every_iterations: int = 1000

    def __post_init__(self) -> None:
        if not (_count(self.validate_every_iterations) and self.validate_every_iterations >= 1):
            _bad("validate_every_iterations", f"must be ≥ 1, got "
                                              f"{self.validate_every_iterations}")


@dataclass(frozen=True)
class ComputeConfig:
    """Where and how fast a run computes.

    Parameters
    ----------
    devices : int
        SGD only: CPU processes.
    strategy : str
        SGD only: Lightning strategy, ``"auto"`` or ``"ddp"`` (gloo on CPU).
    threads : int or None
        torch intra-op threads during training; None leaves torch's setting. 1 is the
        default: on 8000 patterns a second thread gained nothing on a 2-core machine.
    iterations_per_step : int
        SGD paper iterations inside one Lightning step (see `frictionnet.network._lightning`).
    """

    devices: int = 1
    strategy: str = "auto"
    threads: int | None = 1
    iterations_per_step: int = 100

    def __post_init__(self) -> None:
        if not (_count(self.devices) and self.devices >= 1):
            _bad("devices", f"must be ≥ 1, got {self.devices}")
        if "spawn" in str(self.strategy):
            # spawned workers do not hand the stopping rule's state back to this process
            _bad("strategy", f"{self.strategy!r} is not supported; use 'ddp' "
                             "(one process per device, gloo on CPU)")
        if self.threads is not None and not (_count(self.threads) and self.threads >= 1):
            _bad("threads", f"must be ≥ 1 or None, got {self.threads}")
        if not (_count(self.iterations_per_step) and self.iterations_per_step >= 1):
            _bad("iterations_per_step", f"must be ≥ 1, got {self.iterations_per_step}")


@dataclass(frozen=True)
class TrainConfig:
    """How a friction network is trained (the paper's rule by default).

    Parameters
    ----------
    optimizer : OptimizerConfig
        Optimizer and numerics (default the paper's SGD + momentum, full batch).
    stopping : StoppingConfig
        Iteration limit and target error (default the optimizer's limit, 1 %).
    validation : ValidationConfig
        Held-out fraction, restarts and their inner block (default 20 %, 1, 20 %).
    logging : LoggingConfig
        Progress bar, TensorBoard figure, validation interval.
    compute : ComputeConfig
        Devices, Lightning strategy, torch threads, iterations per Lightning step.
    seed : int
        Seed of the weight initialisation (and mini-batch shuffling); restart k uses seed + k.
    output_margin : float
        Output-scale head-room over the training friction half-range (`Normaliser.fit`).

    Examples
    --------
    >>> TrainConfig(optimizer=OptimizerConfig(name="lm"),
    ...             validation=ValidationConfig(restarts=3)).iterations
    150
    """

    optimizer: OptimizerConfig = field(default_factory=OptimizerConfig)
    stopping: StoppingConfig = field(default_factory=StoppingConfig)
    validation: ValidationConfig = field(default_factory=ValidationConfig)
    logging: LoggingConfig = field(default_factory=LoggingConfig)
    compute: ComputeConfig = field(default_factory=ComputeConfig)
    seed: int = 0
    output_margin: float = 1.25

    def __post_init__(self) -> None:
        for name, cls in (("optimizer", OptimizerConfig), ("stopping", StoppingConfig),
                          ("validation", ValidationConfig), ("logging", LoggingConfig),
                          ("compute", ComputeConfig)):
            value = getattr(self, name)
            if not isinstance(value, cls):
                _bad(name, f"expected a {cls.__name__}, got {type(value).__name__}")
        if not (_count(self.seed) and self.seed >= 0):
            _bad("seed", f"must be an integer ≥ 0, got {self.seed}")
        if not (isinstance(self.output_margin, int | float) and self.output_margin >= 1.0):
            _bad("output_margin", f"must be ≥ 1, got {self.output_margin}")
        if self.optimizer.name != "sgd" and int(self.compute.devices) > 1:
            _bad("optimizer", f"{self.optimizer.name} trains in one process (devices is an "
                              "SGD option)")

    @property
    def iterations(self) -> int:
        """The effective iteration limit (``stopping.max_iterations`` or the optimizer's)."""
        if self.stopping.max_iterations is not None:
            return int(self.stopping.max_iterations)
        return DEFAULT_ITERATIONS[self.optimizer.name]

    def replace(self, **groups: Any) -> TrainConfig:
        """A copy with some fields changed; a group may be given as a dict of its fields,
        e.g. ``cfg.replace(stopping={"max_iterations": 50}, seed=3)``.
        """
        changes = {}
        for name, value in groups.items():
            current = getattr(self, name)
            changes[name] = (dataclasses.replace(current, **value)
                             if isinstance(value, dict) and dataclasses.is_dataclass(current)
                             else value)
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description, one object per group (``max_iterations`` resolved)."""
        d = dataclasses.asdict(self)
        d["stopping"]["max_iterations"] = self.iterations
        return d
