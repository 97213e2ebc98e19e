"""Bench stage ``training``: the project's Lightning path vs a plain PyTorch loop, same process."""

from __future__ import annotations

import tempfile
import time

import numpy as np
import pandas as pd

__all__ = ["bench_training", "plain_torch_seconds", "synthetic_patterns"]


def synthetic_patterns(n: int, seed: int = 0) -> pd.DataFrame:
    """Smooth friction-like patterns (t [s], force [N], velocity [m/s], friction [N]): Stribeck
    + viscous friction of a sinusoidal motion at 1 kHz, with measurement noise.

    Parameters
    ----------
    n : int
        Number of samples (rows).
    seed : int
        Seed of the measurement noise.
    """
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-3
    v = 0.5 * np.sin(2 * np.pi * 0.5 * t) + 0.1 * np.sin(2 * np.pi * 1.7 * t)
    fr = (250 + 100 * np.exp(-(v / 0.01) ** 2)) * np.tanh(v / 1e-3) + 1000 * v
    force = fr + 2000 * np.sin(2 * np.pi * 0.8 * t) + rng.normal(0, 20, n)
    return pd.DataFrame({"t": t, "force": force, "velocity": v,
                         "friction": fr + rng.normal(0, 5, n)})


def _plain_torch(patterns: pd.DataFrame, *, iterations: int, lr: float, momentum: float,
                 target_error: float, seed: int, dtype: str, threads: int | None) -> float:
    """A straightforward plain-PyTorch full-batch loop: nn.Linear layers, autograd, SGD."""
    import torch

    from ..network import FrictionDataModule

    dm = FrictionDataModule(patterns, dtype=dtype)      # same split and normalisation
    xa, y = dm.normalise(dm.train_frame)
    x = xa[:2].T.contiguous()                           # N×2, the usual layout
    y = y[:, None]
    old = torch.get_num_threads()
    if threads is not None:
        torch.set_num_threads(threads)
    try:
        torch.manual_seed(seed)
        tdt = x.dtype
        model = torch.nn.Sequential(torch.nn.Linear(2, 4), torch.nn.Tanh(),
                                    torch.nn.Linear(4, 1), torch.nn.Tanh()).to(tdt)
        opt = torch.optim.SGD(model.parameters(), lr=lr, momentum=momentum)
        t0 = time.perf_counter()
        for _ in range(iterations):
            opt.zero_grad()
            out = model(x)
            loss = torch.nn.functional.mse_loss(out, y)
            loss.backward()
            opt.step()
            with torch.no_grad():
                if float((out - y).abs().mean()) < target_error:
                    break
        return time.perf_counter() - t0
    finally:
        torch.set_num_threads(old)


def plain_torch_seconds(*, iterations: int, n_patterns: int = 8000, threads: int | None = 1,
                        dtype: str = "float32") -> float:
    """Wall time [s] of ``iterations`` plain-PyTorch iterations on ``n_patterns`` training
    patterns (the loop `bench_training` compares with; the host calibration uses it too).
    """
    patterns = synthetic_patterns(int(round(n_patterns / 0.8)))
    return _plain_torch(patterns, iterations=iterations, lr=0.5, momentum=0.9,
                        target_error=0.0, seed=0, dtype=dtype, threads=threads)


def bench_training(n_patterns: int = 8000, iterations: int = 10000, *,
                   threads: int | None = 1, dtype: str = "float32") -> dict[str, float]:
    """Time ``iterations`` full-batch iterations on ``n_patterns`` patterns, two ways.

    ``train_paper_rule_s`` is the wall time of `train_network` (Lightning Trainer, TensorBoard
    logger with the validation figure, checkpoints, weights file and PNG plots, the paper's
    stopping rule with an unreachable target so exactly ``iterations`` iterations run; only
    the progress bar is off). ``train_plain_torch_s``
    is a plain PyTorch loop on the same training block, same normalisation, same dtype and
    thread count: ``nn.Linear`` layers, autograd, SGD with momentum, the stopping check every
    iteration. Both use a validation split of 20 %, so they train on the same 80 % block.

    Returns
    -------
    dict
        ``train_paper_rule_s``, ``train_plain_torch_s``, ``train_ratio`` (first / second).
    """
    import logging

    from ..network import (
        ComputeConfig,
        LoggingConfig,
        OptimizerConfig,
        StoppingConfig,
        TrainConfig,
        train_network,
    )

    n_total = int(round(n_patterns / 0.8))              # n_patterns in the training block
    patterns = synthetic_patterns(n_total)
    plain = _plain_torch(patterns, iterations=iterations, lr=0.5, momentum=0.9,
                         target_error=0.0, seed=0, dtype=dtype, threads=threads)
    log = logging.getLogger("lightning.pytorch")
    level = log.level
    log.setLevel(logging.WARNING)
    try:
        with tempfile.TemporaryDirectory(prefix="frictionnet-bench-") as tmp:
            t0 = time.perf_counter()
            config = TrainConfig(
                optimizer=OptimizerConfig(lr=0.5, momentum=0.9, dtype=dtype),
                stopping=StoppingConfig(max_iterations=iterations, target_error=0.0),
                compute=ComputeConfig(threads=threads),
                logging=LoggingConfig(progress_bar=False))
            res = train_network(patterns, config, out_dir=tmp)
            lightning_s = time.perf_counter() - t0
    finally:
        log.setLevel(level)
    assert res.iterations == iterations, res.iterations
    return {"train_paper_rule_s": lightning_s, "train_plain_torch_s": plain,
            "train_ratio": lightning_s / plain}
