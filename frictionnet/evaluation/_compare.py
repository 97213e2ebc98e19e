"""`compare_models`: fit every friction-model family on the same patterns and score each one
where a user can trust the score — on a held-out time block it never saw (docs/SPEC.md §7).

Protocol
--------
1. The patterns (in file order) are split in time: the **held-out block** is the last
   ``holdout_fraction`` (20 %) of the rows; the rest is the **training part**
   (`frictionnet.data.holdout_split`).
2. Everything that is *chosen* — the restarts (seeds) of a network, the model itself — is
   chosen on an **inner validation block** carved from the training part: its last
   ``inner_fraction`` (20 %), or, with ``folds=K``, each of K contiguous blocks in turn
   (`frictionnet.data.blocked_folds`, score = mean over the folds). Neither the held-out
   block nor a ``validate`` data set ever takes part in a choice, so their scores are
   unbiased estimates of how the chosen model does on new data of the same kind.
3. Final models: a parametric baseline (no choice to make) is refitted on the whole
   training part; a network keeps the restart chosen on the inner block, trained on the
   training part minus that block (the block decided its seed, so it cannot also train it).
4. Each final model is scored on the held-out block and, if given, on ``validate``:
   RMS friction error ``rms_friction_N`` [N], ``relative_error`` = ‖F − F̂‖/‖F‖ on the
   friction target F (FAc), ``extrapolation_fraction`` (share of the samples with any model
   input outside the range the model was fitted on), ``rms_true_friction_N`` [N] where the
   patterns carry the simulator's ``true_friction``, and — only for models that do not read
   the applied force τ — ``force_relative_error`` = ‖τ − (M·ÿ + F̂)‖/‖τ‖ (with τ as an input,
   such an error would measure nothing).
5. The **selected** model is the one with the lowest RMS friction error on the inner
   validation block (ties: registry order).

Warnings (returned, and logged): the data warnings of the training part (one-direction data,
too few distinct speed levels, stick-only data — `frictionnet.data.data_warnings`), every
model whose held-out or validation extrapolation fraction exceeds 5 % ("the model
extrapolates on N % of …"), and every baseline parameter whose standard deviation exceeds
its value.

`MODEL_FAMILIES` is the registry of the models `compare` knows (``frictionnet compare
--list``); `DEFAULT_MODELS` those it fits by default.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import math
import os
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .._io import atomic_path, write_json
from .._version import __version__
from ..errors import InputError, ParameterError
from ..estimators import NetSpec

__all__ = ["MODEL_FAMILIES", "DEFAULT_MODELS", "ModelFamily", "ModelResult",
           "ComparisonResult", "compare_models"]

_log = logging.getLogger(__name__)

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
        Training optimizer (networks; `frictionnet.network.TrainConfig`).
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


@dataclass(frozen=True)
class ModelResult:
    """One model's fit and scores in a comparison.

    Attributes
    ----------
    name, kind, inputs, description
        From its `ModelFamily` (``kind`` is the JSON ``family``: baseline or network).
    selection_rms_N : float
        RMS friction error [N] on the inner validation block (mean over folds), the
        selection score.
    holdout : dict
        Scores on the held-out block (module docstring, point 4).
    validation : dict or None
        The same on the ``validate`` patterns.
    estimator : object
        The final fitted model (a `NetworkEstimator` or a parametric baseline).
    n_fit_rows : int
        Rows the final model was fitted on.
    fit_seconds : float
        Wall time of all its fits (restarts, folds and final) [s].
    details : dict
        Parameters (baselines) or spec, optimizer and chosen seed (networks).
    warnings : tuple of str
        This model's warnings (extrapolation, unidentifiable parameters).
    """

    name: str
    kind: str
    inputs: tuple[str, ...]
    description: str
    selection_rms_N: float
    holdout: dict[str, float]
    validation: dict[str, float] | None
    estimator: Any
    n_fit_rows: int
    fit_seconds: float
    details: dict[str, Any] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    fit_range: dict[str, tuple[float, float]] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The model's entry of the JSON contract (plus a few descriptive keys)."""
        d: dict[str, Any] = {
            "name": self.name, "family": self.kind, "inputs": list(self.inputs),
            "description": self.description,
            "represents_stick": "force" in self.inputs,
            "selection": {"rms_friction_N": _finite(self.selection_rms_N)},
            "holdout": {k: _finite(v) for k, v in self.holdout.items()},
        }
        if self.validation is not None:
            d["validation"] = {k: _finite(v) for k, v in self.validation.items()}
        d.update({"n_fit_rows": self.n_fit_rows, "fit_seconds": round(self.fit_seconds, 3),
                  "details": _finite(self.details), "warnings": list(self.warnings)})
        return d


