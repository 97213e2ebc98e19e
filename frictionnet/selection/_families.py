"""The registry of friction-model families `compare_models` knows (``frictionnet compare
--list``): parametric least-squares baselines and networks, each with the inputs it reads and
what it cannot represent.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..estimators import NetSpec

__all__ = ["ModelFamily", "MODEL_FAMILIES", "DEFAULT_MODELS"]

_NO_STICK = ("cannot represent stick (at rest the friction balances the applied force, "
             "which it does not read)")


@dataclass(frozen=True)
class ModelFamily:
    """One entry of the `MODEL_FAMILIES` registry.

    Parameters
    ----------
    name : str
        Registry name (what ``--models`` takes).
    kind : {"baseline", "network"}
        A parametric least-squares baseline or a learned network.
    description : str
        One line, saying what the model is and what it cannot represent.
    inputs : tuple of str
        Model inputs (``force`` [N], ``velocity`` [m/s], ``position`` [m]).
    baseline : str, optional
        Family name in `frictionnet.estimators.BASELINE_FAMILIES` (baselines).
    spec : NetSpec, optional
        Network architecture (networks).
    optimizer : {"sgd", "lbfgs", "lm"}, optional
        Training optimizer (networks; `frictionnet.network.OptimizerConfig`).
    restarts : int
        Networks: seeds tried, the best one on the inner validation block is kept.
    max_iterations : int
        Networks: iteration limit (SGD passes, L-BFGS iterations, LM Jacobian evaluations).
    target_error : float
        Networks: target total output error of the stopping rule (SGD, L-BFGS).
    default : bool
        Fitted when ``models`` is not given.
    """

    name: str
    kind: str
    description: str
    inputs: tuple[str, ...]
    baseline: str | None = None
    spec: NetSpec | None = None
    optimizer: str | None = None
    restarts: int = 1
    max_iterations: int = 10000
    target_error: float = 0.01
    default: bool = True

    @property
    def represents_stick(self) -> bool:
        """True if the model reads the applied force (at rest friction balances it)."""
        return "force" in self.inputs

    def make(self, *, seed: int = 0) -> Any:
        """A new, unfitted estimator of this family (scikit-learn style, ``fit(X, y)``): the
        baseline's class with its defaults, or a `frictionnet.network.NetworkRegressor` of
        ``spec`` trained by ``optimizer`` to the family's stopping rule from ``seed`` (one
        restart: the protocol runs the restarts). Networks import torch.
        """
        if self.kind == "baseline":
            from ..estimators import BASELINE_FAMILIES

            return BASELINE_FAMILIES[self.baseline]()      # type: ignore[index]
        from ..network import (
            LoggingConfig,
            NetworkRegressor,
            OptimizerConfig,
            StoppingConfig,
            TrainConfig,
        )

        config = TrainConfig(optimizer=OptimizerConfig(name=self.optimizer),  # type: ignore
                             stopping=StoppingConfig(max_iterations=self.max_iterations,
                                                     target_error=self.target_error),
                             logging=LoggingConfig(progress_bar=False, log_figures=False),
                             seed=int(seed))
        return NetworkRegressor(self.spec, config)


def _baseline_family(name: str) -> ModelFamily:
    from ..estimators import BASELINE_FAMILIES

    cls = BASELINE_FAMILIES[name]
    return ModelFamily(name=name, kind="baseline", description=cls.description,
                       inputs=tuple(cls.inputs), baseline=name)


def _registry() -> dict[str, ModelFamily]:
    fams = [_baseline_family(n) for n in ("coulomb-viscous", "asymmetric", "stribeck",
                                          "lugre-static")]
    fams += [
        ModelFamily(
            name="paper-net", kind="network", inputs=("force", "velocity"),
            spec=NetSpec(inputs=("force", "velocity"), hidden=(4,)), optimizer="sgd",
            restarts=1, max_iterations=10000, target_error=0.01,
            description="the paper's 2-4-1 tanh network on (force, velocity), SGD + momentum "
                        "to the paper's stopping rule (1 % error or 10000 iterations); reads "
                        "the force, so it can represent stick, but held-out forces outside the "
                        "training range are extrapolation"),
        ModelFamily(
            name="paper-net-lm", kind="network", inputs=("force", "velocity"),
            spec=NetSpec(inputs=("force", "velocity"), hidden=(4,)), optimizer="lm",
            restarts=3, max_iterations=200, target_error=0.0,
            description="the paper's 2-4-1 (force, velocity) network trained by "
                        "Levenberg–Marquardt, best of 3 seeds; can represent stick, "
                        "extrapolates on forces outside the training range"),
        ModelFamily(
            name="velocity-net", kind="network", inputs=("velocity",),
            spec=NetSpec(inputs=("velocity",), hidden=(6,)), optimizer="lm",
            restarts=4, max_iterations=200, target_error=0.0,
            description="1-6-1 tanh network on velocity, Levenberg–Marquardt, best of 4 "
                        "seeds (a learned friction–velocity curve); velocity-only: "
                        + _NO_STICK),
        ModelFamily(
            name="velocity-position-net", kind="network", inputs=("velocity", "position"),
            spec=NetSpec(inputs=("velocity", "position"), hidden=(8,)), optimizer="lm",
            restarts=3, max_iterations=200, target_error=0.0,
            description="2-8-1 tanh network on (velocity, position), Levenberg–Marquardt, "
                        "best of 3 seeds (friction that changes along the stroke); "
                        "without the force it " + _NO_STICK),
        ModelFamily(
            name="velocity-net-lbfgs", kind="network", inputs=("velocity",),
            spec=NetSpec(inputs=("velocity",), hidden=(6,)), optimizer="lbfgs",
            restarts=4, max_iterations=1000, target_error=0.0, default=False,
            description="1-6-1 tanh network on velocity trained by L-BFGS, best of 4 seeds; "
                        "velocity-only: " + _NO_STICK),
        ModelFamily(
            name="paper-net-8-lm", kind="network", inputs=("force", "velocity"),
            spec=NetSpec(inputs=("force", "velocity"), hidden=(8,)), optimizer="lm",
            restarts=4, max_iterations=200, target_error=0.0, default=False,
            description="2-8-1 tanh network on (force, velocity), Levenberg–Marquardt, best of "
                        "4 seeds; can represent stick, extrapolates on forces outside the "
                        "training range"),
    ]
    return {f.name: f for f in fams}


#: Registry name -> `ModelFamily` (what ``frictionnet compare --list`` prints).
MODEL_FAMILIES: dict[str, ModelFamily] = _registry()
#: The families `compare_models` fits when ``models`` is not given.
DEFAULT_MODELS: tuple[str, ...] = tuple(n for n, f in MODEL_FAMILIES.items() if f.default)
