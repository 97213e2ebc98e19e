"""Generate notebooks/paper_reproduction.ipynb (nbformat v4, no outputs).

Usage: .venv/bin/python scripts/build_paper_notebook.py [OUT.ipynb]

The notebook walks through the paper's pipeline with the public API, one step per section;
its settings come from environment variables (see its "parameters" cell), so that
tests/test_notebook.py can run it small and fast.
"""

from __future__ import annotations

import sys
from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

DEFAULT_OUT = Path(__file__).resolve().parents[1] / "notebooks" / "paper_reproduction.ipynb"

CELLS: list[tuple[str, str]] = []


def md(text: str) -> None:
    CELLS.append(("markdown", text.strip("\n")))


def code(text: str) -> None:
    CELLS.append(("code", text.strip("\n")))


# --------------------------------------------------------------------------- introduction
md(r"""
# Reproducing the paper: a neural network learns hydraulic-cylinder friction

This notebook walks through the paper's pipeline step by step with `frictionnet`'s public API
(it does the same as `frictionnet demo` / `frictionnet.run_demo`, but one stage at a time, so
every intermediate result can be inspected):

1. the rig and its parameters,
2. a training log on an excitation trajectory, recorded with the cascade controller (CC),
3. training patterns (Eq. 13) — the paper's Figs. 5–7,
4. a parametric Stribeck baseline,
5. the 2-4-1 tanh network (Eq. 12) trained with backpropagation + momentum,
6. export of the weights (Table 1 layout, C header),
7. closed loop on the paper trajectory: CC vs CCNN vs an oracle (Figs. 13–19),
8. the second experiment, λ = 30 s⁻¹ at ts = 0.5 ms (Fig. 20),
9. the Lyapunov stability report (Eq. 14–22).

Everything runs on the **simulated** rig (two-chamber hydraulics, LuGre friction, noisy sensors),
so the simulator's *true* friction is known and every estimate can be scored against it.
Equations are given in the corrected form of `docs/SPEC.md` (the paper's extracted text lost signs
and brackets in places).

**Settings** come from environment variables read in the next cell (defaults in brackets):
`FRICTIONNET_NB_DURATION_S` (40 s training log), `FRICTIONNET_NB_ITERATIONS` (20000),
`FRICTIONNET_NB_RESTARTS` (1), `FRICTIONNET_NB_SEED` (0) and `FRICTIONNET_NB_OUT` (a new
temporary folder for the files the notebook writes). At the defaults the whole notebook runs in
about half a minute on a laptop CPU.
""")

code(r"""
# parameters: read from the environment so that a test (or you) can run the notebook small
import os
import tempfile
from pathlib import Path

DURATION_S = float(os.environ.get("FRICTIONNET_NB_DURATION_S", "40"))   # training log [s]
MAX_ITERATIONS = int(os.environ.get("FRICTIONNET_NB_ITERATIONS", "20000"))
RESTARTS = int(os.environ.get("FRICTIONNET_NB_RESTARTS", "1"))
SEED = int(os.environ.get("FRICTIONNET_NB_SEED", "0"))
OUT = Path(os.environ.get("FRICTIONNET_NB_OUT") or tempfile.mkdtemp(prefix="frictionnet-nb-"))
DECIMATE = 5           # keep one pattern in 5 (as run_demo): 40 s at 1 kHz -> ~8000 patterns
TARGET_ERROR = 0.002   # run_demo's tightened stopping target (the paper's is 0.01)

OUT.mkdir(parents=True, exist_ok=True)
print(f"training log {DURATION_S:g} s, {MAX_ITERATIONS} iterations x {RESTARTS} restart(s), "
      f"seed {SEED}, outputs in {OUT}")
""")

code(r"""
%matplotlib inline
import json
import logging
import sys

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Image, Markdown, display

import frictionnet as fn
from frictionnet.evaluation import metrics_table, second_experiment
from frictionnet.estimators import export_weights, to_c_header, to_table

plt.rcParams.update({"figure.figsize": (9, 3.2), "axes.grid": True, "grid.alpha": 0.3})
print(f"frictionnet {fn.__version__}, python {sys.executable}")
""")

# --------------------------------------------------------------------------- 1. rig
md(r"""
## 1. The rig and its parameters

The test bench is a double-rod cylinder (equal areas A) driven by a servo valve. The paper's
load-pressure model (Eq. 1–4, signs corrected) is what the controller inverts:

$$M\ddot y + F_A = A\,p_\Delta - F_L,\qquad p_\Delta = p_a - p_b$$

$$\dot p_\Delta = f(y)\,\bigl(-A\dot y + K_s\,g(u,p_\Delta)\,u\bigr),\qquad
f(y) = \frac{\beta\,v}{(v/2)^2 - (A y)^2},\qquad
g(u,p_\Delta) = \sqrt{p_s - \operatorname{sign}(u)\,p_\Delta}$$

$f(y)$ is the oil "stiffness" seen by the load pressure; it is smallest at mid-stroke,
$f(0) = 4\beta/v$, and grows without bound as a chamber volume $v/2 \pm A y$ vanishes at
$|y| = v/(2A)$. Together with the mass it sets the hydraulic natural frequency
$\omega_h = \sqrt{A^2 f(0)/M}$ — the mode the pressure loop must not excite.
The check values of docs/SPEC.md §2: $f(0) = 3.77\cdot10^{12}$ Pa/m³ and
$\omega_h \approx 327$ rad/s (52 Hz).

The simulated rig integrates the two chamber pressures separately (so its logs contain $p_a$ and
$p_b$ like a real rig), adds the valve dead zone ($c_e = -0.5$ V, $c_d = 0.9$ V) and LuGre friction
with a Stribeck curve, and samples position and pressures with sensor noise every $t_s$.
""")

