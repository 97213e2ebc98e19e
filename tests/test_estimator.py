"""NumPy network estimator: Eq. 12 with Table 1, any NetSpec, the weights file, validation
of tampered files, the estimator protocol's call forms.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from frictionnet.errors import InputError
from frictionnet.estimators import (
    TABLE1,
    FrictionEstimator,
    NetSpec,
    NetworkEstimator,
    OracleEstimator,
    load_estimator,
    network_forward,
)

SPECS = {
    "paper": NetSpec(),
    "fv-8": NetSpec(hidden=(8,)),
    "8-8": NetSpec(hidden=(8, 8)),
    "velocity-6": NetSpec(inputs=("velocity",), hidden=(6,)),
    "velocity-position-5": NetSpec(inputs=("velocity", "position"), hidden=(5,)),
    "4x64-looped": NetSpec(hidden=(64, 64, 64, 64)),   # beyond the unrolled size
}
_SCALES = {"force": 3000.0, "velocity": 0.5, "position": 0.3}
_RANGES = {"force": 6000.0, "velocity": 0.6, "position": 0.35}


def _random_estimator(seed: int = 1, spec: NetSpec | None = None) -> NetworkEstimator:
    spec = NetSpec() if spec is None else spec
    rng = np.random.default_rng(seed)
    if spec.is_paper:
        return NetworkEstimator(layers=[rng.normal(size=(4, 3)), rng.normal(size=(1, 5))],
                                input_offset=np.array([120.0, 0.01]),
                                input_scale=np.array([3000.0, 0.5]),
                                output_offset=5.0, output_scale=420.0,
                                metadata={"stop_reason": "target_error", "iterations": 17})
    layers = [rng.normal(size=(n_cur, n_prev + 1)) * (2.0 / np.sqrt(n_prev + 1))
              for _, n_prev, n_cur in spec.layer_slices()]   # trained-net magnitudes
    return NetworkEstimator(spec=spec, layers=layers,
                            input_offset=rng.normal(size=spec.n_inputs) * 0.01,
                            input_scale=np.array([_SCALES[n] for n in spec.inputs]),
                            output_offset=5.0, output_scale=420.0,
                            metadata={"stop_reason": "target_error", "iterations": 17})


def _inputs(spec: NetSpec, n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(-1, 1, (n, spec.n_inputs)) * np.array([_RANGES[k] for k in spec.inputs])


def test_import_loads_numpy_only():
    code = ("import sys, frictionnet.estimators as e, frictionnet.control;"
            "e.NetworkEstimator, e.load_estimator, e.StribeckBaseline, e.export_weights;"
            "import frictionnet.bench._estimator;"
            "print(sorted(m for m in ('torch', 'lightning', 'pandas', 'scipy', 'numba',"
            " 'matplotlib') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]"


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
    assert TABLE1.spec == NetSpec() and TABLE1.inputs == ("force", "velocity")


def test_table1_custom_scales():
    est = NetworkEstimator.table1(input_scale=(1000.0, 1.0), output_scale=100.0)
    x1, x2 = 0.5, 0.2
    assert est.estimate(500.0, 0.2) == pytest.approx(
        100.0 / 400.0 * TABLE1.estimate(x1 * 7657.6, x2 * 0.7), rel=1e-12)


def test_paper_flat_layout_is_the_23_float_layout():
    est = _random_estimator()
    w = est.flat_weights
    assert isinstance(w, tuple) and len(w) == 23 and all(type(v) is float for v in w)
    assert w[:12] == tuple(est.layers[0].ravel()) and w[12:17] == tuple(est.layers[1][0])
    assert w[17:] == (120.0, 0.01, 3000.0, 0.5, 5.0, 420.0)
    assert est.arch == (0, 0, 2, 4, 1) and est.input_codes == (0, 1)
    assert [lay.shape for lay in est.layers] == [(4, 3), (1, 5)]
    with pytest.raises(ValueError):
        est.layers[0][0, 0] = 1.0          # read-only


@pytest.mark.parametrize("name", list(SPECS))
def test_estimate_is_network_forward_and_array_agrees(name):
    spec = SPECS[name]
    est = _random_estimator(seed=3, spec=spec)
    x = _inputs(spec, 300)
    buf = [0.0] * spec.buffer_size
    ref = np.array([network_forward(list(row), est.flat_weights, spec.arch, buf) for row in x])
    vec = np.array([est.estimate_vector(list(row)) for row in x])
    # every measurement passed by name; the ones the net does not read are ignored
    named = np.array([est.estimate_inputs(**{"force": 1.0, "velocity": 2.0, "position": 3.0,
                                             **dict(zip(spec.inputs, row, strict=True))})
                      for row in x])
    assert np.array_equal(vec, ref) and np.array_equal(named, ref)     # bit-identical
    cols = {k: x[:, i] for i, k in enumerate(spec.inputs)}
    np.testing.assert_allclose(est.estimate_array(**cols), ref, rtol=0, atol=1e-12)
    frame = pd.DataFrame({**cols, "t": np.arange(len(x)), "friction": 0.0})
    np.testing.assert_allclose(est.estimate_array(frame), ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(est.estimate_array(cols), ref, rtol=0, atol=1e-12)
    if "position" not in spec.inputs:      # the paper's two-argument call
        f = x[:, spec.inputs.index("force")] if "force" in spec.inputs else np.zeros(len(x))
        v = x[:, spec.inputs.index("velocity")]
        pair = np.array([est.estimate(float(a), float(b)) for a, b in zip(f, v, strict=True)])
        assert np.array_equal(pair, ref)
        np.testing.assert_allclose(est.estimate_array(f, v), ref, rtol=0, atol=1e-12)
    else:
        with pytest.raises(InputError, match="estimate_inputs"):
            est.estimate(1.0, 0.1)
    assert est.estimate_array(**{k: c.reshape(30, 10) for k, c in cols.items()}).shape \
        == (30, 10)
    assert np.all(np.abs(ref - 5.0) < 420.0)    # tanh output bounded by offset ± scale
    assert isinstance(est, FrictionEstimator)


def test_estimate_array_refuses_missing_inputs():
    est = _random_estimator(spec=SPECS["velocity-position-5"])
    with pytest.raises(InputError, match="missing input"):
        est.estimate_array(velocity=np.zeros(3))
    with pytest.raises(InputError, match="missing input column"):
        est.estimate_array(pd.DataFrame({"velocity": [0.0]}))
    with pytest.raises(InputError, match="unknown input"):
        est.estimate_array(velocity=[0.0], position=[0.0], pressure=[1.0])


@pytest.mark.parametrize("name", ["paper", "8-8", "velocity-6"])
@pytest.mark.parametrize("suffix", [".npz", ".json"])
def test_weights_file_roundtrip(tmp_path, name, suffix):
    est = _random_estimator(spec=SPECS[name])
    path = est.save(tmp_path / f"w{suffix}")
    back = NetworkEstimator.load(path)
    assert back.spec == est.spec
    assert back.flat_weights == est.flat_weights       # exact, float64 all the way
    assert back.metadata == est.metadata
    assert load_estimator(path).flat_weights == est.flat_weights
    assert [p.name for p in tmp_path.iterdir()] == [f"w{suffix}"]   # no temp files left


def test_npz_layout(tmp_path):
    est = _random_estimator(spec=SPECS["8-8"])
    path = est.save(tmp_path / "w.npz")
    with np.load(path, allow_pickle=False) as npz:
        assert sorted(npz.files) == sorted(["format_version", "spec", "layer0_weight",
                                            "layer1_weight", "layer2_weight", "input_offset",
                                            "input_scale", "output_offset", "output_scale",
                                            "metadata"])
        assert int(npz["format_version"]) == 2
        assert json.loads(str(npz["spec"])) == {"inputs": ["force", "velocity"],
                                                "hidden": [8, 8], "activation": "tanh",
                                                "output_activation": "tanh"}
        assert npz["layer0_weight"].shape == (8, 3) and npz["layer1_weight"].shape == (8, 9)
        assert npz["layer2_weight"].shape == (1, 9)
        flat = np.concatenate([npz[f"layer{k}_weight"].ravel() for k in range(3)]
                              + [npz["input_offset"], npz["input_scale"],
                                 npz["output_offset"][None], npz["output_scale"][None]])
        assert tuple(flat.tolist()) == est.flat_weights
        assert json.loads(str(npz["metadata"]))["iterations"] == 17


def _write_npz(path: Path, arrays: dict) -> Path:
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)
    return path


def test_only_the_current_format_version_loads(tmp_path):
    est = _random_estimator()
    for version in (1, 3):
        d = est.to_dict()
        d["format_version"] = version
        (tmp_path / "w.json").write_text(json.dumps(d))
        with pytest.raises(InputError, match=f"unsupported version {version}"):
            load_estimator(tmp_path / "w.json")


def _arrays(spec: NetSpec | None = None) -> dict:
    est = _random_estimator(spec=spec or SPECS["8-8"])
    d = {k: np.asarray(v, dtype=float) for k, v in est._arrays().items()}
    d.update(format_version=np.array(2), spec=np.array(json.dumps(est.spec.to_dict())),
             metadata=np.array(json.dumps({"a": 1})))
    return d


def _tampered(kind: str, tmp_path: Path) -> tuple[Path, str]:
    """A bad weights file and a fragment its error message must contain."""
    a = _arrays(NetSpec())          # the paper's 2-4-1: layer0 (4, 3), layer1 (1, 5)
    b = _arrays()
    p = tmp_path / "bad.npz"
    if kind == "shape":
        a["layer0_weight"] = np.zeros((3, 4))
        return _write_npz(p, a), "'layer0_weight': expected shape (4, 3)"
    if kind == "v2-shape":
        b["layer1_weight"] = np.zeros((8, 8))
        return _write_npz(p, b), "'layer1_weight': expected shape (8, 9)"
    if kind == "nan":
        a["layer1_weight"] = np.array([[1.0, np.nan, 0.0, 0.0, 0.0]])
        return _write_npz(p, a), "'layer1_weight': contains NaN"
    if kind == "inf":
        a["input_offset"] = np.array([np.inf, 0.0])
        return _write_npz(p, a), "'input_offset': contains NaN"
    if kind == "huge-value":
        b["layer0_weight"] = b["layer0_weight"] * 0 + 1e300
        return _write_npz(p, b), "'layer0_weight': value 1e+300 exceeds"
    if kind == "object":
        a["layer0_weight"] = np.array([[1, "x", None]] * 4, dtype=object)
        with open(p, "wb") as fh:
            np.savez(fh, **a)      # numpy pickles the object array
        return p, "'layer0_weight': object array refused"
    if kind == "missing":
        del a["input_scale"]
        return _write_npz(p, a), "missing key 'input_scale'"
    if kind == "missing-spec":
        del b["spec"]
        return _write_npz(p, b), "missing key 'spec'"
    if kind == "bad-spec":
        b["spec"] = np.array(json.dumps({"inputs": ["pressure"], "hidden": [4]}))
        return _write_npz(p, b), "key 'spec': inputs: unknown input 'pressure'"
    if kind == "version":
        a["format_version"] = np.array(3)
        return _write_npz(p, a), "unsupported version 3"
    if kind == "scale":
        a["output_scale"] = np.array(-1.0)
        return _write_npz(p, a), "'output_scale': scales must be > 0"
    if kind == "metadata":
        a["metadata"] = np.array("{not json")
        return _write_npz(p, a), "'metadata': invalid JSON"
    if kind == "string-array":
        a["layer1_weight"] = np.array([["1", "2", "3", "4", "5"]])
        return _write_npz(p, a), "'layer1_weight': expected a numeric array"
    if kind == "complex":
        b["input_scale"] = b["input_scale"].astype(complex)
        return _write_npz(p, b), "'input_scale': expected a numeric array, got dtype complex"
    if kind == "bool":
        b["output_offset"] = np.array(True)
        return _write_npz(p, b), "'output_offset': expected a numeric array, got dtype bool"
    if kind == "longdouble":
        b["output_scale"] = np.array(1.0, dtype=np.longdouble)
        return _write_npz(p, b), "'output_scale': dtype float128 too wide"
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
        return p, "not a valid JSON"
    if kind == "json-shape":
        p = tmp_path / "bad.json"
        d = _random_estimator().to_dict()
        d["layer1_weight"] = [[1.0, 2.0]]
        p.write_text(json.dumps(d))
        return p, "'layer1_weight': expected shape (1, 5)"
    raise AssertionError(kind)


BAD_KINDS = ["shape", "v2-shape", "nan", "inf", "huge-value", "object", "missing",
             "missing-spec", "bad-spec", "version", "scale", "metadata", "string-array",
             "complex", "bool", "longdouble", "truncated", "garbage", "json-garbage",
             "json-shape"]


@pytest.mark.parametrize("kind", BAD_KINDS)
def test_tampered_file_refused_by_api(tmp_path, kind):
    path, fragment = _tampered(kind, tmp_path)
    for loader in (NetworkEstimator.load, load_estimator):
        with pytest.raises(InputError) as info:
            loader(path)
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
    with pytest.raises(InputError, match="missing key 'format_version'"):
        NetworkEstimator.load(p)
    with pytest.raises(InputError, match="file not found"):
        NetworkEstimator.load(tmp_path / "nope.npz")
    with pytest.raises(InputError, match="unsupported weights file suffix"):
        _random_estimator().save(tmp_path / "w.txt")


# -- hostile files: sizes are checked before anything is read ---------------------------

def _npy_header(descr: str, shape: tuple[int, ...]) -> bytes:
    import io

    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": descr, "fortran_order": False,
                                               "shape": shape})
    return buf.getvalue()


def _hostile(kind: str, tmp_path: Path) -> tuple[Path, str | None]:
    """A hostile .npz and the message fragment (None: it must load, ignoring the junk)."""
    p = tmp_path / f"{kind}.npz"
    good = _arrays()
    _write_npz(p, good)
    if kind == "huge-header":      # input_offset claims 10^12 float64 (8 TB)
        arrays = {k: v for k, v in good.items() if k != "input_offset"}
        _write_npz(p, arrays)
        with zipfile.ZipFile(p, "a") as z:
            z.writestr("input_offset.npy", _npy_header("<f8", (10**12,)) + b"\0" * 64)
        return p, "'input_offset': expected shape (2,), got (1000000000000,)"
    if kind == "huge-string":      # metadata claims a 40 MB string
        arrays = {k: v for k, v in good.items() if k != "metadata"}
        _write_npz(p, arrays)
        with zipfile.ZipFile(p, "a") as z:
            z.writestr("metadata.npy", _npy_header("<U10000000", ()) + b"\0" * 64)
        return p, "'metadata': dtype <U10000000 too wide"
    if kind in ("zip-bomb-extra", "zip-bomb-known"):   # 100 MB of compressed zeros
        name = "junk.npy" if kind == "zip-bomb-extra" else "metadata.npy"
        arrays = good if kind == "zip-bomb-extra" else {k: v for k, v in good.items()
                                                        if k != "metadata"}
        _write_npz(p, arrays)
        with zipfile.ZipFile(p, "a", compression=zipfile.ZIP_DEFLATED) as z, \
                z.open(name, "w", force_zip64=True) as fh:
            chunk = b"\0" * 2**20
            for _ in range(100):
                fh.write(chunk)
        assert p.stat().st_size < 2**20        # a small file …
        return p, None if kind == "zip-bomb-extra" else "'metadata': 104857600 bytes"
    if kind == "bomb-behind-header":  # a valid small header, then megabytes of junk
        arrays = {k: v for k, v in good.items() if k != "input_scale"}
        _write_npz(p, arrays)
        with zipfile.ZipFile(p, "a", compression=zipfile.ZIP_DEFLATED) as z, \
                z.open("input_scale.npy", "w") as fh:
            fh.write(_npy_header("<f8", (2,)) + np.array([1.0, 2.0]).tobytes())
            fh.write(b"\x01" * 6 * 2**20)
        return p, None
    if kind == "many-members":
        with zipfile.ZipFile(p, "a") as z:
            for i in range(200):
                z.writestr(f"x{i}.npy", b"")
        return p, "archive entries"
    if kind == "extra-keys":
        arrays = dict(good)
        arrays["pickled"] = np.array([object()], dtype=object)
        arrays["hidden"] = np.zeros((4, 3))
        with open(p, "wb") as fh:
            np.savez(fh, **arrays)
        return p, None
    if kind == "wrong-dtype-header":
        arrays = {k: v for k, v in good.items() if k != "output_scale"}
        _write_npz(p, arrays)
        with zipfile.ZipFile(p, "a") as z:
            z.writestr("output_scale.npy", _npy_header("|O", ()) + b"\0" * 16)
        return p, "'output_scale': object array refused"
    raise AssertionError(kind)


HOSTILE = ["huge-header", "huge-string", "zip-bomb-extra", "zip-bomb-known",
           "bomb-behind-header", "many-members", "extra-keys", "wrong-dtype-header"]


@pytest.mark.parametrize("kind", HOSTILE)
def test_hostile_npz(tmp_path, kind):
    path, fragment = _hostile(kind, tmp_path)
    if fragment is None:
        est = NetworkEstimator.load(path)
        assert est.spec == SPECS["8-8"]
        return
    with pytest.raises(InputError) as info:
        NetworkEstimator.load(path)
    msg = str(info.value)
    assert str(path) in msg and fragment in msg and "\n" not in msg


def test_loading_hostile_files_grows_memory_by_under_100_mb(tmp_path):
    paths = [str(_hostile(kind, tmp_path)[0]) for kind in HOSTILE]
    big = tmp_path / "big.npz"
    _random_estimator(spec=NetSpec(hidden=(256, 256, 256, 256))).save(big)
    paths.append(str(big))
    # Linux carries ru_maxrss across fork + exec (the child starts at pytest's peak), so the
    # child's own high-water mark VmHWM is measured too; both must grow by < 100 MB.
    code = f"""
