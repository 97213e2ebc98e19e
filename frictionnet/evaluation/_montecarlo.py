"""Monte Carlo evaluation: CC and CCNN on N rigs drawn around a centre rig, on the Dask engine.

What does a compensator trained on one rig give on the rigs a production line actually
builds? Each draw is the centre rig (`--rig`) with its true parameters spread by
`MonteCarloSpreads` — mass, bulk modulus, valve gain, friction levels, viscous friction,
dead-zone edges, computation delay — while the controller keeps believing the centre
rig's values and the friction estimate stays the one given; CC and CCNN run on it with the
same noise seed, and the CCNN/CC ratio of their RMS tracking errors is its result.

Distributions (defaults, every one a field of `MonteCarloSpreads`; a TOML ``[spreads]``
table overrides them): a factor exp(N(0, s)) — log-normal, median 1 — on mass (s = 0.10),
bulk modulus (0.20), valve gain Ks (0.10), the Coulomb and breakaway levels together
(0.20) and the viscous coefficient (0.20); each dead-zone edge shifted by N(0, 0.1 V) (kept
on its side of 0); the computation delay raised by 0 samples with probability 0.9 and by 1
with 0.1. The draws come from ``seed`` alone (NumPy's PCG64), made here before any task
runs, so every engine computes the same rigs; rig i's noise seed is ``seed + 1 + i``.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, ParameterError
from ..rig import RigConfig

__all__ = ["MonteCarloSpreads", "MonteCarloResult", "draw_rigs", "run_monte_carlo",
           "read_spreads", "plot_monte_carlo", "run_draws"]

#: Rigs per Dask task (a CC and a CCNN run of 8 s each take ~0.1 s; batching keeps the
#: scheduler's overhead per rig small).
RIGS_PER_TASK = 10
_DRAWN = ("mass_kg", "bulk_modulus_Pa", "valve_gain", "friction_level", "viscous_factor",
          "ce_V", "cd_V", "delay_samples")


@dataclass(frozen=True)
class MonteCarloSpreads:
    """How the drawn rigs spread around the centre rig.

    Parameters
    ----------
    mass_rel_std, bulk_modulus_rel_std, valve_gain_rel_std : float
        σ of the logarithm of the mass, bulk modulus β and valve gain Ks factors (0.10,
        0.20, 0.10; ≈ relative standard deviations).
    friction_rel_std : float
        σ of the log of one factor on the Coulomb and breakaway levels (0.20).
    viscous_rel_std : float
        σ of the log of the viscous coefficient's factor (0.20).
    deadzone_std_V : float
        Standard deviation of each dead-zone edge's shift [V] (0.1).
    delay_samples : tuple of int
        Extra computation delays [samples] drawn ...
    delay_weights : tuple of float
        ... with these probabilities ((0, 1) with (0.9, 0.1)).
    """

    mass_rel_std: float = 0.10
    bulk_modulus_rel_std: float = 0.20
    valve_gain_rel_std: float = 0.10
    friction_rel_std: float = 0.20
    viscous_rel_std: float = 0.20
    deadzone_std_V: float = 0.10
    delay_samples: tuple[int, ...] = (0, 1)
    delay_weights: tuple[float, ...] = (0.9, 0.1)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if f.name.startswith("delay"):
                continue
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, int | float) \
                    or not (math.isfinite(v) and 0 <= v <= 2.0):
                raise ParameterError(f"spreads.{f.name}", f"must be a number in [0, 2], got "
                                                          f"{v!r}")
        d, w = tuple(self.delay_samples), tuple(self.delay_weights)
        if not d or len(d) != len(w):
            raise ParameterError("spreads.delay_weights", "needs one weight per delay in "
                                                          "delay_samples")
        if any(isinstance(x, bool) or not isinstance(x, int) or not 0 <= x <= 100 for x in d):
            raise ParameterError("spreads.delay_samples", "must be integers in [0, 100]")
        if any(isinstance(x, bool) or not isinstance(x, int | float) or not x >= 0
               for x in w) or not sum(w) > 0:
            raise ParameterError("spreads.delay_weights", "must be ≥ 0 with a positive sum")
        object.__setattr__(self, "delay_samples", d)
        object.__setattr__(self, "delay_weights", tuple(float(x) / sum(w) for x in w))

    def to_dict(self) -> dict[str, Any]:
        """The ``[spreads]`` table."""
        d = dataclasses.asdict(self)
        d["delay_samples"], d["delay_weights"] = list(self.delay_samples), list(
            self.delay_weights)
        return d


def read_spreads(path: str | os.PathLike[str]) -> MonteCarloSpreads:
    """A TOML file's ``[spreads]`` table (keys: `MonteCarloSpreads` fields; missing ones
    keep their defaults).

    Raises
    ------
    InputError
        Unreadable file, TOML error, no ``[spreads]`` table, unknown key, bad value —
        one line naming the file and ``spreads.key``.
    """
    try:
        import tomllib
    except ModuleNotFoundError:  # pragma: no cover - Python 3.10
        import tomli as tomllib  # type: ignore[no-redef]
    from .._io import check_input_file

    p = check_input_file(path, option="--spreads")
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise InputError(f"{p}: not a UTF-8 TOML file") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{p}: invalid TOML: {' '.join(str(exc).split())}") from None
    table = data.get("spreads")
    if not isinstance(table, dict):
        raise InputError(f"{p}: expected a [spreads] table (keys: "
                         f"{', '.join(f.name for f in dataclasses.fields(MonteCarloSpreads))})")
    extra = [k for k in data if k != "spreads"]
    if extra:
        raise InputError(f"{p}: unknown table or key {extra[0]!r} (only [spreads])")
    known = {f.name for f in dataclasses.fields(MonteCarloSpreads)}
    for k in table:
        if k not in known:
            raise InputError(f"{p}: spreads.{k}: unknown key (known: {', '.join(sorted(known))})")
    kw = dict(table)
    for k in ("delay_samples", "delay_weights"):
        if k in kw:
            if not isinstance(kw[k], list):
                raise InputError(f"{p}: spreads.{k}: expected a list")
            kw[k] = tuple(kw[k])
    try:
        return MonteCarloSpreads(**kw)
    except ParameterError as exc:
        raise InputError(f"{p}: {exc}") from None


def draw_rigs(centre: RigConfig, n: int, spreads: MonteCarloSpreads | None = None, *,
              seed: int = 0) -> tuple[list[RigConfig], list[dict[str, float]]]:
    """``n`` rigs spread around ``centre`` (controller beliefs kept at the centre's).

    Returns
    -------
    (list of RigConfig, list of dict)
        The rigs and, for each, the drawn values (`_DRAWN` keys; ``friction_level`` and
        ``viscous_factor`` are the factors on the centre's levels).
    """
    if not (isinstance(n, int) and n >= 1):
        raise ParameterError("n", f"must be an integer ≥ 1, got {n!r}")
    sp = spreads or MonteCarloSpreads()
    rng = np.random.default_rng(seed)
    c, v, f = centre.cylinder, centre.valve, centre.friction
    names = {fl.name for fl in dataclasses.fields(f)} if dataclasses.is_dataclass(f) else set()
    visc = "sigma2_N_s_per_m" if "sigma2_N_s_per_m" in names else "viscous_N_s_per_m"
    if not {"coulomb_N", "static_N", visc} <= names:
        raise InputError(f"--rig: friction model {type(f).__name__} has no Coulomb, breakaway "
                         "and viscous levels to spread")
    rigs, drawn = [], []
    for _ in range(n):
        z = rng.standard_normal(7)
        k = rng.choice(len(sp.delay_samples), p=np.array(sp.delay_weights))
        mass = c.mass_kg * math.exp(sp.mass_rel_std * z[0])
        beta = c.bulk_modulus_Pa * math.exp(sp.bulk_modulus_rel_std * z[1])
        ks = c.valve_gain * math.exp(sp.valve_gain_rel_std * z[2])
        level = math.exp(sp.friction_rel_std * z[3])
        vfac = math.exp(sp.viscous_rel_std * z[4])
        ce = min(v.ce_V + sp.deadzone_std_V * z[5], 0.0)
        cd = max(v.cd_V + sp.deadzone_std_V * z[6], 0.0)
        delay = centre.delay_samples + int(sp.delay_samples[k])
        rig = centre.replace(
            cylinder=dataclasses.replace(c, mass_kg=mass, bulk_modulus_Pa=beta, valve_gain=ks),
            valve=dataclasses.replace(v, ce_V=ce, cd_V=cd),
            friction=dataclasses.replace(f, coulomb_N=f.coulomb_N * level,
                                         static_N=f.static_N * level,
                                         **{visc: getattr(f, visc) * vfac}),
            delay_samples=delay, controller_cylinder=centre.believed_cylinder,
            controller_valve=centre.believed_valve, provenance=None)
        rigs.append(rig)
        drawn.append({"mass_kg": mass, "bulk_modulus_Pa": beta, "valve_gain": ks,
                      "friction_level": level, "viscous_factor": vfac, "ce_V": ce, "cd_V": cd,
                      "delay_samples": float(delay)})
    return rigs, drawn


def run_draws(job: dict[str, Any]) -> list[dict[str, Any]]:
    """One task: CC and CCNN on each rig of ``job`` (``rigs``: rig-file dicts, ``indices``,
    ``estimator``: a path, ``seed``, ``amplitude_m``, ``trajectory``: None or a REF.csv).

    Returns
    -------
    list of dict
        Per rig: ``index``, RMS and max tracking errors of CC and CCNN [m], their ratio and
        the fault samples.
    """
    from ..estimators import load_estimator
    from ..rig import rig_from_dict
    from ._experiment import ExperimentSettings, run_comparison

    est = load_estimator(job["estimator"])
    reference = None
    if job.get("trajectory"):
        from ..trajectory import read_reference_csv

        reference = read_reference_csv(job["trajectory"])
    out = []
    for i, d in zip(job["indices"], job["rigs"], strict=True):
        rig = rig_from_dict(d, source=f"draw {i}")
        settings = ExperimentSettings(amplitude_m=job["amplitude_m"],
                                      seed=int(job["seed"]) + 1 + int(i), reference=reference)
        cmp = run_comparison(rig, est, settings, controllers=("cc", "ccnn"))
        cc, nn = cmp.metrics["cc"], cmp.metrics["ccnn"]
        out.append({"index": int(i), "cc_rms_error_m": float(cc["rms_error_m"]),
                    "ccnn_rms_error_m": float(nn["rms_error_m"]),
                    "cc_max_error_m": float(cc["max_error_m"]),
                    "ccnn_max_error_m": float(nn["max_error_m"]),
                    "ratio": float(nn["rms_error_m"] / cc["rms_error_m"]),
                    "faults": int(cc.get("fault_samples", 0) + nn.get("fault_samples", 0))})
    return out


@dataclass(frozen=True)
class MonteCarloResult:
    """The draws and the distribution of the CCNN/CC ratio.

    Attributes
    ----------
    draws : DataFrame
        One row per rig: the drawn values, CC and CCNN RMS / max errors [m], ``ratio``.
    summary : dict
        ``n``, ``median``, ``p05``, ``p95``, ``mean`` of the ratio, ``fraction_worse``
        (ratio > 1: CCNN worse than CC), ``worst`` (index, ratio, drawn values and the rig
        as a rig-file dict), ``best``.
    spreads : MonteCarloSpreads
    centre : RigConfig
    seed : int
    engine : str
        What ran the tasks.
    failed : list of str
        Tasks that failed (one line each; their rigs are missing from ``draws``).
    """

    draws: Any
    summary: dict[str, Any]
    spreads: MonteCarloSpreads
    centre: RigConfig
    seed: int
    engine: str = ""
    failed: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: settings, summary and every draw."""
        return {"format": "frictionnet-monte-carlo", "format_version": 1,
                "seed": self.seed, "spreads": self.spreads.to_dict(),
                "centre_rig": self.centre.to_dict() if self.centre.savable else None,
                "summary": self.summary, "failed": list(self.failed),
                "draws": self.draws.to_dict("records"), "engine": self.engine}

    def summary_lines(self) -> list[str]:
        """The summary as text lines (for the command line and the report)."""
        s = self.summary
        w = s["worst"]
        drawn = ", ".join(f"{k} {w[k]:.4g}" for k in _DRAWN)
        return [f"CCNN/CC RMS tracking-error ratio over {s['n']} rigs: median "
                f"{s['median']:.4f}, 5 % {s['p05']:.4f}, 95 % {s['p95']:.4f} (mean "
                f"{s['mean']:.4f}); CCNN worse than CC on {100 * s['fraction_worse']:.1f} % "
                "of the rigs",
                f"median RMS tracking error: CC {1e3 * s['median_cc_rms_error_m']:.3f} mm, "
                f"CCNN {1e3 * s['median_ccnn_rms_error_m']:.4f} mm",
                f"worst: rig {int(w['index'])}, ratio {w['ratio']:.4f} (CC "
                f"{1e3 * w['cc_rms_error_m']:.3f} mm, CCNN {1e3 * w['ccnn_rms_error_m']:.4f} "
                f"mm): {drawn}"]


def _summary(draws: Any, rigs: Sequence[RigConfig]) -> dict[str, Any]:
    r = draws["ratio"].to_numpy(float)
    worst = int(draws["ratio"].idxmax())
    best = int(draws["ratio"].idxmin())

    def one(k: int) -> dict[str, Any]:
        row = draws.loc[k].to_dict()
        i = int(row["index"])
        return {**row, "rig": rigs[i].to_dict() if rigs[i].savable else None}

    return {"n": int(len(r)), "median": float(np.median(r)),
            "p05": float(np.percentile(r, 5)), "p95": float(np.percentile(r, 95)),
            "mean": float(np.mean(r)), "fraction_worse": float(np.mean(r > 1.0)),
            "median_cc_rms_error_m": float(np.median(draws["cc_rms_error_m"])),
            "median_ccnn_rms_error_m": float(np.median(draws["ccnn_rms_error_m"])),
            "worst": one(worst), "best": one(best)}


def run_monte_carlo(centre: RigConfig, estimator_path: str | os.PathLike[str], n: int, *,
                    spreads: MonteCarloSpreads | None = None, seed: int = 0,
                    amplitude_m: float = 0.3,
                    trajectory: str | os.PathLike[str] | None = None,
                    scheduler: str | None = None, workers: int | None = None,
                    progress: Callable[[int, int], None] | None = None) -> MonteCarloResult:
    """CC and CCNN on ``n`` rigs drawn around ``centre`` (`draw_rigs`), on the Dask engine.

    Parameters
    ----------
    centre : RigConfig
        The centre rig (and what every drawn rig's controller believes).
    estimator_path : path-like
        The CCNN friction estimate's file (weights.npz or a parametric estimator file): it
        travels to the workers as a path.
    n : int
        Rigs to draw.
    spreads : MonteCarloSpreads, optional
        The distributions (default `MonteCarloSpreads()`).
    seed : int
        Seed of the draws (and, + 1 + i, of rig i's sensor noise).
    amplitude_m : float
        Paper-trajectory plateau [m].
    trajectory : path-like, optional
        A REF.csv reference instead of the paper trajectory.
    scheduler, workers
        As `frictionnet.fleet.run_fleet` (None: an embedded LocalCluster).
    progress : callable, optional
        Called with (rigs done, n) as tasks finish.

    Returns
    -------
    MonteCarloResult
    """
    import pandas as pd

    from .._dask import Engine

    rigs, drawn = draw_rigs(centre, n, spreads, seed=seed)
    if not all(r.savable for r in rigs):
        raise InputError("--rig: the centre rig's friction model cannot be written to a rig "
                         "file, so its draws cannot travel to the workers")
    dicts = [r.to_dict() for r in rigs]
    jobs = []
    for a in range(0, n, RIGS_PER_TASK):
        idx = list(range(a, min(n, a + RIGS_PER_TASK)))
        jobs.append({"indices": idx, "rigs": [dicts[i] for i in idx],
                     "estimator": str(Path(estimator_path).absolute()), "seed": int(seed),
                     "amplitude_m": float(amplitude_m),
                     "trajectory": None if trajectory is None else str(
                         Path(trajectory).absolute())})
    results: list[dict[str, Any]] = []
    failed: list[str] = []
    with Engine(scheduler, workers) as engine:
        described = engine.describe()
        keys = [f"montecarlo-{seed}-{j['indices'][0]}" for j in jobs]
        for outcome in engine.run(run_draws, jobs, keys=keys):
            if outcome.error is not None:
                job = jobs[outcome.index]
                failed.append(f"rigs {job['indices'][0]}-{job['indices'][-1]}: "
                              f"{type(outcome.error).__name__}: "
                              f"{' '.join(str(outcome.error).split())[:300]}")
            else:
                results.extend(outcome.value)
            if progress is not None:
                progress(len(results), n)
    if not results:
        raise InputError("monte carlo: every task failed (" + (failed[0] if failed else "")
                         + ")")
    res = pd.DataFrame(results).sort_values("index")
    draws = pd.concat([pd.DataFrame(drawn).iloc[res["index"].to_numpy()].reset_index(
        drop=True), res.reset_index(drop=True)], axis=1)
    draws = draws[["index", *_DRAWN, *[c for c in res.columns if c != "index"]]]
    return MonteCarloResult(draws=draws, summary=_summary(draws, rigs), spreads=spreads
                            or MonteCarloSpreads(), centre=centre, seed=seed, engine=described,
                            failed=failed)


def plot_monte_carlo(result: MonteCarloResult, path: str | os.PathLike[str]) -> Path:
    """Histogram of the CCNN/CC ratio (median, 5th/95th percentiles marked) and the ratio
    against every drawn parameter (PNG, written atomically).
    """
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    from .._io import atomic_path

    d, s = result.draws, result.summary
    fig = plt.figure(figsize=(13, 7.5))
    gs = fig.add_gridspec(3, 4, height_ratios=(1.3, 1, 1), hspace=0.55, wspace=0.3,
                          left=0.06, right=0.98, top=0.92, bottom=0.07)
    ax = fig.add_subplot(gs[0, :])
    r = d["ratio"].to_numpy(float)
    bins = np.geomspace(max(r.min(), 1e-4) * 0.9, r.max() * 1.1, 40) if r.min() > 0 else 40
    ax.hist(r, bins=bins, color="#1f77b4", alpha=0.8)
    if r.min() > 0:
        ax.set_xscale("log")
    for x, lab, ls in ((s["median"], "median", "-"), (s["p05"], "5 %", "--"),
                       (s["p95"], "95 %", "--")):
        ax.axvline(x, color="black", ls=ls, lw=1)
        ax.annotate(f"{lab} {x:.3g}", (x, ax.get_ylim()[1] * 0.9), fontsize=8,
                    xytext=(3, 0), textcoords="offset points")
    w = s["worst"]
    ax.axvline(w["ratio"], color="#c0392b", lw=1.2)
    ax.annotate(f"worst {w['ratio']:.3g} (rig {int(w['index'])})",
                (w["ratio"], ax.get_ylim()[1] * 0.6), fontsize=8, color="#c0392b",
                xytext=(-3, 0), textcoords="offset points", ha="right")
    ax.set_xlabel("CCNN / CC RMS tracking error")
    ax.set_ylabel("rigs")
    ax.set_title(f"{s['n']} rigs drawn around the centre rig (seed {result.seed}); CCNN "
                 f"worse than CC on {100 * s['fraction_worse']:.1f} %", fontsize=10)
    labels = {"mass_kg": "mass [kg]", "bulk_modulus_Pa": "β [Pa]", "valve_gain": "Ks",
              "friction_level": "friction level ×", "viscous_factor": "viscous ×",
              "ce_V": "ce [V]", "cd_V": "cd [V]", "delay_samples": "delay [samples]"}
    for k, name in enumerate(_DRAWN):
        a = fig.add_subplot(gs[1 + k // 4, k % 4])
        a.scatter(d[name], r, s=8, alpha=0.6)
        a.scatter([w[name]], [w["ratio"]], s=30, color="#c0392b")
        if r.min() > 0:
            a.set_yscale("log")
        a.set_xlabel(labels[name], fontsize=8)
        a.tick_params(labelsize=7)
        if k % 4 == 0:
            a.set_ylabel("CCNN/CC", fontsize=8)
    p = Path(path)
    with atomic_path(p) as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)
    return p