code(r"""
cyl, valve = fn.CylinderParams(), fn.ValveParams()
friction, sensors = fn.LuGreFriction(), fn.SensorParams()

rows = ["| parameter | value |", "|---|---:|"]
rows += [f"| `{k}` | {v:.6g} |" for k, v in cyl.to_dict().items()]
rows += [f"| `valve.{k}` | {v:.6g} |" for k, v in valve.to_dict().items()]
display(Markdown("\n".join(rows)))

f0 = cyl.stiffness_factor(0.0)
wh = cyl.natural_frequency_rad_per_s
print(f"f(0) = {f0:.4g} Pa/m^3   (4*beta/v = {4 * cyl.bulk_modulus_Pa / cyl.volume_m3:.4g})")
print(f"omega_h = {wh:.1f} rad/s = {wh / (2 * np.pi):.1f} Hz")
print(f"singular position v/(2A) = {cyl.singular_position_m:.3f} m, "
      f"max force A*ps = {cyl.max_force_N:.0f} N")
print(f"rig friction: {friction}")
print(f"sensors: {sensors}")

y = np.linspace(-0.9, 0.9, 401) * cyl.singular_position_m
wh_y = np.sqrt(cyl.area_m2**2 * np.array([cyl.stiffness_factor(v) for v in y]) / cyl.mass_kg)
fig, ax = plt.subplots()
ax.plot(y, wh_y / (2 * np.pi))
ax.axvspan(-0.3, 0.3, color="C2", alpha=0.1, label="paper trajectory (±0.3 m)")
ax.set_xlabel("position y [m]")
ax.set_ylabel("ω_h(y) / 2π [Hz]")
ax.set_title("hydraulic natural frequency along the stroke")
ax.legend()
plt.show()
""")

# --------------------------------------------------------------------------- 2. training log
md(r"""
## 2. A training log with the cascade controller (CC)

To learn friction we need a log that visits the whole friction map: slow and fast motion in both
directions, stops (stick) and break-aways. `excitation_trajectory` builds such a seedable
sequence of smooth moves and rests (it is *not* the paper trajectory, so the closed-loop test in
§7 is on unseen motion). The rig is driven by the paper's cascade controller without friction
compensation (CC, $\hat F_A = 0$). Per control period, with $\tilde y = y - y_d$:

$$\dot y_r = \dot y_d - \lambda\tilde y,\qquad
s = \dot y - \dot y_r = \dot{\tilde y} + \lambda\tilde y\qquad\text{(Eq. 8)}$$

$$p_{\Delta d} = \frac{1}{A}\bigl(M\ddot y_r + \hat F_A - K_D\,s\bigr)
\qquad\text{(Eq. 7, Slotine–Li)}$$

$$u = \frac{1}{K_s\,g(u,p_\Delta)}
\Bigl[\frac{1}{f(y)}\bigl(\dot p_{\Delta d} - K_P\,\tilde p_\Delta\bigr) + A\dot y\Bigr],
\qquad \tilde p_\Delta = p_\Delta - p_{\Delta d}\qquad\text{(Eq. 9)}$$

Eq. 9 inverts the pressure dynamics so that $\dot{\tilde p}_\Delta = -K_P\tilde p_\Delta$ (Eq. 11);
the mechanical loop then obeys $M\dot s + K_D s = A\tilde p_\Delta - \tilde F_A$ (Eq. 10) with
$\tilde F_A = F_A - \hat F_A$: **any friction left uncompensated acts as a disturbance on $s$**,
which is why a good $\hat F_A$ reduces the tracking error. $\dot p_{\Delta d}$ is a backward
difference, and $u$ finally passes the dead-zone compensation (Eq. 23, with the corrected
$u + c_e$ branch) before the valve. Gains: $K_P = 500$ s⁻¹, $\lambda = 25$ s⁻¹,
$K_D = 11000$ N·s/m at $t_s = 1$ ms.
""")