def _finite(v: Any) -> Any:
    """``v`` with every non-finite float (NaN, ±inf) replaced by None, recursively (JSON)."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _finite(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_finite(x) for x in v]
    return v


# ---------------------------------------------------------------------------- scoring
def _rms(err: np.ndarray) -> float:
    return float(np.sqrt(np.mean(err ** 2))) if err.size else math.nan


def _scores(pred: np.ndarray, frame: pd.DataFrame, fit_range: Mapping[str, tuple[float, float]],
            inputs: Sequence[str], mass_kg: float | None) -> dict[str, float]:
    """Scores of a prediction on ``frame`` (module docstring, point 4)."""
    f = frame["friction"].to_numpy(float)
    err = f - pred
    norm = float(np.linalg.norm(f))
    x = np.column_stack([frame[k].to_numpy(float) for k in inputs])
    lo = np.array([fit_range[k][0] for k in inputs])
    hi = np.array([fit_range[k][1] for k in inputs])
    outside = np.any((x < lo) | (x > hi), axis=1)
    out = {"rms_friction_N": _rms(err),
           "relative_error": float(np.linalg.norm(err) / norm) if norm > 0 else math.nan,
           "extrapolation_fraction": float(np.mean(outside)) if len(x) else 0.0}
    if "true_friction" in frame.columns:
        out["rms_true_friction_N"] = _rms(frame["true_friction"].to_numpy(float) - pred)
    if "force" not in inputs and mass_kg is not None and {"force", "acceleration"} <= set(
            frame.columns):
        tau = frame["force"].to_numpy(float)
        tau_hat = mass_kg * frame["acceleration"].to_numpy(float) + pred
        nt = float(np.linalg.norm(tau))
        out["force_relative_error"] = float(np.linalg.norm(tau - tau_hat) / nt) if nt > 0 \
            else math.nan
    return out


def _input_range(frame: pd.DataFrame, inputs: Sequence[str]) -> dict[str, tuple[float, float]]:
    return {k: (float(frame[k].min()), float(frame[k].max())) for k in inputs}


# ---------------------------------------------------------------------------- fitting
@contextlib.contextmanager
def _quiet(*names: str) -> Iterator[None]:
    """Silence the per-fit warnings of the fitting packages (compare collects its own)."""
    loggers = [logging.getLogger(n) for n in names]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.ERROR)
    try:
        yield
    finally:
        for lg, level in zip(loggers, levels, strict=True):
            lg.setLevel(level)


def _as_patterns(frame: pd.DataFrame, metadata: Mapping[str, Any]) -> Any:
    from ..data import Patterns

    return Patterns(frame=frame.reset_index(drop=True), metadata=dict(metadata))


def _fit_baseline(fam: ModelFamily, frame: pd.DataFrame, metadata: Mapping[str, Any]) -> Any:
    from ..estimators import BASELINE_FAMILIES

    model = BASELINE_FAMILIES[fam.baseline]()      # type: ignore[index]
    with _quiet("frictionnet.estimators"):
        return model.fit(_as_patterns(frame, metadata))


def _train_network(fam: ModelFamily, fit: pd.DataFrame, val: pd.DataFrame, *, seed: int,
                   metadata: Mapping[str, Any], work: Path) -> Any:
    """Train one network (one seed) on ``fit``; ``val`` is only the block the training run
    monitors (SGD checkpoints); returns the NumPy estimator.
    """
    from ..network import TrainConfig, train_network

    frame = pd.concat([fit, val], ignore_index=True)
    cfg = TrainConfig(spec=fam.spec, optimizer=fam.optimizer, seed=int(seed),  # type: ignore
                      max_iterations=fam.max_iterations, target_error=fam.target_error,
                      validation_fraction=len(val) / len(frame), restarts=1,
                      progress_bar=False, write_outputs=False, log_figures=False)
    run = Path(tempfile.mkdtemp(prefix=f"{fam.name}-s{seed}-", dir=work))
    with _quiet("frictionnet.network", "lightning", "lightning.pytorch",
                "lightning.fabric"):
        res = train_network(frame, cfg, out_dir=run, patterns_metadata=dict(metadata))
    return res.estimator


def _predict(estimator: Any, frame: pd.DataFrame) -> np.ndarray:
    return np.asarray(estimator.estimate_array(frame), dtype=float)


@dataclass
class _Candidate:
    estimator: Any
    seed: int | None
    score: float


def _best_network(fam: ModelFamily, fit: pd.DataFrame, val: pd.DataFrame, *, seed: int,
                  metadata: Mapping[str, Any], work: Path) -> tuple[_Candidate, list[float]]:
    """Every restart of a network family on (fit, val); the best one on ``val``."""
    cands = []
    for k in range(fam.restarts):
        est = _train_network(fam, fit, val, seed=seed + k, metadata=metadata, work=work)
        score = _rms(val["friction"].to_numpy(float) - _predict(est, val))
        if not math.isfinite(score):
            score = math.inf
        cands.append(_Candidate(est, seed + k, score))
    best = min(cands, key=lambda c: c.score)
    return best, [c.score for c in cands]


def _inner_splits(train: pd.DataFrame, inner_fraction: float, folds: int | None
                  ) -> list[tuple[pd.DataFrame, pd.DataFrame]]:
    from ..data import blocked_folds, holdout_split

    if folds is None:
        fit, val = holdout_split(train, fraction=inner_fraction)
        return [(fit.reset_index(drop=True), val.reset_index(drop=True))]
    return [(train.iloc[tr].reset_index(drop=True), train.iloc[va].reset_index(drop=True))
            for tr, va in blocked_folds(len(train), folds)]


def _fit_family(fam: ModelFamily, train: pd.DataFrame, splits: list[tuple[pd.DataFrame,
                pd.DataFrame]], *, inner_fraction: float, folds: int | None, seed: int,
                metadata: Mapping[str, Any], work: Path
                ) -> tuple[Any, float, pd.DataFrame, dict[str, Any]]:
    """(final estimator, selection score [N], rows it was fitted on, details)."""
    if fam.kind == "baseline":
        fold_scores = []
        for fit, val in splits:
            model = _fit_baseline(fam, fit, metadata)
            fold_scores.append(_rms(val["friction"].to_numpy(float) - _predict(model, val)))
        final = _fit_baseline(fam, train, metadata)
        details = {k: v for k, v in final.to_dict().items()
                   if k not in ("format", "format_version", "description", "software_version",
                                "inputs", "model", "warnings")}
        if folds is not None:
            details["fold_rms_friction_N"] = fold_scores
        return final, float(np.mean(fold_scores)), train, details
    fold_scores = []
    chosen: _Candidate | None = None
    seeds_scores: list[float] = []
    for fit, val in splits:
        best, scores = _best_network(fam, fit, val, seed=seed, metadata=metadata, work=work)
        fold_scores.append(best.score)
        if folds is None:
            chosen, seeds_scores = best, scores
    inner_fit, inner_val = (splits[0] if folds is None
                            else _inner_splits(train, inner_fraction, None)[0])
    if chosen is None:  # K-fold scored the family; the final model uses the inner block
        chosen, seeds_scores = _best_network(fam, inner_fit, inner_val, seed=seed,
                                             metadata=metadata, work=work)
    details: dict[str, Any] = {
        "spec": fam.spec.to_dict() if fam.spec is not None else None,
        "optimizer": fam.optimizer, "max_iterations": fam.max_iterations,
        "seeds": [seed + k for k in range(fam.restarts)],
        "seed_inner_rms_friction_N": seeds_scores, "selected_seed": chosen.seed,
    }
    if folds is not None:
        details["fold_rms_friction_N"] = fold_scores
    return chosen.estimator, float(np.mean(fold_scores)), inner_fit, details


# ---------------------------------------------------------------------------- results
@dataclass(frozen=True)
class ComparisonResult:
    """What `compare_models` found.

    Attributes
    ----------
    selected : str
        Name of the model with the lowest inner-validation RMS friction error.
    models : tuple of ModelResult
        Every fitted model, in registry order.
    warnings : tuple of str
        Data, extrapolation and identifiability warnings.
    settings : dict
        Split sizes and options.
    holdout_frame : DataFrame
        The held-out block (for the plot).
    train_frame : DataFrame
        The training part (for the plot).
    """

    selected: str
    models: tuple[ModelResult, ...]
    warnings: tuple[str, ...]
    settings: dict[str, Any]
    holdout_frame: pd.DataFrame
    train_frame: pd.DataFrame

    def model(self, name: str) -> ModelResult:
        """The result of the model called ``name``."""
        for m in self.models:
            if m.name == name:
                return m
        raise KeyError(name)

    @property
    def selected_model(self) -> ModelResult:
        """The selected model's result."""
        return self.model(self.selected)

    def to_dict(self) -> dict[str, Any]:
        """The JSON contract: ``{"selected", "warnings", "models": [...], "settings"}``."""
        return {"selected": self.selected, "warnings": list(self.warnings),
                "models": [m.to_dict() for m in self.models],
                "settings": _finite(self.settings), "software_version": __version__}

    def write_json(self, path: str | os.PathLike[str]) -> Path:
        """Write `to_dict` as JSON, atomically."""
        write_json(path, self.to_dict())
        return Path(path)

    def leaderboard(self) -> str:
        """A plain-text table, best held-out RMS friction error first; ``*`` = selected."""
        return _table(self, markdown=False)

    def markdown_table(self) -> str:
        """The leaderboard as a Markdown table."""
        return _table(self, markdown=True)

    def save_selected(self, folder: str | os.PathLike[str]) -> Path:
        """Write the selected model where ``evaluate --weights`` and ``simulate --weights``
        read it: ``FOLDER/weights.npz`` for a network, ``FOLDER/estimator.json`` (a
        parametric estimator file, with its ``family``) for a baseline.

        Returns
        -------
        Path
            The written file.
        """
        return _save_model(self.selected_model, Path(folder), self.settings)

    def plot(self, path: str | os.PathLike[str]) -> Path:
        """Figure: every model's friction vs velocity over the data (top) and its error over
        time on the held-out block (bottom); PNG, written atomically.
        """
        from ._compare_plot import plot_comparison_models

        return plot_comparison_models(self, Path(path))

    def write_report(self, path: str | os.PathLike[str], *, plot: str | os.PathLike[str] |
                     None = None) -> Path:
        """A Markdown report: data and protocol, leaderboard, selection, warnings, models."""
        text = _report(self, plot=Path(plot) if plot else None, report=Path(path))
        with atomic_path(path) as tmp:
            tmp.write_text(text)
        return Path(path)


