"""NumPy estimator: Eq. 12 with Table 1, file formats, validation of tampered files."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from frictionnet.errors import InputError
from frictionnet.estimator import TABLE1, NetworkEstimator


def _random_estimator(seed: int = 1) -> NetworkEstimator:
    rng = np.random.default_rng(seed)
    return NetworkEstimator(hidden=rng.normal(size=(4, 3)), output=rng.normal(size=5),
                            input_offset=np.array([120.0, 0.01]),
                            input_scale=np.array([3000.0, 0.5]),
                            output_offset=5.0, output_scale=420.0,
                            metadata={"stop_reason": "target_error", "iterations": 17})


def test_import_does_not_import_torch():
    code = ("import sys, frictionnet.estimator, frictionnet.export, frictionnet.bench._estimator;"
            "print('torch' in sys.modules, 'lightning' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["False", "False"]


def test_table1_eq12_hand_computed():
    # Eq. 12 written out by hand with the Table 1 weights and the documented default scales
    # (force / 7657.6 N, velocity / 0.7 m/s, output × 400 N).
    force, vel = 1500.0, 0.12
    x1 = force / (7.6576e-4 * 10e6)
    x2 = vel / 0.7
    h1 = math.tanh(2.090 * x1 + 0.6337 * x2 + 2.326)
    h2 = math.tanh(-0.038 * x1 + 3.712 * x2 - 0.067)
    h3 = math.tanh(-3.085 * x1 - 0.942 * x2 + 3.561)
    h4 = math.tanh(0.675 * x1 + 3.048 * x2 - 0.198)
    expected = 400.0 * math.tanh(1.093 * h1 - 0.872 * h2 - 1.812 * h3 + 1.099 * h4 + 0.872)
    assert TABLE1.estimate(force, vel) == pytest.approx(expected, abs=1e-12)
    assert TABLE1.estimate_array(np.array([force]), np.array([vel]))[0] == pytest.approx(
        expected, abs=1e-10)
    # at zero input every hidden node outputs tanh(bias)
    at_zero = 400.0 * math.tanh(1.093 * math.tanh(2.326) - 0.872 * math.tanh(-0.067)
                                - 1.812 * math.tanh(3.561) + 1.099 * math.tanh(-0.198) + 0.872)
    assert TABLE1.estimate(0.0, 0.0) == pytest.approx(at_zero, abs=1e-12)
    # by hand with 4-digit tanh values: 400·tanh(1.07232 + 0.05834 − 1.80908 − 0.21480 + 0.872)
    assert at_zero == pytest.approx(400.0 * math.tanh(-0.02122), abs=0.02)   # ≈ −8.49 N


def test_table1_custom_scales():
    est = NetworkEstimator.table1(input_scale=(1000.0, 1.0), output_scale=100.0)
    x1, x2 = 0.5, 0.2
    assert est.estimate(500.0, 0.2) == pytest.approx(
        100.0 / 400.0 * TABLE1.estimate(x1 * 7657.6, x2 * 0.7), rel=1e-12)


def test_flat_weights_and_scalar_vs_array():
    est = _random_estimator()
    w = est.flat_weights
    assert isinstance(w, tuple) and len(w) == 23 and all(type(v) is float for v in w)
    assert w[:12] == tuple(est.hidden.ravel()) and w[12:17] == tuple(est.output)
    assert w[17:] == (120.0, 0.01, 3000.0, 0.5, 5.0, 420.0)
    rng = np.random.default_rng(0)
    f, v = rng.uniform(-5000, 5000, 200), rng.uniform(-0.6, 0.6, 200)
    arr = est.estimate_array(f, v)
    scal = np.array([est.estimate(a, b) for a, b in zip(f, v, strict=True)])
    assert type(est.estimate(1.0, 0.1)) is float
    np.testing.assert_allclose(arr, scal, rtol=0, atol=1e-11)
    assert np.all(np.abs(arr - 5.0) < 420.0)    # tanh output bounded by offset ± scale
    assert est.estimate_array(f.reshape(20, 10), v.reshape(20, 10)).shape == (20, 10)


@pytest.mark.parametrize("suffix", [".npz", ".json"])
def test_save_load_roundtrip(tmp_path, suffix):
    est = _random_estimator()
    path = est.save(tmp_path / f"w{suffix}")
    back = NetworkEstimator.load(path)
    assert back.flat_weights == est.flat_weights       # exact, float64 all the way
    assert back.metadata == est.metadata
    assert [p.name for p in tmp_path.iterdir()] == [f"w{suffix}"]   # no temp files left


def test_npz_layout_matches_spec(tmp_path):
    path = _random_estimator().save(tmp_path / "w.npz")
    with np.load(path, allow_pickle=False) as npz:
        assert sorted(npz.files) == sorted(["hidden", "output", "input_offset", "input_scale",
                                            "output_offset", "output_scale", "format_version",
                                            "metadata"])
        assert npz["hidden"].shape == (4, 3) and npz["output"].shape == (5,)
        assert int(npz["format_version"]) == 1
        assert json.loads(str(npz["metadata"]))["iterations"] == 17


def _good_arrays() -> dict:
    est = _random_estimator()
    return {"hidden": est.hidden, "output": est.output, "input_offset": est.input_offset,
            "input_scale": est.input_scale, "output_offset": np.array(5.0),
            "output_scale": np.array(420.0), "format_version": np.array(1),
            "metadata": np.array(json.dumps({"a": 1}))}


def _write_npz(path: Path, arrays: dict) -> Path:
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)
    return path


def _tampered(kind: str, tmp_path: Path) -> tuple[Path, str]:
    """A bad weights file and a fragment its error message must contain."""
    a = _good_arrays()
    p = tmp_path / "bad.npz"
    if kind == "shape":
        a["hidden"] = np.zeros((3, 4))
        return _write_npz(p, a), "'hidden': expected shape (4, 3)"
    if kind == "nan":
        a["output"] = np.array([1.0, np.nan, 0.0, 0.0, 0.0])
        return _write_npz(p, a), "'output': contains NaN"
    if kind == "inf":
        a["input_offset"] = np.array([np.inf, 0.0])
        return _write_npz(p, a), "'input_offset': contains NaN"
    if kind == "object":
        a["hidden"] = np.array([[1, "x", None]] * 4, dtype=object)
        with open(p, "wb") as fh:
            np.savez(fh, **a)      # numpy pickles the object array
        return p, "'hidden': object array refused"
    if kind == "missing":
        del a["input_scale"]
        return _write_npz(p, a), "missing key 'input_scale'"
    if kind == "version":
        a["format_version"] = np.array(2)
        return _write_npz(p, a), "unsupported version 2"
    if kind == "scale":
        a["output_scale"] = np.array(-1.0)
        return _write_npz(p, a), "'output_scale': scales must be > 0"
    if kind == "metadata":
        a["metadata"] = np.array("{not json")
        return _write_npz(p, a), "'metadata': invalid JSON"
    if kind == "string-array":
        a["output"] = np.array(["1", "2", "3", "4", "5"])
        return _write_npz(p, a), "'output': expected a numeric array"
    if kind == "truncated":
        good = _write_npz(tmp_path / "good.npz", a)
        p.write_bytes(good.read_bytes()[:200])
        good.unlink()
        return p, "not a valid .npz weights file"
    if kind == "garbage":
        p.write_bytes(b"\x00garbage" * 50)
        return p, "not a valid .npz weights file"
    if kind == "json-garbage":
        p = tmp_path / "bad.json"
        p.write_text("{\"hidden\": [1, 2")
        return p, "not a valid JSON weights file"
    if kind == "json-shape":
        p = tmp_path / "bad.json"
        d = _random_estimator().to_dict()
        d["output"] = [1.0, 2.0]
        p.write_text(json.dumps(d))
        return p, "'output': expected shape (5,)"
    raise AssertionError(kind)


BAD_KINDS = ["shape", "nan", "inf", "object", "missing", "version", "scale", "metadata",
             "string-array", "truncated", "garbage", "json-garbage", "json-shape"]


@pytest.mark.parametrize("kind", BAD_KINDS)
def test_tampered_file_refused_by_api(tmp_path, kind):
    path, fragment = _tampered(kind, tmp_path)
    with pytest.raises(InputError) as info:
        NetworkEstimator.load(path)
    msg = str(info.value)
    assert str(path) in msg and fragment in msg and "\n" not in msg


def test_object_array_never_unpickled(tmp_path, monkeypatch):
    path, _ = _tampered("object", tmp_path)
    import pickle

    def boom(*args, **kwargs):
        raise AssertionError("unpickled")

    monkeypatch.setattr(pickle, "loads", boom)
    monkeypatch.setattr(pickle, "load", boom)
    with pytest.raises(InputError):
        NetworkEstimator.load(path)


def test_zip_without_arrays_and_missing_file(tmp_path):
    p = tmp_path / "empty.npz"
    with zipfile.ZipFile(p, "w") as z:
        z.writestr("readme.txt", "hi")
    with pytest.raises(InputError, match="missing key 'hidden'"):
        NetworkEstimator.load(p)
    with pytest.raises(InputError, match="file not found"):
        NetworkEstimator.load(tmp_path / "nope.npz")
    with pytest.raises(InputError, match="unsupported weights file suffix"):
        _random_estimator().save(tmp_path / "w.txt")