code(r"""
traj = fn.excitation_trajectory(DURATION_S, seed=SEED)
rig = fn.paper_rig()  # the rig object: plant, sensors, gains, what the controller believes
cc = rig.controller(traj)
log = fn.simulate(rig, traj, seed=SEED)
log_path = log.write(OUT / "training_log.csv")

frame = log.frame
t = frame["t"].to_numpy()
force = cyl.area_m2 * (frame["pa"] - frame["pb"]).to_numpy()
print(f"{len(frame)} samples at ts = {log.sample_period_s * 1e3:g} ms -> {log_path}")
print(f"CC tracking error on the excitation: RMS {log.tracking_error_rms_m() * 1e3:.3f} mm")
g = cc.metadata()["gains"]
print(f"gains: KP = {g['kp_per_s']:g} 1/s, lambda = {g['lambda_per_s']:g} 1/s, "
      f"KD = {g['kd_N_s_per_m']:g} N*s/m, ts = {g['ts_s'] * 1e3:g} ms")

fig, axes = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
axes[0].plot(t, frame["yd"], "k-", lw=0.8, label="desired y_d")
axes[0].plot(t, frame["y"], "C0-", lw=0.8, label="measured y")
axes[0].set_ylabel("position [m]")
axes[1].plot(t, 1e3 * (frame["true_y"] - frame["yd"]), "C0-", lw=0.8)
axes[1].set_ylabel("y − y_d [mm]")
axes[2].plot(t, force, "C1-", lw=0.6, label="A·(pa − pb), measured")
axes[2].plot(t, frame["true_friction"], "k-", lw=0.8, label="true friction F_A")
axes[2].set_ylabel("force [N]")
axes[3].plot(t, frame["u"], "C0-", lw=0.6, label="u")
axes[3].plot(t, frame["uc"], "C3-", lw=0.6, alpha=0.7, label="uc (dead-zone compensated)")
axes[3].set_ylabel("command [V]")
axes[3].set_xlabel("time [s]")
for ax in axes[[0, 2, 3]]:
    ax.legend(loc="upper right", fontsize=8)
fig.suptitle("training log: excitation trajectory with the cascade controller (CC)")
fig.tight_layout()
plt.show()
""")

# --------------------------------------------------------------------------- 3. patterns
md(r"""
## 3. Training patterns (Eq. 13) — the paper's Figs. 5–7

The network's inputs are the hydraulic force and the velocity, its target the friction computed
from Newton's law:

$$e_1 = A\,(p_a - p_b),\qquad e_2 = \dot y,\qquad F_{Ac} = e_1 - M\ddot y\qquad\text{(Eq. 13)}$$

$\dot y$ and $\ddot y$ come from numerical differentiation of the measured position. Because
training is off-line, `frictionnet.data.prepare` uses **zero-phase** tools: a Savitzky–Golay
filter (centred, no lag) on position, and the same low-pass on the force channel so that $e_1$
and $M\ddot y$ see identical filtering; the samples spoiled at both ends are dropped, then one
pattern in `DECIMATE` is kept (zero-phase FIR decimation). The filter settings are recorded in
`patterns.json`. On a simulated log we can measure how good the target $F_{Ac}$ itself is,
against the simulator's true friction $F_A$.
""")

code(r"""
patterns = fn.prepare(log_path, OUT / "patterns.csv", decimate=DECIMATE)
pf = patterns.frame
meta = patterns.metadata
print(f"{len(patterns)} patterns, method {meta['method']} {meta['params']}, "
      f"M = {meta['mass_kg']:g} kg, A = {meta['area_m2']:g} m^2, "
      f"pattern period {meta['sample_period_s'] * 1e3:g} ms")

fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
axes[0].plot(pf["t"], pf["force"], lw=0.7)
axes[0].set_ylabel("e1 = A(pa − pb) [N]")
axes[0].set_title("Fig. 5 — hydraulic force training patterns")
axes[1].plot(pf["t"], pf["true_v"], color="0.6", lw=0.6, label="true ẏ")
axes[1].plot(pf["t"], pf["velocity"], "C0", lw=0.7, label="e2 = ẏ (numerical)")
axes[1].set_ylabel("velocity [m/s]")
axes[1].set_title("Fig. 6 — velocity training patterns")
axes[2].plot(pf["t"], pf["true_friction"], color="0.6", lw=0.6, label="true F_A")
axes[2].plot(pf["t"], pf["friction"], "C3", lw=0.7, label="F_Ac = e1 − M·ÿ")
axes[2].set_ylabel("friction [N]")
axes[2].set_title("Fig. 7 — friction force training patterns")
axes[2].set_xlabel("time [s]")
for ax in axes[1:]:
    ax.legend(loc="upper right", fontsize=8)
fig.tight_layout()
plt.show()

fac_err = pf["friction"].to_numpy() - pf["true_friction"].to_numpy()
print(f"F_Ac - true friction: RMS {np.sqrt(np.mean(fac_err**2)):.1f} N, "
      f"max {np.max(np.abs(fac_err)):.0f} N "
      f"(true friction RMS {np.sqrt(np.mean(pf['true_friction']**2)):.0f} N)")

fig, (ax1, ax2, ax3) = plt.subplots(1, 3, figsize=(12, 3.8))
ax1.plot(pf["true_friction"], pf["friction"], ".", ms=1.5)
lim = np.abs(pf["true_friction"]).max() * 1.1
ax1.plot([-lim, lim], [-lim, lim], "k--", lw=0.8)
ax1.set_xlabel("true friction F_A [N]")
ax1.set_ylabel("computed F_Ac [N]")
ax1.set_title("F_Ac vs true friction")
for ax, title in ((ax2, "friction map"), (ax3, "zoom on low speed")):
    ax.plot(pf["true_v"], pf["true_friction"], ".", ms=1.0, color="0.55", label="true F_A")
    ax.plot(pf["velocity"], pf["friction"], ".", ms=0.8, color="C3", label="F_Ac")
    ax.set_xlabel("velocity [m/s]")
    ax.set_title(title)
ax2.set_ylabel("friction [N]")
ax2.legend(markerscale=8, fontsize=8)
ax3.set_xlim(-0.05, 0.05)
ax3.set_ylim(-450, 450)
fig.tight_layout()
plt.show()
""")