def _save_model(m: ModelResult, folder: Path, settings: Mapping[str, Any]) -> Path:
    from .._io import check_output_dir

    check_output_dir(folder, option="--save-selected")
    note = {"selected_by": "frictionnet compare: lowest RMS friction error on the inner "
                           "validation block", "compare_name": m.name,
            "compare_holdout": {k: _finite(v) for k, v in m.holdout.items()},
            "compare_settings": dict(settings)}
    if m.kind == "network":
        from ..estimators import NetworkEstimator

        est = m.estimator
        meta = {**est.metadata, **note,
                "validation": "inner validation block of compare (last "
                              f"{settings['inner_fraction']:.0%} of the training part)"}
        meta["holdout"] = note["compare_holdout"]
        out = NetworkEstimator.from_flat(est.spec, est.flat_weights, metadata=meta)
        return out.save(folder / "weights.npz")
    return m.estimator.save(folder / "estimator.json")


def _fmt(v: Any, scale: float = 1.0, digits: int = 4) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    return f"{v * scale:.{digits}g}"


def _table(res: ComparisonResult, *, markdown: bool) -> str:
    has_true = any("rms_true_friction_N" in m.holdout for m in res.models)
    has_val = any(m.validation is not None for m in res.models)
    head = ["model", "family", "inputs", "inner RMS [N]", "held-out RMS [N]", "rel. err [%]",
            "extrap. [%]"]
    if has_true:
        head.append("vs true RMS [N]")
    if has_val:
        head += ["validate RMS [N]", "validate rel. [%]", "validate extrap. [%]"]
    rows = []
    order = sorted(res.models, key=lambda m: (not math.isfinite(m.holdout["rms_friction_N"]),
                                              m.holdout["rms_friction_N"]))
    for m in order:
        h = m.holdout
        row = [("* " if m.name == res.selected else "  ") + m.name if not markdown else
               (f"**{m.name}** (selected)" if m.name == res.selected else m.name),
               m.kind, ",".join(m.inputs), _fmt(m.selection_rms_N),
               _fmt(h["rms_friction_N"]), _fmt(h["relative_error"], 100),
               _fmt(h["extrapolation_fraction"], 100, 3)]
        if has_true:
            row.append(_fmt(h.get("rms_true_friction_N")))
        if has_val:
            v = m.validation or {}
            row += [_fmt(v.get("rms_friction_N")), _fmt(v.get("relative_error"), 100),
                    _fmt(v.get("extrapolation_fraction"), 100, 3)]
        rows.append(row)
    if markdown:
        lines = ["| " + " | ".join(head) + " |",
                 "|" + "|".join(["---"] * 3 + ["---:"] * (len(head) - 3)) + "|"]
        lines += ["| " + " | ".join(r) + " |" for r in rows]
        return "\n".join(lines)
    widths = [max(len(head[i]), *(len(r[i]) for r in rows)) for i in range(len(head))]

    def line(cells: list[str]) -> str:
        return "  ".join(c.ljust(w) if i < 3 else c.rjust(w)
                         for i, (c, w) in enumerate(zip(cells, widths, strict=True)))

    lines = [line(head), "  ".join("-" * w for w in widths)] + [line(r) for r in rows]
    return "\n".join(lines)


