"""The scikit-learn contract, checked on every estimator family: the four parametric baselines
(`frictionnet.estimators`) and the network (`frictionnet.network.NetworkRegressor`).

fit returns self and writes nothing; trailing-underscore attributes are absent before fit and
present after; score is R² (a perfect prediction gives 1.0, the mean 0.0, worse is lower);
rms_error is the RMS error [N]; predict before fit raises NotFittedError; fit leaves the
settings as given; an (n, k) array and a table of the same columns fit the same model.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pandas as pd
import pytest

from frictionnet.errors import NotFittedError
from frictionnet.estimators import (
    AsymmetricCoulombBaseline,
    CoulombViscousBaseline,
    LuGreStaticBaseline,
    StribeckBaseline,
    r2_score,
)


def _frame(n: int = 3000, seed: int = 0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-3
    v = 0.3 * np.sin(2 * np.pi * 0.7 * t) + 0.05 * np.sin(2 * np.pi * 3.1 * t)
    a = np.gradient(v, t)
    fr = (200 + 80 * np.exp(-(v / 0.02) ** 2)) * np.tanh(v / 1e-3) + 800 * v + 5
    fr = fr + rng.normal(0, 3.0, n)
    return pd.DataFrame({"t": t, "force": 20.0 * a + fr,
                         "velocity": v, "acceleration": a, "friction": fr})


def _network(**kw):
    pytest.importorskip("torch")
    from frictionnet.estimators import NetSpec
    from frictionnet.network import (
        LoggingConfig,
        NetworkRegressor,
        OptimizerConfig,
        StoppingConfig,
        TrainConfig,
    )

    optimizer = kw.pop("optimizer", "lm")
    return NetworkRegressor(NetSpec(inputs=("force", "velocity"), hidden=(4,)),
                            TrainConfig(optimizer=OptimizerConfig(name=optimizer),
                                        stopping=StoppingConfig(max_iterations=30),
                                        logging=LoggingConfig(progress_bar=False)))


FAMILIES = {
    "coulomb-viscous": lambda: CoulombViscousBaseline(),
    "coulomb-viscous-mass": lambda: CoulombViscousBaseline(estimate_mass=True, decimate=1),
    "asymmetric": lambda: AsymmetricCoulombBaseline(min_speed_m_per_s=0.001),
    "stribeck": lambda: StribeckBaseline(smooth_velocity_m_per_s=2e-3),
    "lugre-static": lambda: LuGreStaticBaseline(),
    "network-lm": lambda: _network(),
    "network-sgd": lambda: _network(optimizer="sgd"),
}


def _xy(est, frame: pd.DataFrame) -> tuple[pd.DataFrame, np.ndarray]:
    cols = list(getattr(est, "fit_inputs", est.inputs))
    target = getattr(est, "target", "friction")
    return frame[cols], frame[target].to_numpy()


def _fitted_names(est) -> set[str]:
    return {k for k in vars(est) if k.endswith("_") and not k.startswith("_")}


def _documented_attributes(cls) -> set[str]:
    """The fitted attributes the class and its bases document (numpydoc Attributes)."""
    names = set()
    for klass in cls.__mro__:
        doc = klass.__dict__.get("__doc__") or ""
        section = doc.split("Attributes\n", 1)[1] if "Attributes\n" in doc else ""
        section = re.split(r"\n\s*(Notes|Examples|See Also)\n", section)[0]
        for line in section.splitlines():
            m = re.match(r"\s{4}([a-z][a-z0-9_, ]*_)\s*:", line)
            if m:
                names |= {n.strip() for n in m.group(1).split(",")}
    return names


@pytest.mark.parametrize("name", list(FAMILIES))
def test_sklearn_contract(name, tmp_path, monkeypatch):
    frame = _frame()
    est = FAMILIES[name]()
    X, y = _xy(est, frame)
    settings = est.get_params()
    assert settings and set(settings) <= set(vars(est))           # stored under their names
    # before fit: no fitted attribute, and predict refuses with a clear message
    assert _fitted_names(est) == set()
    with pytest.raises(NotFittedError, match=r"not fitted yet: call fit\(X, y\) first"):
        est.predict(X)
    with pytest.raises(AttributeError):
        est.predict(X)                          # hasattr-style checks see it as absent too
    # fit: returns self, writes nothing, leaves the settings as given
    monkeypatch.chdir(tmp_path)
    assert est.fit(X, y) is est
    assert list(tmp_path.iterdir()) == []
    after = est.get_params()
    assert after.keys() == settings.keys()
    assert all(after[k] is settings[k] or after[k] == settings[k] for k in settings)
    documented = _documented_attributes(type(est))
    assert len(documented) >= 7, (type(est).__name__, documented)
    assert documented <= _fitted_names(est), documented - _fitted_names(est)
    # score is R²: 1 for a perfect prediction, lower when worse, the R² formula itself
    pred = est.predict(X)
    assert pred.shape == (len(frame),)
    assert est.score(X, pred) == 1.0
    worse = pred + np.random.default_rng(1).normal(0, np.std(y), len(y))
    assert est.score(X, worse) < est.score(X, y) < 1.0
    assert est.score(X, y) == pytest.approx(
        1 - np.sum((y - pred) ** 2) / np.sum((y - y.mean()) ** 2), rel=1e-12)
    assert est.rms_error(X, y) == pytest.approx(np.sqrt(np.mean((y - pred) ** 2)), rel=1e-12)
    assert est.score(X, y) > 0.9                   # these data are easy for every family
    # an (n, k) array in the order of the columns is the same X
    np.testing.assert_array_equal(est.predict(X.to_numpy()), pred)


def test_r2_of_the_mean_is_zero_and_of_the_truth_one():
    y = np.array([1.0, 4.0, -2.0, 7.0])
    assert r2_score(y, np.full_like(y, y.mean())) == 0.0
    assert r2_score(y, y) == 1.0
    assert r2_score(y, y[::-1]) < 0.0
    assert math.isnan(r2_score(np.ones(3), np.ones(3)))         # constant target
    assert math.isnan(r2_score([], []))


def test_array_and_table_fit_the_same_baseline():
    frame = _frame()
    a = StribeckBaseline().fit(frame[["velocity"]], frame["friction"])
    b = StribeckBaseline().fit(frame["velocity"].to_numpy()[:, None], frame["friction"])
    assert a.params_ == b.params_ and a.std_ == b.std_


def test_network_estimator_predicts_like_its_regressor():
    pytest.importorskip("torch")
    frame = _frame()
    reg = _network().fit(frame[["force", "velocity"]], frame["friction"])
    est = reg.estimator_                                      # the NumPy estimator
    X = frame[["force", "velocity"]]
    np.testing.assert_array_equal(est.predict(X), reg.predict(X))
    assert est.score(X, frame["friction"]) == reg.score(X, frame["friction"])
    assert est.rms_error(X, frame["friction"]) == reg.rms_error(X, frame["friction"])