md(r"""
The friction map (middle, zoom on the right) is the thing to learn: a Coulomb level of about
±250 N plus a viscous slope of about 1000 N·s/m and — at zero speed — a vertical band of
*stiction* where the friction takes whatever value (here up to about ±280 N) the applied force
demands, while the LuGre bristles deflect. At low speed the friction of a move that has just
started is still building up through the bristle dynamics, so the 350 N Stribeck hump of the
steady-state curve hardly shows in a closed-loop log. The stiction band is why the paper feeds
the network the **force** $e_1$ as well as the velocity: at rest, friction equals the applied
force, which a velocity-only model cannot represent.

The scatter on the left shows how closely the numerically computed target follows the truth:
at the default settings the residual is about 19 N RMS (on friction of about 300 N RMS). It
comes from the pressure-sensor noise left after filtering and from the smoothing itself — the
zero-phase filter cannot follow the fastest friction transients at reversals and break-aways.
""")

# --------------------------------------------------------------------------- 4. baseline
md(r"""
## 4. A parametric baseline: Stribeck + Coulomb + viscous

Before any network, a control engineer would fit the classical static friction model by
nonlinear least squares:

$$\hat F_A = \bigl(F_c + (F_s - F_c)\,e^{-(\dot y/v_s)^2}\bigr)\tanh(\dot y/\varepsilon)
+ F_v\,\dot y + F_0$$

with a fixed smoothing $\varepsilon = 1$ mm/s. It is fitted on the same training block the
network uses (the first 80 % of the patterns in time) and scored on the held-out last 20 %
against the true friction, exactly as `run_demo` does. It implements the same
`estimate(force, velocity)` interface as the network, so it could be plugged into the controller
too.
""")

code(r"""
n_train = int(round(0.8 * len(pf)))
train = pf.iloc[:n_train]
baseline = fn.StribeckBaseline().fit(train[["velocity"]], train["friction"])   # fit(X, y)
held = pf.iloc[n_train:]
base_est = baseline.estimate_array(held["force"].to_numpy(), held["velocity"].to_numpy())
baseline_rms_true = float(np.sqrt(np.mean((base_est - held["true_friction"].to_numpy())**2)))

d = baseline.to_dict()
names = [("viscous_Ns_per_m", "F_v [N·s/m]", 1000.0), ("coulomb_N", "F_c [N]", 250.0),
         ("static_N", "F_s [N]", 350.0), ("stribeck_velocity_m_per_s", "v_s [m/s]", 0.01),
         ("offset_N", "F_0 [N]", 0.0)]
rows = ["| parameter | fitted | ± std | rig's LuGre value |", "|---|---:|---:|---:|"]
rows += [f"| {label} | {d[k]:.4g} | {d[k + '_std']:.2g} | {truth:g} |" for k, label, truth in names]
display(Markdown("\n".join(rows)))
print(f"relative error on the training block: {d['relative_error_percent']:.2f} %")
print(f"held-out RMS error vs true friction: {baseline_rms_true:.1f} N")

vv = np.linspace(pf["velocity"].min(), pf["velocity"].max(), 1001)
fig, ax = plt.subplots(figsize=(9, 3.8))
ax.plot(pf["velocity"], pf["friction"], ".", ms=1.0, color="0.6", label="F_Ac (patterns)")
ax.plot(vv, baseline.estimate_array(np.zeros_like(vv), vv), "C2-", lw=1.5,
        label="Stribeck baseline")
ax.set_xlabel("velocity [m/s]")
ax.set_ylabel("friction [N]")
ax.legend(markerscale=8, fontsize=8)
plt.show()
""")

md(r"""
Typically the viscous slope and the Coulomb level come out close to the rig's LuGre values,
while the Stribeck part does not: the static model must explain the stiction band at
$\dot y \approx 0$ and the build-up of friction at the start of each move with one
single-valued curve of $\dot y$, so least squares turns the hump into a ramp (at the default
settings it returns $F_s \approx 100$ N $< F_c$ with $v_s \approx 3$ mm/s). This is the
structural limit the force input of the network removes.
""")