def _report(res: ComparisonResult, *, plot: Path | None, report: Path) -> str:
    s = res.settings
    sel = res.selected_model
    inner = (f"blocked {s['folds']}-fold over the training part" if s.get("folds") else
             f"the last {s['inner_fraction']:.0%} of the training part")
    lines = [
        "# Friction model comparison", "",
        f"Patterns: `{s.get('patterns', '<memory>')}` — {s['n_rows']} rows; training part "
        f"{s['n_train']} rows, held-out block {s['n_holdout']} rows (the last "
        f"{s['holdout_fraction']:.0%} in time)"
        + (f"; validation patterns `{s['validate']}` ({s['n_validate']} rows)."
           if s.get("validate") else "."), "",
        "## Protocol", "",
        f"Restarts (seeds) and the choice of model use an inner validation block: {inner}. "
        "The held-out block"
        + (" and the validation patterns take" if s.get("validate") else " takes")
        + " no part in any choice, so the scores there are unbiased. Baselines are refitted "
          "on the whole training part; a network keeps the restart chosen on the inner "
          "block. `relative_error` is ‖F − F̂‖/‖F‖ on the friction target F = e1 − M·ÿ; "
          "`extrap.` is the share of samples with an input outside the range the model was "
          "fitted on.", "",
        "## Leaderboard", "",
        res.markdown_table(), "",
        f"Selected: **{sel.name}** — lowest inner-validation RMS friction error "
        f"({_fmt(sel.selection_rms_N)} N); held-out RMS {_fmt(sel.holdout['rms_friction_N'])} N.",
        "",
    ]
    tau = [m for m in res.models if "force_relative_error" in m.holdout]
    if tau:
        lines += ["Models that do not read the force τ, as an inverse model "
                  "τ̂ = M·ÿ + F̂ on the held-out block (‖τ − τ̂‖/‖τ‖): "
                  + ", ".join(f"{m.name} {100 * m.holdout['force_relative_error']:.3f} %"
                              for m in tau) + ".", ""]
    lines += ["## Warnings", ""]
    lines += [f"- {w}" for w in res.warnings] or ["- none"]
    lines += ["", "## Models", ""]
    for m in res.models:
        lines.append(f"- **{m.name}** ({m.kind}; inputs {', '.join(m.inputs)}; fitted on "
                     f"{m.n_fit_rows} rows in {m.fit_seconds:.2f} s): {m.description}")
    if plot is not None:
        try:
            rel = os.path.relpath(plot, report.parent)
        except ValueError:
            rel = str(plot)
        lines += ["", "## Figure", "", f"![friction vs velocity and held-out error]({rel})"]
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------- entry point
def _read(patterns: Any, what: str) -> tuple[pd.DataFrame, dict[str, Any], str]:
    from ..data import Patterns, read_patterns

    if isinstance(patterns, Patterns):
        return patterns.frame.reset_index(drop=True), dict(patterns.metadata), "<memory>"
    if isinstance(patterns, pd.DataFrame):
        return patterns.reset_index(drop=True), {}, "<DataFrame>"
    read = read_patterns(patterns, required=("velocity", "friction"))
    return read.frame.reset_index(drop=True), dict(read.metadata), str(patterns)


