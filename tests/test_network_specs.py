"""Networks of any NetSpec: flat layout, gradients (closed form = autograd), optimizers,
restarts chosen by an inner validation block, honest metrics and the extrapolation warning."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

torch = pytest.importorskip("torch")

from frictionnet.data import data_warnings  # noqa: E402
from frictionnet.estimators import NetSpec, network_forward  # noqa: E402
from frictionnet.network import (  # noqa: E402
    FrictionNet,
    LoggingConfig,
    Normaliser,
    OptimizerConfig,
    StoppingConfig,
    TrainConfig,
    ValidationConfig,
    train_network,
)
from frictionnet.network._model import _augment, _loss_and_grad  # noqa: E402
from frictionnet.network._optimizers import _closed_form_jacobian  # noqa: E402
from frictionnet.selection import (  # noqa: E402
    blocked_folds,
    extrapolation_fraction,
    extrapolation_warning,
    holdout_split,
    inner_split,
)

QUIET = LoggingConfig(progress_bar=False, log_figures=False)

SPECS = [NetSpec(), NetSpec(hidden=(8,)), NetSpec(hidden=(8, 8)),
         NetSpec(inputs=("velocity",), hidden=(6,)),
         NetSpec(inputs=("velocity", "position"), hidden=(3, 5), output_activation="linear"),
         NetSpec(inputs=("force", "velocity", "position"), hidden=(1,))]


def _random_net(spec: NetSpec, seed: int = 0) -> FrictionNet:
    torch.manual_seed(seed)
    n = spec.n_inputs
    nz = Normaliser(tuple(np.linspace(-1, 1, n)), tuple(np.linspace(0.5, 2, n)), -3.0, 450.0)
    net = FrictionNet(nz, spec=spec, dtype=torch.float64)
    with torch.no_grad():
        net.weights.normal_()
    return net


@pytest.mark.parametrize("spec", SPECS, ids=lambda s: s.name)
def test_torch_forward_equals_netspec_forward(spec):
    """torch float64 forward vs the one NumPy/Python forward of the spec's flat vector."""
    net = _random_net(spec)
    flat = net.to_flat()
    assert flat.shape == (spec.n_flat,)
    rng = np.random.default_rng(1)
    x = rng.uniform(-3, 3, (300, spec.n_inputs))
    with torch.no_grad():
        t_out = net(torch.as_tensor(x)).numpy()
    buf = [0.0] * spec.buffer_size
    ref = np.array([network_forward(row, flat, spec.arch, buf) for row in x])
    np.testing.assert_allclose(t_out, ref, rtol=0, atol=1e-12)
    back = FrictionNet.from_flat(spec, flat)
    np.testing.assert_array_equal(back.to_flat(), flat)
    est = net.to_estimator({"k": 1})                   # the NumPy estimator of the same flat
    assert est.spec == spec and est.metadata == {"k": 1}
    named = {name: x[:, i] for i, name in enumerate(spec.inputs)}
    np.testing.assert_allclose(est.estimate_array(**named), t_out, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(FrictionNet.from_estimator(est).to_flat(), flat)


def test_paper_flat_layout_is_the_23_float_layout():
    """Hidden rows (w_force, w_velocity, bias) ×4, output (4 weights, bias), offsets, scales."""
    net = _random_net(NetSpec())
    flat = net.to_flat()
    assert flat.size == 23
    np.testing.assert_array_equal(flat[:12], net.hidden.detach().numpy().ravel())
    np.testing.assert_array_equal(flat[12:17], net.output.detach().numpy())
    np.testing.assert_array_equal(flat[17:19], [-1.0, 1.0])          # input offsets
    np.testing.assert_array_equal(flat[19:21], [0.5, 2.0])           # input scales
    assert (flat[21], flat[22]) == (-3.0, 450.0)


@pytest.mark.parametrize("width", [1, 4, 8])
@pytest.mark.parametrize("out_act", ["tanh", "linear"])
@pytest.mark.parametrize("inputs", [("force", "velocity"), ("velocity",)])
def test_closed_form_gradient_equals_autograd(width, out_act, inputs):
    spec = NetSpec(inputs=inputs, hidden=(width,), output_activation=out_act)
    net = _random_net(spec, seed=width)
    rng = np.random.default_rng(width)
    n = 211
    xn = rng.uniform(-1, 1, (spec.n_inputs, n))
    y = torch.as_tensor(rng.uniform(-0.8, 0.8, n))
    loss = torch.nn.functional.mse_loss(net.normalised_forward(torch.as_tensor(xn.T)), y)
    (g_auto,) = torch.autograd.grad(loss, net.weights)
    grad = torch.zeros(spec.n_layer_weights, dtype=torch.float64)
    a, s = _loss_and_grad(net.hidden.detach(), net.output.detach(), _augment(xn, torch.float64),
                          y, 2.0 / n, net.layer(0, grad), net.layer(1, grad).view(-1), out_act)
    np.testing.assert_allclose(grad.numpy(), g_auto.numpy(), rtol=0, atol=1e-10)
    assert float(s) / n == pytest.approx(float(loss.detach()), rel=1e-10)
    # the LM Jacobian's closed form equals torch.func.jacfwd
    xa = _augment(xn, torch.float64)
    w = net.weights.detach()
    jac = torch.func.jacfwd(lambda ww: net.normalised_forward(xa[:-1].T, ww))(w)
    np.testing.assert_allclose(_closed_form_jacobian(net, w, xa).numpy(), jac.numpy(),
                               rtol=0, atol=1e-10)


def _frame(n: int = 1200, seed: int = 0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-3
    v = 0.4 * np.sin(2 * np.pi * 0.7 * t) + 0.1 * np.sin(2 * np.pi * 2.3 * t)
    pos = np.cumsum(v) * 1e-3
    fr = 250 * np.tanh(v / 5e-3) + 900 * v + 40 * pos
    force = fr + 1500 * np.sin(2 * np.pi * 0.9 * t)
    return pd.DataFrame({"t": t, "force": force, "velocity": v, "position": pos,
                         "friction": fr + rng.normal(0, 3, n)})


def test_sgd_closed_form_and_autograd_paths_train_identically():
    """The Lightning SGD path with the closed form = the autograd path (float64)."""
    df = _frame()
    spec = NetSpec(hidden=(5,), output_activation="linear")
    kw = dict(stopping=StoppingConfig(max_iterations=30, target_error=0.0), logging=QUIET)
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        a = train_network(df, TrainConfig(optimizer=OptimizerConfig(dtype="float64", lr=0.2),
                                          **kw), spec=spec, out_dir=f"{tmp}/a")
        b = train_network(df, TrainConfig(optimizer=OptimizerConfig(
            dtype="float64", lr=0.2, gradient="autograd"), **kw), spec=spec, out_dir=f"{tmp}/b")
    assert a.estimator.metadata["gradient"] == "closed_form"
    assert b.estimator.metadata["gradient"] == "autograd"
    np.testing.assert_allclose(np.asarray(a.estimator.flat_weights),
                               np.asarray(b.estimator.flat_weights), rtol=0, atol=1e-10)


def test_two_hidden_layers_train_by_autograd(tmp_path):
    df = _frame()
    res = train_network(df, TrainConfig(stopping=StoppingConfig(max_iterations=300,
                                                                target_error=0.0),
                                        logging=QUIET),
                        spec=NetSpec(inputs=("velocity", "position"), hidden=(6, 6)),
                        out_dir=tmp_path)
    m = res.estimator.metadata
    assert m["gradient"] == "autograd" and m["spec"]["hidden"] == [6, 6]
    untrained = np.mean(np.abs(df["friction"] - df["friction"].mean())) / \
        m["normalisation"]["output_scale"]
    assert res.final_train_error < 0.5 * untrained
    assert (tmp_path / "weights.npz").is_file()


def test_train_config_validates_and_names_the_field():
    from frictionnet.errors import ParameterError

    for make, name in [(lambda: OptimizerConfig(name="adam"), "optimizer"),
                       (lambda: ValidationConfig(restarts=0), "restarts"),
                       (lambda: OptimizerConfig(lr=float("inf")), "lr"),
                       (lambda: StoppingConfig(max_iterations=0), "max_iterations"),
                       (lambda: OptimizerConfig(name="lm", batch_size=10), "optimizer"),
                       (lambda: TrainConfig(optimizer="lm"), "optimizer"),
                       (lambda: TrainConfig(seed=-1), "seed")]:
        with pytest.raises(ParameterError) as err:
            make()
        assert err.value.name == name
    lm = TrainConfig(optimizer=OptimizerConfig(name="lm"))
    assert TrainConfig().iterations == 10000 and lm.iterations == 150
    # groups are frozen; replace() edits a group by its fields
    assert lm.replace(stopping={"max_iterations": 7}, seed=3).iterations == 7
    assert lm.replace(seed=3).optimizer is lm.optimizer and lm.replace(seed=3).seed == 3
    d = lm.to_dict()
    assert d["optimizer"]["name"] == "lm" and d["stopping"]["max_iterations"] == 150


# ------------------------------------------------------------------ splits and warnings
def test_holdout_split_and_blocked_folds():
    df = _frame(1000)
    tr, ho = holdout_split(df, 0.2)
    assert len(tr) == 800 and len(ho) == 200 and ho["t"].min() > tr["t"].max()
    folds = blocked_folds(10, 3)
    assert [list(v) for _, v in folds] == [[0, 1, 2, 3], [4, 5, 6], [7, 8, 9]]
    assert all(sorted([*t, *v]) == list(range(10)) for t, v in folds)


def test_data_warnings():
    df = _frame()
    assert data_warnings(df) == []
    one = df.assign(velocity=np.abs(df["velocity"]) + 0.01)
    assert any(w.startswith("one-direction data") for w in data_warnings(one))
    stuck = df.assign(velocity=1e-5 * np.sin(np.arange(len(df))))
    assert data_warnings(stuck)[0].startswith("stick-only data")
    two = df.assign(velocity=np.where(np.arange(len(df)) % 2 == 0, 0.1, -0.1))
    assert any(w.startswith("too few distinct speed levels") for w in data_warnings(two))


# ------------------------------------------------------------------ simulated rig
@pytest.fixture(scope="module")
def sim_patterns(sim_patterns_20s):
    return sim_patterns_20s


def test_extrapolation_warning_force_split_vs_random_split(sim_patterns):
    """The extrapolation warning fires on a split by force range, not on a random-in-time split."""
    df = sim_patterns
    inputs = ["force", "velocity"]
    q = df["force"].quantile(0.8)
    by_force = extrapolation_fraction(df.loc[df["force"] < q, inputs],
                                      df.loc[df["force"] >= q, inputs])
    rng = np.random.default_rng(0)
    test = rng.random(len(df)) < 0.2
    random = extrapolation_fraction(df.loc[~test, inputs], df.loc[test, inputs])
    assert by_force > 0.95 and extrapolation_warning(by_force) is not None
    assert random < 0.01 and extrapolation_warning(random) is None
    assert "extrapolates on" in extrapolation_warning(by_force)


def test_train_reports_extrapolation_on_force_ordered_patterns(sim_patterns, tmp_path):
    ordered = sim_patterns.sort_values("force", kind="stable").reset_index(drop=True)
    cfg = TrainConfig(optimizer=OptimizerConfig(name="lm"),
                      stopping=StoppingConfig(max_iterations=10))
    res = train_network(ordered, cfg, out_dir=tmp_path)
    assert res.holdout["extrapolation_fraction"] > 0.95
    assert any("extrapolates on" in w for w in res.warnings)
    assert res.estimator.metadata["warnings"] == list(res.warnings)
    plain = train_network(sim_patterns, cfg, out_dir=tmp_path / "b")
    assert not any("extrapolates" in w for w in plain.warnings)
    h = plain.holdout
    held = holdout_split(sim_patterns)[1]
    f = held["friction"].to_numpy()
    assert h["relative_error"] == pytest.approx(h["rms_friction_N"] * np.sqrt(len(f))
                                                / np.linalg.norm(f), rel=1e-9)
    assert set(h) == {"rms_friction_N", "relative_error", "r2", "extrapolation_fraction",
                      "extrapolation_error_share", "extrapolation_distance",
                      "rms_true_friction_N"}


def test_lm_and_lbfgs_beat_sgd_at_the_same_time(sim_patterns, tmp_path):
    """On the held-out block (vs the true friction), LM and L-BFGS reach a lower error than
    the paper's SGD given the same training time."""
    lm = train_network(sim_patterns, TrainConfig(optimizer=OptimizerConfig(name="lm"),
                                                 logging=QUIET), out_dir=tmp_path / "l")
    lb = train_network(sim_patterns, TrainConfig(optimizer=OptimizerConfig(name="lbfgs"),
                                                 logging=QUIET), out_dir=tmp_path / "b")
    probe = train_network(sim_patterns, TrainConfig(
        stopping=StoppingConfig(max_iterations=300, target_error=0.0), logging=QUIET),
        out_dir=tmp_path / "p")
    per_iteration_s = probe.train_time_s / 300
    budget = max(lm.train_time_s, lb.train_time_s)
    sgd = train_network(sim_patterns, TrainConfig(
        stopping=StoppingConfig(max_iterations=max(1, int(budget / per_iteration_s))),
        logging=QUIET), out_dir=tmp_path / "s")
    err = {name: r.holdout["rms_true_friction_N"] for name, r in
           (("lm", lm), ("lbfgs", lb), ("sgd", sgd))}
    assert err["lm"] < err["sgd"] and err["lbfgs"] < err["sgd"], err
    assert lm.estimator.metadata["optimizer"] == "lm"


def test_restarts_choose_by_inner_validation_never_the_holdout(sim_patterns, tmp_path):
    """The held-out block's target is replaced by its mirror image, and the seeds (5–8) are
    ones where the best restart on that block is not the best on the inner rows: a selection
    that looked at it would pick another restart than the inner rows do."""
    train_part, held = holdout_split(sim_patterns)
    poisoned = pd.concat([train_part, held.assign(friction=-held["friction"])],
                         ignore_index=True)
    cfg = TrainConfig(optimizer=OptimizerConfig(name="lm"),
                      stopping=StoppingConfig(max_iterations=12),
                      validation=ValidationConfig(restarts=4), seed=5)
    res = train_network(poisoned, cfg, out_dir=tmp_path)
    m = res.estimator.metadata
    table = m["restarts"]
    inner = [r["selection_score"] for r in table]
    on_holdout = [r["holdout_rms_friction_N"] for r in table]
    assert m["selected_restart"] == int(np.argmin(inner))
    assert int(np.argmin(on_holdout)) != m["selected_restart"]        # the test has teeth
    assert "inner validation" in m["selection"] and "holdout_score_biased" not in m
    # the model was fitted on the training part minus the inner validation rows, which are
    # blocks spread across the whole training part (the same split compare uses)
    fit, val = inner_split(len(train_part), 0.2, inputs=train_part[["force", "velocity"]])
    assert m["n_train_patterns"] == len(fit) == len(train_part) - len(val)
    assert abs(len(val) - 0.2 * len(train_part)) <= 8
    t = train_part["t"].to_numpy()
    span = t[-1] - t[0]
    assert t[val].min() < t[0] + 0.1 * span and t[val].max() > t[-1] - 0.1 * span
    assert t[val].max() < held["t"].min()


def test_lm_trains_a_two_layer_net_with_the_jacfwd_jacobian(tmp_path):
    df = _frame()
    spec = NetSpec(inputs=("velocity", "position"), hidden=(3, 3))
    res = train_network(df, TrainConfig(optimizer=OptimizerConfig(name="lm"),
                                        stopping=StoppingConfig(max_iterations=40)),
                        spec=spec, out_dir=tmp_path)
    assert res.estimator.metadata["gradient"] == "jacobian"
    assert res.iterations > 5
    untrained = float(np.std(df["friction"]))
    assert res.holdout["rms_friction_N"] < 0.3 * untrained