# --------------------------------------------------------------------------- 5. network
md(r"""
## 5. The 2-4-1 network (Eq. 12)

Two inputs, four tanh hidden neurons, one tanh output:

$$\hat F_A = h\Bigl(\sum_{j=1}^{4} w^o_j\,h\bigl(w^h_{j1}e_{1n} + w^h_{j2}e_{2n} + w^h_{j3}\bigr)
+ w^o_5\Bigr),\qquad h = \tanh\qquad\text{(Eq. 12)}$$

$e_{1n}, e_{2n}$ are the inputs normalised (mid-range offset, half-range scale of the training
block) and the output is de-normalised with a scale 1.25 × the training half-range, so the
weights are of order 1, like the paper's Table 1. Training (`train_network`, PyTorch Lightning)
is backpropagation with momentum (SGD, lr 0.5, momentum 0.9), one iteration = one full-batch pass
over all training patterns, and the paper's stopping rule: stop when the **total output
error** $\frac1N\sum|F_{Ac,n} - \hat F_{A,n}|$ on the normalised output falls below the target,
or at the iteration limit. The paper used a 1 % target and 10000 iterations; like `run_demo`,
this notebook tightens the target to 0.2 % and allows 20000 iterations, because at 1 % the
network has not yet learnt the stick region. A 4-neuron network has distinct local minima;
with `FRICTIONNET_NB_RESTARTS` > 1 several restarts (seeds `SEED, SEED + 1, …`) are trained
on the training block minus its last 20 % and the one with the lowest error on that inner block
is kept — the held-out block takes no part in the choice. TensorBoard logs go to
`OUT/run/tensorboard` (`OUT/run/restart-K/tensorboard` with restarts).
""")

code(r"""
import lightning.pytorch  # noqa: F401  (import first: it sets its own log levels)

for name in ("lightning.pytorch", "lightning.pytorch.utilities.rank_zero", "lightning.fabric"):
    logging.getLogger(name).setLevel(logging.WARNING)  # no GPU/TPU/tips chatter

from frictionnet.network import LoggingConfig, StoppingConfig, ValidationConfig

config = fn.TrainConfig(seed=SEED,
                        stopping=StoppingConfig(max_iterations=MAX_ITERATIONS,
                                                target_error=TARGET_ERROR),
                        validation=ValidationConfig(restarts=RESTARTS),
                        logging=LoggingConfig(progress_bar=False))
result = fn.train_network(OUT / "patterns.csv", config, out_dir=OUT / "run")
estimator = result.estimator
emeta = estimator.metadata
print(f"kept restart {emeta.get('selected_restart', 0)}: stopped by {result.stop_reason!r} after "
      f"{result.iterations} iterations; total output error train {result.final_train_error:.4f}, "
      f"held-out {result.final_validation_error:.4f}")
print(f"held-out RMS error vs F_Ac {result.holdout['rms_friction_N']:.1f} N, "
      f"vs true friction {result.holdout['rms_true_friction_N']:.1f} N "
      f"(Stribeck baseline {baseline_rms_true:.1f} N)")
if "restarts" in emeta:
    rows = ["| seed | stop | iterations | train error | inner-block RMS [N] "
            "| held-out RMS vs truth [N] |",
            "|---:|---|---:|---:|---:|---:|"]
    rows += [f"| {r['seed']} | {r['stop_reason']} | {r['iterations']} | "
             f"{r['final_train_error']:.4f} | {r['selection_score']:.1f} | "
             f"{r['holdout_rms_true_friction_N']:.1f} |" for r in emeta["restarts"]]
    display(Markdown("\n".join(rows)))
if result.curve_png is not None:
    display(Image(filename=str(result.curve_png), width=600))
""")

code(r"""
nn_all = estimator.estimate_array(pf["force"].to_numpy(), pf["velocity"].to_numpy())
nn_held = nn_all[n_train:]
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 3.8), width_ratios=(2, 1))
ax1.plot(held["t"], held["friction"], color="0.6", lw=0.6, label="computed F_Ac (Eq. 13)")
ax1.plot(held["t"], held["true_friction"], "k-", lw=0.8, label="true F_A")
ax1.plot(held["t"], nn_held, "C3-", lw=0.9, label="network F̂_A (Eq. 12)")
ax1.plot(held["t"], base_est, "C2--", lw=0.8, label="Stribeck baseline")
ax1.set_xlabel("time [s]")
ax1.set_ylabel("friction [N]")
ax1.set_title("Fig. 8 style — held-out block (not used for training)")
ax1.legend(loc="upper right", fontsize=7)
ax2.plot(held["velocity"], held["friction"], ".", ms=1.5, color="0.6", label="F_Ac")
ax2.plot(held["velocity"], nn_held, ".", ms=1.5, color="C3", label="network")
ax2.set_xlabel("velocity [m/s]")
ax2.set_ylabel("friction [N]")
ax2.legend(markerscale=6, fontsize=8)
fig.tight_layout()
plt.show()
""")