import resource, sys
from frictionnet.estimators import NetworkEstimator
from frictionnet.errors import InputError
NetworkEstimator.table1()
assert not any(m in sys.modules for m in ('torch', 'pandas', 'scipy', 'numba'))
def peak_kb():
    try:  # this process's own high-water mark (ru_maxrss may carry the parent's peak)
        with open('/proc/self/status') as fh:
            return max(int(line.split()[1]) for line in fh if line.startswith('VmHWM'))
    except (OSError, ValueError):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
base = peak_kb(), resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
for p in {paths!r}:
    try:
        NetworkEstimator.load(p)
    except InputError:
        pass
print((peak_kb() - base[0]) / 1024.0,
      (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - base[1]) / 1024.0)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120)
    grown_mb, grown_maxrss_mb = (float(v) for v in out.stdout.split())
    assert grown_mb < 100.0 and grown_maxrss_mb < 100.0, (grown_mb, grown_maxrss_mb)
    print(f"memory growth loading {len(paths)} hostile/large files: VmHWM {grown_mb:.1f} MB, "
          f"ru_maxrss {grown_maxrss_mb:.1f} MB")


def test_json_too_large_refused(tmp_path):
    p = tmp_path / "big.json"
    p.write_text('{"format": "frictionnet-weights", "pad": "' + "x" * (9 * 2**20) + '"}')
    with pytest.raises(InputError, match="larger than 8 MiB"):
        NetworkEstimator.load(p)


# -- protocol, oracle ---------------------------------------------------------------

def test_oracle_lives_in_estimators_and_control_reexports_it():
    import frictionnet
    import frictionnet.control as control

    assert control.OracleEstimator is OracleEstimator is frictionnet.OracleEstimator
    assert control.FrictionEstimator is FrictionEstimator
    est = OracleEstimator()
    est.observe_truth(12.5)
    assert est.inputs == () and est.estimate(1.0, 2.0) == 12.5
    assert est.estimate_inputs(velocity=3.0) == 12.5 and est.estimate_vector(()) == 12.5
    assert isinstance(est, FrictionEstimator)
