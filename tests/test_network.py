"""Torch network, closed-form gradient, data split, stopping rule, Lightning training path."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

torch = pytest.importorskip("torch")

from _helpers import synthetic_patterns  # noqa: E402

from frictionnet.estimators import NetSpec, NetworkEstimator  # noqa: E402
from frictionnet.network import (  # noqa: E402
    ComputeConfig,
    FrictionDataModule,
    FrictionNet,
    LoggingConfig,
    NetworkRegressor,
    Normaliser,
    OptimizerConfig,
    PaperStoppingRule,
    StoppingConfig,
    TrainConfig,
    train_network,
)
from frictionnet.network._model import (  # noqa: E402
    _augment,
    _ClosedFormWorkspace,
    _loss_and_grad,
)

QUIET = LoggingConfig(progress_bar=False, log_figures=False)


def _train(patterns, *, out_dir, **groups):
    return train_network(patterns, TrainConfig(**groups), out_dir=out_dir)


def _net64(seed: int = 3) -> FrictionNet:
    torch.manual_seed(seed)
    net = FrictionNet(Normaliser((100.0, 0.02), (4000.0, 0.6), -3.0, 450.0),
                      dtype=torch.float64)
    with torch.no_grad():
        net.hidden.normal_()
        net.output.normal_()
    return net


def test_torch_and_numpy_estimator_agree_float64():
    net = _net64()
    est = net.to_estimator({"x": 1})
    rng = np.random.default_rng(5)
    f, v = rng.uniform(-7000, 7000, 1000), rng.uniform(-0.7, 0.7, 1000)
    with torch.no_grad():
        t_out = net(torch.as_tensor(np.stack([f, v], axis=1))).numpy()
    np.testing.assert_allclose(est.estimate_array(f, v), t_out, rtol=0, atol=1e-12)
    scal = np.array([est.estimate(a, b) for a, b in zip(f[:100], v[:100], strict=True)])
    np.testing.assert_allclose(scal, t_out[:100], rtol=0, atol=1e-12)
    back = FrictionNet.from_estimator(est)
    with torch.no_grad():
        np.testing.assert_array_equal(back(torch.as_tensor(np.stack([f, v], 1))).numpy(), t_out)
    assert est.metadata == {"x": 1}


def test_buffers_are_registered_and_saved():
    net = _net64()
    sd = net.state_dict()
    assert set(sd) == {"weights", "input_offset", "input_scale", "output_offset",
                       "output_scale"}
    assert float(sd["output_scale"]) == 450.0 and sd["input_scale"].tolist() == [4000.0, 0.6]
    assert sum(p.numel() for p in net.parameters()) == 17


def test_closed_form_gradient_matches_autograd():
    net = _net64(seed=7)
    rng = np.random.default_rng(1)
    n = 257
    xn = rng.uniform(-1, 1, (2, n))
    y = torch.as_tensor(rng.uniform(-0.8, 0.8, n))
    out = net.normalised_forward(torch.as_tensor(xn.T))
    loss = torch.nn.functional.mse_loss(out, y)
    loss.backward()
    gh, go = torch.zeros(4, 3, dtype=torch.float64), torch.zeros(5, dtype=torch.float64)
    a, s = _loss_and_grad(net.hidden.detach(), net.output.detach(),
                          _augment(xn, torch.float64), y, 2.0 / n, gh, go)
    torch.testing.assert_close(gh, net.layer(0, net.weights.grad), rtol=1e-12, atol=1e-14)
    torch.testing.assert_close(go, net.layer(1, net.weights.grad).view(-1), rtol=1e-12,
                               atol=1e-14)
    assert float(s) / n == pytest.approx(float(loss.detach()), rel=1e-12)
    assert float(a) / n == pytest.approx(float((out - y).detach().abs().mean()), rel=1e-12)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
@pytest.mark.parametrize("activation", ["tanh", "linear"])
@pytest.mark.parametrize("width", [4, 6])
def test_preallocated_closed_form_step_is_bit_identical(dtype, activation, width):
    """The full-batch training loop's preallocated step = `_loss_and_grad`, bit for bit,
    over repeated calls (its buffers are reused and must not leak between calls)."""
    rng = np.random.default_rng(width)
    n = 3001
    xa = _augment(rng.uniform(-1, 1, (2, n)), dtype)
    y = torch.as_tensor(rng.uniform(-0.8, 0.8, n), dtype=dtype)
    ws = _ClosedFormWorkspace(width, xa, y, activation)
    for k in range(3):
        w = torch.as_tensor(rng.uniform(-1, 1, width * 4 + 1), dtype=dtype)
        hidden, output = w[:width * 3].view(width, 3), w[width * 3:]
        ref = [torch.zeros(width, 3, dtype=dtype), torch.zeros(width + 1, dtype=dtype)]
        got = [torch.full((width, 3), float("nan"), dtype=dtype),
               torch.full((width + 1,), float("nan"), dtype=dtype)]
        a0, s0 = _loss_and_grad(hidden, output, xa, y, 2.0 / n, *ref, activation)
        with torch.no_grad():
            a1, s1 = ws.step(hidden, output, 2.0 / n, *got)
        assert torch.equal(a0, a1) and torch.equal(s0, s1), k
        assert torch.equal(ref[0], got[0]) and torch.equal(ref[1], got[1]), k


def test_normaliser_output_can_represent_friction():
    rng = np.random.default_rng(0)
    fr = rng.uniform(-300, 500, 1000)
    nz = Normaliser.fit(rng.uniform(-2000, 6000, 1000), rng.uniform(-0.2, 0.6, 1000), fr)
    yn = (fr - nz.output_offset) / nz.output_scale
    assert np.max(np.abs(yn)) == pytest.approx(0.8, abs=1e-12)   # 1/1.25 head-room
    assert nz.output_offset == pytest.approx(0.5 * (fr.max() + fr.min()))
    assert nz.input_scale[1] == pytest.approx(0.5 * (0.6 + 0.2), abs=2e-3)


def test_datamodule_holds_out_last_time_block():
    df = synthetic_patterns(1000)
    dm = FrictionDataModule(df, validation_fraction=0.2)
    assert len(dm.val_frame) == 200 and len(dm.train_frame) == 800
    assert dm.val_frame["t"].min() > dm.train_frame["t"].max()
    np.testing.assert_array_equal(dm.val_frame["t"].to_numpy(), df["t"].to_numpy()[800:])
    # two logs joined one after the other, both starting at t = 0: file order is kept, so the
    # held-out block is the end of the second log, not a mix of both
    joined = pd.concat([df.iloc[:500], df.iloc[:500]], ignore_index=True)
    dj = FrictionDataModule(joined, validation_fraction=0.2)
    np.testing.assert_array_equal(dj.val_frame["t"].to_numpy(), df["t"].to_numpy()[300:500])
    # normalisation fitted on the training block only
    tr = df.iloc[:800]
    assert dm.normaliser.output_offset == pytest.approx(
        0.5 * (tr["friction"].max() + tr["friction"].min()))
    dm.setup("fit")
    xa, y = dm._train
    assert xa.shape == (3, 800) and y.shape == (800,) and bool(torch.all(xa[2] == 1))
    assert float(xa[:2].abs().max()) == pytest.approx(1.0, abs=1e-6)


def test_stopping_rule_record():
    rule = PaperStoppingRule(target_error=0.1, max_iterations=3)
    assert not rule.record(0.5) and not rule.record(0.2)
    assert rule.record(0.3) and rule.reason == "max_iterations" and rule.iterations == 3
    rule.reset()
    assert rule.record(0.05) and rule.reason == "target_error" and rule.history == [0.05]


def test_stops_by_target_on_easy_problem(tmp_path):
    df = synthetic_patterns(2000)
    res = _train(df, out_dir=tmp_path,
                 stopping=StoppingConfig(max_iterations=3000, target_error=0.05),
                 logging=LoggingConfig(progress_bar=False),
                 compute=ComputeConfig(iterations_per_step=50))
    assert res.stop_reason == "target_error"
    assert 1 < res.iterations < 3000
    assert res.final_train_error < 0.06
    meta = NetworkEstimator.load(res.weights_path).metadata
    assert meta["stop_reason"] == "target_error" and meta["iterations"] == res.iterations
    assert meta["lr"] == 0.5 and meta["momentum"] == 0.9 and meta["seed"] == 0
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(res.tensorboard_dir), size_guidance={"images": 0}).Reload()
    assert "val/friction" in acc.Tags()["images"]      # final validation ran after the stop
    assert acc.Scalars("val/total_output_error")[-1].step == res.iterations


def test_stops_by_iteration_limit_on_hard_problem(tmp_path):
    rng = np.random.default_rng(0)
    df = pd.DataFrame({"t": np.arange(1000) * 1e-3, "force": rng.normal(size=1000),
                       "velocity": rng.normal(size=1000), "friction": rng.normal(size=1000)})
    res = _train(df, out_dir=tmp_path,
                 stopping=StoppingConfig(max_iterations=137, target_error=1e-4),
                 logging=LoggingConfig(progress_bar=False),
                 compute=ComputeConfig(iterations_per_step=50))
    assert res.stop_reason == "max_iterations" and res.iterations == 137
    meta = NetworkEstimator.load(res.weights_path).metadata
    assert meta["stop_reason"] == "max_iterations" and meta["iterations"] == 137
    assert meta["final_train_error"] > 0.1          # white noise cannot be learned


def test_training_reduces_error_and_is_deterministic(tmp_path):
    df = synthetic_patterns(2000)
    kw = dict(stopping=StoppingConfig(max_iterations=300, target_error=0.0), logging=QUIET)
    a = _train(df, out_dir=tmp_path / "a", **kw)
    b = _train(df, out_dir=tmp_path / "b", **kw)
    assert a.estimator.flat_weights == b.estimator.flat_weights      # seeded + deterministic
    untrained = np.mean(np.abs(df["friction"] - df["friction"].mean())) / \
        a.estimator.output_scale
    assert a.final_train_error < 0.3 * untrained
    mini = _train(df, out_dir=tmp_path / "m", optimizer=OptimizerConfig(batch_size=256),
                  stopping=StoppingConfig(max_iterations=40, target_error=0.0), logging=QUIET)
    assert mini.iterations == 40 and mini.final_train_error < 0.5 * untrained


def test_chunked_lightning_matches_plain_loop(tmp_path):
    """One Lightning step = K iterations; the weights equal K separate SGD updates."""
    df = synthetic_patterns(1000)
    res = _train(df, out_dir=tmp_path,
                 optimizer=OptimizerConfig(lr=0.3, momentum=0.8, dtype="float64"),
                 stopping=StoppingConfig(max_iterations=25, target_error=0.0),
                 compute=ComputeConfig(iterations_per_step=10), logging=QUIET)
    import lightning as L

    dm = FrictionDataModule(df, dtype="float64")
    xa, y = dm.normalise(dm.train_frame)
    L.seed_everything(0, verbose=False)
    net = FrictionNet(dm.normaliser, dtype=torch.float64)
    opt = torch.optim.SGD(net.parameters(), lr=0.3, momentum=0.8)
    for _ in range(25):
        opt.zero_grad()
        torch.nn.functional.mse_loss(net.normalised_forward(xa[:2].T), y).backward()
        opt.step()
    np.testing.assert_allclose(res.estimator.layers[0], net.hidden.detach().numpy(), atol=1e-12)
    np.testing.assert_allclose(res.estimator.layers[1][0], net.output.detach().numpy(), atol=1e-12)


def test_outputs_written(tmp_path):
    df = synthetic_patterns(1500)
    res = _train(df, out_dir=tmp_path,
                 stopping=StoppingConfig(max_iterations=200, target_error=0.0),
                 logging=LoggingConfig(progress_bar=False, validate_every_iterations=100))
    assert res.weights_path == tmp_path / "weights.npz" and res.weights_path.is_file()
    assert res.curve_png.stat().st_size > 1000 and res.friction_png.stat().st_size > 1000
    assert res.checkpoint_path is not None and res.checkpoint_path.is_file()
    best = res.checkpoint_path.name                          # ModelCheckpoint sees the steps
    assert best in ("best-iter100.ckpt", "best-iter200.ckpt")
    ckpt = torch.load(res.checkpoint_path, weights_only=True)
    assert ckpt["global_step"] == int(best[9:12])             # one optimizer step per iteration
    assert torch.load(tmp_path / "checkpoints" / "last.ckpt",
                      weights_only=True)["global_step"] == 200
    events = list(res.tensorboard_dir.glob("events.out.tfevents.*"))
    assert events
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(res.tensorboard_dir), size_guidance={"images": 0}).Reload()
    tags = acc.Tags()
    assert {"train/total_output_error", "train/loss", "train/lr",
            "val/total_output_error"} <= set(tags["scalars"])
    assert "val/friction" in tags["images"]
    steps = [e.step for e in acc.Scalars("val/total_output_error")]
    assert steps == [100, 200]               # the step axis counts paper iterations
    summary = json.loads((tmp_path / "train_summary.json").read_text())
    assert summary["iterations"] == 200 and summary["stop_reason"] == "max_iterations"


def test_training_curve_log_labels_are_matplotlibs_in_plain_text():
    """The curve's log axis keeps matplotlib's ticks and labels, in Unicode instead of
    mathtext: 10⁻² for decades, 2×10⁻² between them on a short span."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from frictionnet.network._plots import curve_figure

    def labels(history):
        fig = curve_figure(history, [(len(history), history[-1])], 0.01)
        FigureCanvasAgg(fig).draw()
        ax = fig.axes[0]
        return ([t.get_text() for t in ax.get_yticklabels() if t.get_text()],
                [t.get_text() for t in ax.get_yticklabels(minor=True) if t.get_text()])

    major, minor = labels(np.geomspace(0.5, 2e-3, 100))
    assert major == ["10⁻³", "10⁻²", "10⁻¹", "10⁰"] and minor == []
    major, minor = labels(np.linspace(0.03, 0.021, 100))
    assert all("$" not in t for t in major + minor)
    assert {"2×10⁻²", "3×10⁻²"} <= set(major + minor)