md(r"""
The network follows the computed friction through the reversals and the stops, because during a
stop the force input tells it how hard the piston is being pushed. Its held-out error against
the true friction should be well below the baseline's (at the default settings about 18 N RMS
against 26 N for the Stribeck curve, on friction of about 300 N RMS). The remaining error is of
the same size as the error of the target $F_{Ac}$ itself (≈ 19 N RMS in §3): the network has
learnt about as much as the patterns contain.
""")

# --------------------------------------------------------------------------- 6. export
md(r"""
## 6. Export

The trained weights are plain arrays; the controller needs only NumPy
(`frictionnet.estimators.NetworkEstimator`) or, on a real-time target, the generated C header
(one `static inline double frictionnet_estimate(double force_N, double velocity_m_per_s)`,
`<math.h>` only). The Table 1 layout prints them as the paper does (rows $w^h_j$ = weight on
$e_{1n}$, on $e_{2n}$, bias; $w^o$ = four hidden weights then the bias), with the normalisation
the paper did not publish.
""")

code(r"""
export_dir = OUT / "export"
for fmt, name in (("npz", "weights.npz"), ("json", "weights.json"),
                  ("c", "frictionnet_weights.h"), ("table", "table1.txt")):
    export_weights(estimator, fmt, export_dir / name)
print(to_table(estimator))
print("for comparison, the paper's Table 1 (with frictionnet's documented default scales):")
print(to_table(fn.NetworkEstimator.table1()))
header = to_c_header(estimator).splitlines()
print("\n".join(header[:18]), "\n   ...")

reloaded = fn.NetworkEstimator.load(export_dir / "weights.npz")
diff = np.max(np.abs(reloaded.estimate_array(pf["force"], pf["velocity"]) - nn_all))
print(f"\nreloaded weights.npz reproduces the estimates to {diff:.1e} N; "
      f"one scalar estimate: F̂_A(1000 N, 0.1 m/s) = {reloaded.estimate(1000.0, 0.1):.2f} N")
""")

# --------------------------------------------------------------------------- 7. closed loop
md(r"""
## 7. Closed loop on the paper trajectory: CC vs CCNN vs oracle (Figs. 13–19)

The paper's test trajectory (Eq. 24–25) moves 0 → 0.3 m → 0 → −0.3 m → 0 with the 7th-order
smooth step $s_7(\tau) = 35\tau^4 - 84\tau^5 + 70\tau^6 - 20\tau^7$, $t_i = 1$ s per segment,
8 s in all, peak speed 0.66 m/s. Three runs with the *same* sensor-noise seed:

* **CC** — cascade controller, $\hat F_A = 0$;
* **CCNN** — the same controller with the network's feed-forward $\hat F_A = NN(A p_\Delta, \dot y)$
  in Eq. 7;
* **oracle** — the simulator's true friction fed to Eq. 7: the best any friction compensation
  could do on this rig (what remains is noise, valve dead zone and discretisation).

The tracking error is the true position minus the desired one.
""")

code(r"""
settings = fn.ExperimentSettings(seed=SEED)  # the trajectory (paper's) and the noise seed
comp = fn.run_comparison(rig, estimator, settings)
logs, metrics = comp.logs, comp.metrics


def err_mm(kind, c=comp):
    f = c.logs[kind].frame
    return f["t"].to_numpy(), 1e3 * (f["true_y"] - f["yd"]).to_numpy()


f_cc, f_nn = logs["cc"].frame, logs["ccnn"].frame
fig, axes = plt.subplots(3, 2, figsize=(12, 8.5), sharex=True)
axes[0, 0].plot(f_cc["t"], f_cc["yd"], "k-")
axes[0, 0].set_ylabel("y_d [m]")
axes[0, 0].set_title("Fig. 13 — desired position")
axes[0, 1].plot(*err_mm("cc"), "C0-", lw=0.8, label="CC")
axes[0, 1].plot(*err_mm("ccnn"), "C3-", lw=0.8, label="CCNN")
axes[0, 1].plot(*err_mm("oracle"), "C2--", lw=0.8, label="oracle")
axes[0, 1].set_ylabel("y − y_d [mm]")
axes[0, 1].set_title("Fig. 18 — CC and CCNN tracking error")
axes[0, 1].legend(fontsize=8)
for row, (kind, nerr, nu) in enumerate((("cc", 14, 15), ("ccnn", 16, 17)), start=1):
    fr = logs[kind].frame
    axes[row, 0].plot(*err_mm(kind), "C0-" if kind == "cc" else "C3-", lw=0.8)
    axes[row, 0].set_ylabel("y − y_d [mm]")
    axes[row, 0].set_title(f"Fig. {nerr} — {kind.upper()} tracking error")
    axes[row, 1].plot(fr["t"], fr["u"], "C0-", lw=0.7, label="u")
    axes[row, 1].plot(fr["t"], fr["uc"], "C3-", lw=0.7, alpha=0.6, label="uc")
    axes[row, 1].set_ylabel("command [V]")
    axes[row, 1].set_title(f"Fig. {nu} — {kind.upper()} control signal")
    axes[row, 1].legend(fontsize=8)
for ax in axes[-1]:
    ax.set_xlabel("time [s]")
fig.tight_layout()
plt.show()

# Fig. 19: the network's on-line estimate in the CCNN run vs the friction computed by Eq. 13
ccnn_log_path = logs["ccnn"].write(OUT / "ccnn_paper_run.csv")
computed = fn.make_patterns(fn.read_log(ccnn_log_path)).frame
fig, ax = plt.subplots(figsize=(9, 3.5))
ax.plot(computed["t"], computed["friction"], "C0-", lw=0.7, alpha=0.7,
        label="computed F_Ac (Eq. 13)")
ax.plot(f_nn["t"], f_nn["friction_estimate"], "C3-", lw=0.9, label="estimated F̂_A (network)")
ax.plot(f_nn["t"], f_nn["true_friction"], "k:", lw=1.0, label="true F_A")
ax.set_xlabel("time [s]")
ax.set_ylabel("friction [N]")
ax.set_title("Fig. 19 — estimated and computed friction (CCNN run)")
ax.legend(fontsize=8)
plt.show()

display(Markdown(metrics_table(metrics)))
cc_rms, nn_rms, or_rms = (metrics[k]["rms_error_m"] * 1e3 for k in ("cc", "ccnn", "oracle"))
print(f"CCNN removes {100 * (1 - nn_rms / cc_rms):.0f} % of the CC RMS error "
      f"({cc_rms:.3f} mm -> {nn_rms:.3f} mm); it is {nn_rms / or_rms:.2f} x the oracle "
      f"({or_rms:.3f} mm)")
""")