def _resolve_models(models: Sequence[str] | None, columns: set[str], source: str
                    ) -> tuple[list[ModelFamily], list[str]]:
    warns: list[str] = []
    if models is None:
        fams = []
        for name in DEFAULT_MODELS:
            fam = MODEL_FAMILIES[name]
            missing = [k for k in fam.inputs if k not in columns]
            if missing:
                warns.append(f"model {name} left out: the patterns have no "
                             f"{', '.join(missing)} column")
                continue
            fams.append(fam)
        return fams, warns
    names = list(models)
    if not names:
        raise ParameterError("models", "needs at least one model name")
    unknown = [n for n in names if n not in MODEL_FAMILIES]
    if unknown:
        raise InputError(f"--models: unknown model {unknown[0]!r} (known: "
                         f"{', '.join(MODEL_FAMILIES)})")
    seen = []
    for n in names:
        if n not in seen:
            seen.append(n)
    fams = [MODEL_FAMILIES[n] for n in seen]
    for fam in fams:
        missing = [k for k in fam.inputs if k not in columns]
        if missing:
            raise InputError(f"{source}: missing column {missing[0]!r} (needed by model "
                             f"{fam.name}, inputs {', '.join(fam.inputs)})")
    return fams, warns


def compare_models(patterns: Any, *, models: Sequence[str] | None = None,
                   validate: Any = None, holdout_fraction: float = 0.2,
                   inner_fraction: float = 0.2, folds: int | None = None, seed: int = 0,
                   restarts: int | None = None,
                   progress: Callable[[str], None] | None = None) -> ComparisonResult:
    """Fit friction-model families on the same patterns and score them honestly.

    Parameters
    ----------
    patterns : path, Patterns or DataFrame
        Time-ordered patterns (``friction`` [N] target and the models' inputs: ``force``
        [N], ``velocity`` [m/s], ``position`` [m]; ``acceleration`` [m/s²] and the
        metadata's ``mass_kg`` for the τ-based error; ``true_friction`` [N] if simulated).
    models : sequence of str, optional
        Names from `MODEL_FAMILIES`; default `DEFAULT_MODELS` (a default model whose input
        column is missing is left out, with a warning).
    validate : path, Patterns or DataFrame, optional
        Other patterns, scored only (never used to choose anything).
    holdout_fraction : float
        Held-out last block of ``patterns``, 0 < f < 1 (0.2).
    inner_fraction : float
        Inner validation block, the last part of the training part (0.2).
    folds : int, optional
        Blocked K-fold over the training part for the selection score instead (K ≥ 2).
    seed : int
        First seed of the networks' restarts (restart k uses seed + k).
    restarts : int, optional
        Seeds tried per network family instead of each family's own number.
    progress : callable, optional
        Called with one line of text before each model.

    Returns
    -------
    ComparisonResult

    Raises
    ------
    InputError
        Unreadable patterns, a missing input column, an unknown model name, too few rows.
    ParameterError
        A fraction outside (0, 1), folds < 2.
    """
    from ..data import data_warnings, extrapolation_warning, holdout_split

    for name, val in (("holdout_fraction", holdout_fraction),
                      ("inner_fraction", inner_fraction)):
        if isinstance(val, bool) or not isinstance(val, int | float) or not 0.0 < val < 1.0:
            raise ParameterError(name, f"must be in (0, 1), got {val!r}")
    if folds is not None and (isinstance(folds, bool) or int(folds) != folds or folds < 2):
        raise ParameterError("folds", f"must be an integer ≥ 2, got {folds!r}")
    if isinstance(seed, bool) or int(seed) != seed or seed < 0:
        raise ParameterError("seed", f"must be an integer ≥ 0, got {seed!r}")
    if restarts is not None and (isinstance(restarts, bool) or int(restarts) != restarts
                                 or restarts < 1):
        raise ParameterError("restarts", f"must be an integer ≥ 1, got {restarts!r}")
    frame, meta, source = _read(patterns, "patterns")
    if "friction" not in frame.columns:
        raise InputError(f"{source}: missing column 'friction' (the friction target)")
    fams, warns = _resolve_models(models, set(frame.columns), source)
    if restarts is not None:
        fams = [dataclasses.replace(f, restarts=int(restarts)) if f.kind == "network" else f
                for f in fams]
    other = other_meta = None
    other_source = None
    if validate is not None:
        other, other_meta, other_source = _read(validate, "validate")
        for fam in fams:
            missing = [k for k in (*fam.inputs, "friction") if k not in other.columns]
            if missing:
                raise InputError(f"{other_source}: missing column {missing[0]!r} (needed by "
                                 f"model {fam.name})")
    train, held = holdout_split(frame, fraction=holdout_fraction)
    train, held = train.reset_index(drop=True), held.reset_index(drop=True)
    min_rows = 200 if folds is None else 100 * int(folds)
    if len(train) < min_rows or len(held) < 20:
        raise InputError(f"{source}: {len(frame)} rows are too few to compare models "
                         f"(need ≥ {min_rows} training and 20 held-out rows)")
    splits = _inner_splits(train, inner_fraction, None if folds is None else int(folds))
    mass = meta.get("mass_kg")
    mass = float(mass) if isinstance(mass, int | float) and not isinstance(mass, bool) \
        else None
    warns += [f"training data: {w}" for w in data_warnings(train)]
    results: list[ModelResult] = []
    failed: list[dict[str, str]] = []
    with tempfile.TemporaryDirectory(prefix="frictionnet-compare-") as tmp:
        for fam in fams:
            if progress:
                progress(f"compare: fitting {fam.name} ...")
            t0 = time.perf_counter()
            try:
                est, sel, fitted_on, details = _fit_family(
                    fam, train, splits, inner_fraction=inner_fraction,
                    folds=None if folds is None else int(folds), seed=int(seed),
                    metadata=meta, work=Path(tmp))
            except InputError as exc:  # e.g. singular regressors on one-direction data
                reason = str(exc).removeprefix("patterns: ")
                warns.append(f"{fam.name}: not fitted ({reason})")
                failed.append({"name": fam.name, "reason": reason})
                continue
            dt = time.perf_counter() - t0
            rng = _input_range(fitted_on, fam.inputs)
            hold = _scores(_predict(est, held), held, rng, fam.inputs, mass)
            val = None
            if other is not None:
                om = other_meta.get("mass_kg") if other_meta else None
                om = float(om) if isinstance(om, int | float) and not isinstance(om, bool) \
                    else mass
                val = _scores(_predict(est, other), other, rng, fam.inputs, om)
            mw = []
            for label, sc in (("held-out", hold), ("validation", val)):
                if sc is None:
                    continue
                text = extrapolation_warning(sc["extrapolation_fraction"], what=label)
                if text:
                    mw.append(f"{fam.name}: {text}")
            mw += [f"{fam.name}: {w}" for w in getattr(est, "warnings", []) or []
                   if isinstance(w, str)]
            results.append(ModelResult(
                name=fam.name, kind=fam.kind, inputs=fam.inputs, description=fam.description,
                selection_rms_N=sel, holdout=hold, validation=val, estimator=est,
                n_fit_rows=len(fitted_on), fit_seconds=dt, details=details,
                warnings=tuple(mw), fit_range=rng))
            warns += mw
    finite = [m for m in results if math.isfinite(m.selection_rms_N)]
    if not finite:
        raise InputError(f"{source}: no model could be fitted"
                         + (f" ({failed[0]['name']}: {failed[0]['reason']})" if failed else ""))
    selected = min(finite, key=lambda m: m.selection_rms_N).name
    for w in warns:
        _log.warning("compare %s: %s", source, w)
    settings = {"patterns": source, "validate": other_source, "n_rows": len(frame),
                "n_train": len(train), "n_holdout": len(held),
                "n_inner_fit": len(splits[0][0]) if folds is None else None,
                "n_inner_validation": len(splits[0][1]) if folds is None else None,
                "n_validate": None if other is None else len(other),
                "holdout_fraction": float(holdout_fraction),
                "inner_fraction": float(inner_fraction),
                "folds": None if folds is None else int(folds), "seed": int(seed),
                "restarts": {f.name: f.restarts for f in fams if f.kind == "network"},
                "mass_kg": mass,
                "models": [f.name for f in fams], "not_fitted": failed,
                "selection": "lowest RMS friction error on the inner validation block"
                             + (f" (mean over {int(folds)} blocked folds)" if folds else ""),
                }
    return ComparisonResult(selected=selected, models=tuple(results), warnings=tuple(warns),
                            settings=settings, holdout_frame=held, train_frame=train)