# -- NetworkRegressor: the in-memory fit --------------------------------------------------
@pytest.mark.parametrize("optimizer,iterations", [("sgd", 150), ("lm", 20)])
def test_regressor_fit_equals_train_network_on_the_training_part(tmp_path, monkeypatch,
                                                                 optimizer, iterations):
    """fit(X, y) on the training part gives the network train_network gives (same weights,
    bit for bit), and writes nothing anywhere."""
    from frictionnet.selection import holdout_split

    df = synthetic_patterns(1200)
    cfg = TrainConfig(optimizer=OptimizerConfig(name=optimizer),
                      stopping=StoppingConfig(max_iterations=iterations, target_error=0.0),
                      logging=QUIET)
    res = train_network(df, cfg, out_dir=tmp_path / "run")
    train, held = holdout_split(df, cfg.validation.fraction)
    work = tmp_path / "cwd"
    work.mkdir()
    monkeypatch.chdir(work)
    reg = NetworkRegressor(config=cfg)
    assert reg.fit(train[["force", "velocity"]].to_numpy(), train["friction"]) is reg
    assert list(work.iterdir()) == []                        # nothing written
    assert reg.estimator_.flat_weights == res.estimator.flat_weights
    assert reg.n_iter_ == res.iterations and reg.n_train_ == len(train)
    assert reg.train_error_ == pytest.approx(res.final_train_error, rel=1e-12)
    # the scikit-learn calls agree with the held-out scores of train_network
    assert reg.rms_error(held, held["friction"]) == pytest.approx(
        res.holdout["rms_friction_N"], rel=1e-12)
    assert reg.score(held, held["friction"]) == pytest.approx(res.holdout["r2"], rel=1e-12)
    np.testing.assert_array_equal(reg.predict(held), res.estimator.estimate_array(held))