md(r"""
**Reading the numbers.** Without compensation (CC) the friction is an unmodelled disturbance in
Eq. 10: the error peaks when the piston accelerates and reverses (Coulomb jump, Stribeck hump)
and a steady-state offset remains on the plateaus, where stiction holds the piston a little
away from $y_d$ until the integral-free loop builds enough force. The control signals of CC and
CCNN look almost the same (Figs. 15 and 17, as in the paper) — the few hundred newtons of
friction are a small part of the valve command — yet the CCNN error is much smaller because the
feed-forward supplies that force *before* an error has to build up. At the default settings
expect CC ≈ 1.5 mm RMS, CCNN ≈ 0.06–0.07 mm and the oracle ≈ 0.06 mm: the network removes about
95 % of the error and comes within roughly 10 % of the best any friction compensation can do.
(The paper's Fig. 18 shows errors of a few mm on its real bench; the simulated rig has the same
structure, not the same numbers.)
""")

# --------------------------------------------------------------------------- 8. second exp.
md(r"""
## 8. Second experiment: λ = 30 s⁻¹ at ts = 0.5 ms (Fig. 20)

The paper raises the mechanical-loop bandwidth λ from 25 to 30 s⁻¹; the design rules it follows
require halving the sample period to 0.5 ms to keep the discrete pressure loop well damped.
$K_P$ and $K_D$ stay the same. `second_experiment(rig)` gives that rig,
`rig.with_gains(lambda_per_s=30.0, ts_s=5e-4)`; the same
network weights are reused (its inputs are physical quantities, so the sample period does not
matter to it).
""")

code(r"""
rig2 = second_experiment(rig)
comp2 = fn.run_comparison(rig2, estimator, settings)
print(f"lambda = {rig2.gains.lambda_per_s:g} 1/s, ts = {rig2.ts_s * 1e3:g} ms")

fig, ax = plt.subplots(figsize=(9, 3.5))
for c, style in ((comp, "C0-"), (comp2, "C3-")):
    g = c.rig.gains
    ax.plot(*err_mm("ccnn", c), style, lw=0.8,
            label=f"CCNN, λ = {g.lambda_per_s:g} 1/s, ts = {g.ts_s * 1e3:g} ms")
ax.set_xlabel("time [s]")
ax.set_ylabel("y − y_d [mm]")
ax.set_title("Fig. 20 — tracking error with λ = 25 and λ = 30")
ax.legend(fontsize=8)
plt.show()

display(Markdown(metrics_table(comp2.metrics)))
nn2 = comp2.metrics["ccnn"]["rms_error_m"] * 1e3
print(f"CCNN RMS: {nn_rms:.4f} mm (lambda 25) -> {nn2:.4f} mm (lambda 30), "
      f"ratio {nn2 / nn_rms:.2f}")
""")

md(r"""
As in the paper's Fig. 20, the higher gain tracks better. For a disturbance $\tilde F_A$ that
varies slowly, Eq. 10 gives $s \approx -\tilde F_A/K_D$ and $\tilde y \approx s/\lambda$, so
the residual error scales like $1/\lambda$: going from 25 to 30 s⁻¹ should cut it by roughly
$25/30 \approx 0.83$, a little more in practice because the faster sampling also reduces the
discretisation error.
""")