def test_regressor_restarts_refuses_bad_input_and_is_not_fitted_before_fit():
    from frictionnet.errors import InputError, NotFittedError
    from frictionnet.network import ValidationConfig

    df = synthetic_patterns(800)
    reg = NetworkRegressor(NetSpec(inputs=("velocity",), hidden=(3,)),
                           TrainConfig(optimizer=OptimizerConfig(name="lm"),
                                       stopping=StoppingConfig(max_iterations=8),
                                       validation=ValidationConfig(restarts=3)))
    with pytest.raises(NotFittedError, match="not fitted yet"):
        reg.predict(df)
    assert not hasattr(reg, "estimator_")
    reg.fit(df[["velocity"]], df["friction"])
    scores = [r["selection_score"] for r in reg.restarts_]
    assert reg.seed_ == int(np.argmin(scores)) and len(scores) == 3
    assert reg.n_train_ == 800 - round(0.2 * 800)           # the inner block is held out
    bad = df[["velocity"]].copy()
    bad.iloc[5, 0] = np.nan
    with pytest.raises(InputError, match="row 5 of 'velocity' is not finite"):
        NetworkRegressor(NetSpec(inputs=("velocity",))).fit(bad, df["friction"])
    with pytest.raises(InputError, match="X has no column 'force'"):
        NetworkRegressor().fit(df[["velocity"]], df["friction"])