# --------------------------------------------------------------------------- 9. stability
md(r"""
## 9. Stability report (Eq. 14–22)

With the state $\rho = [\tilde y,\ \dot{\tilde y},\ \tilde p_\Delta]$ the paper's Lyapunov
function gives $\dot V \le -\rho^\top N_2\,\rho + \|\rho\|\,\bar F$ with

$$N_2 = \begin{bmatrix}\lambda^2 K_D & 0 & -\lambda A/2\\ 0 & K_D & -A/2\\
-\lambda A/2 & -A/2 & K_P\end{bmatrix},\qquad
\bar F = \sqrt{1+\lambda^2}\,\max|\tilde F_A|.$$

$N_2$ is positive definite iff $K_D K_P > 0.5\,A^2$ (Eq. 20); then $\dot V < 0$ whenever
$\|\rho\| > \bar F/\lambda_{\min}(N_2)$, i.e. every trajectory enters and stays in a residual set
whose radius is **proportional to the friction-estimate error bound**. The bound for CC is the
largest true friction seen in the CC run ($\hat F_A = 0$), for CCNN the largest
$|F_A - \hat F_A|$ seen in the CCNN run.
""")

code(r"""
bound_cc = float(np.max(np.abs(f_cc["true_friction"])))
bound_nn = float(np.max(np.abs(f_nn["true_friction"] - f_nn["friction_estimate"])))
reports = {}
for label, gains, bound in (("CC, λ = 25", rig.gains, bound_cc),
                            ("CCNN, λ = 25", rig.gains, bound_nn),
                            ("CCNN, λ = 30", rig2.gains, bound_nn)):
    rep = fn.stability_report(gains, friction_error_bound_N=bound)
    reports[label] = rep
    print(f"--- {label}\n{rep.format()}\n")
rows = ["| case | Eq. 20 holds | λmin(N2) | max abs F̃A [N] | residual radius |",
        "|---|---|---:|---:|---:|"]
rows += [f"| {k} | {r.condition_holds} | {r.lambda_min:.4g} | {r.friction_error_bound_N:.0f} | "
         f"{r.residual_radius:.4g} |" for k, r in reports.items()]
display(Markdown("\n".join(rows)))
""")

md(r"""
**What the numbers mean.** Eq. 20 holds with an enormous margin ($K_D K_P = 5.5\cdot10^6$
against $0.5A^2 \approx 3\cdot10^{-7}$ in the paper's mixed units): the cascade loop is stable for
these gains whatever the friction estimate, as long as its error is bounded. $\lambda_{\min}(N_2)$
is set by $K_P$ (the pressure direction of $\rho$), and $\rho$ mixes metres, metres per second
and pascals, so the radius is a conservative *guarantee*, not a prediction of the millimetre
errors measured above (read as a bound on $\tilde y$ alone it would allow metres). Its useful
message is relative: the radius scales with $\max|\tilde F_A|$, so the network shrinks the
guaranteed residual set by the ratio of the friction-error bounds (about 900 N → 75 N at the
default settings, a factor of about 12) — the same qualitative conclusion the simulations show.
With λ = 30 the radius grows slightly ($\bar F \propto \sqrt{1+\lambda^2}$ while
$\lambda_{\min}$ stays $K_P$): the Lyapunov bound is too coarse to show the better tracking of §8.
""")

# --------------------------------------------------------------------------- summary
md(r"""
## Summary

The last cell prints the headline numbers as one JSON line (`RESULT {...}`), which
`tests/test_notebook.py` parses after running this notebook at small settings.
""")

code(r"""
summary = {
    "cc_rms_mm": cc_rms,
    "ccnn_rms_mm": nn_rms,
    "oracle_rms_mm": or_rms,
    "ccnn_lambda30_rms_mm": nn2,
    "ccnn_over_cc": nn_rms / cc_rms,
    "ccnn_over_oracle": nn_rms / or_rms,
    "network_heldout_rms_true_N": result.holdout["rms_true_friction_N"],
    "baseline_heldout_rms_true_N": baseline_rms_true,
    "stop_reason": result.stop_reason,
    "iterations": result.iterations,
    "n_patterns": len(patterns),
    "stability_condition_holds": all(r.condition_holds for r in reports.values()),
    "python": sys.executable,
}
print("RESULT " + json.dumps(summary))
""")


def build() -> nbformat.NotebookNode:
    nb = new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    nb.metadata["language_info"] = {"name": "python"}
    for i, (kind, src) in enumerate(CELLS):
        cell = new_markdown_cell(src) if kind == "markdown" else new_code_cell(src)
        cell["id"] = f"cell-{i:02d}"
        if kind == "code" and src.startswith("# parameters"):
            cell.metadata["tags"] = ["parameters"]
        nb.cells.append(cell)
    nbformat.validate(nb)
    return nb


def main(argv: list[str]) -> int:
    out = Path(argv[1]) if len(argv) > 1 else DEFAULT_OUT
    out.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(build(), str(out))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
