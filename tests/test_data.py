"""frictionnet.data: logs → patterns (docs/SPEC.md §5, §8) on synthetic logs with known truth."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from _synthlog import A_M2, M_KG, make_log, truth

from frictionnet.cli import main
from frictionnet.data import (
    differentiator_names,
    get_differentiator,
    make_patterns,
    prepare,
    read_log,
    read_patterns,
    register_differentiator,
)
from frictionnet.errors import InputError


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


@pytest.fixture(scope="module")
def log_csv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("log") / "LOG.csv"
    make_log(path)
    return path


@pytest.mark.parametrize("method", ["savgol", "butter-central"])
def test_friction_target_matches_known_friction(log_csv: Path, method: str) -> None:
    p = make_patterns(read_log(log_csv), method=method)
    f = p.frame
    tr = truth(f["t"].to_numpy())
    rng_f = np.ptp(tr["friction"])
    err_f = _rms(f["friction"] - tr["friction"]) / rng_f
    err_v = _rms(f["velocity"] - tr["v"]) / np.ptp(tr["v"])
    err_a = _rms(f["acceleration"] - tr["a"]) / np.ptp(tr["a"])
    # savgol 1.3 %, butter-central 0.7 % (the filters round the tanh corners of the friction)
    assert err_f < 0.02
    assert err_v < 0.001  # ≤ 0.05 %
    assert err_a < 0.05  # butter-central at 100 Hz lets acceleration noise through: 3.6 %
    # e1 = A·(pa − pb), filtered: compare with the truth force
    assert _rms(f["force"] - tr["force"]) / np.ptp(tr["force"]) < 0.02
    np.testing.assert_allclose(f["friction"], f["force"] - M_KG * f["acceleration"], rtol=0,
                               atol=1e-9)


def test_noise_free_log_is_nearly_exact(tmp_path: Path) -> None:
    path = tmp_path / "clean.csv"
    make_log(path, n=3000, noise=False)
    f = make_patterns(read_log(path), method="savgol", params={"window": 21, "polyorder": 4}
                      ).frame
    tr = truth(f["t"].to_numpy())
    # a smooth signal is a local polynomial: Savitzky–Golay is exact to high order
    assert np.max(np.abs(f["velocity"] - tr["v"])) < 1e-6
    assert np.max(np.abs(f["acceleration"] - tr["a"])) < 2e-3


def test_metadata_records_settings(log_csv: Path) -> None:
    p = make_patterns(read_log(log_csv), method="savgol", params={"window": 31})
    md = p.metadata
    assert md["method"] == "savgol"
    assert md["params"] == {"window": 31, "polyorder": 3}
    assert md["mass_kg"] == M_KG and md["area_m2"] == A_M2
    assert md["mass_source"].startswith("log metadata")
    assert md["rows_dropped_edges"] == 30 and md["edge_samples_each_end"] == 15
    assert md["n_patterns"] == 4000 - 30 == len(p)
    assert md["columns_mapping"]["y"] == "y" and md["units"]["pa"] == "Pa"
    assert list(p.frame.columns) == ["t", "force", "velocity", "acceleration", "friction",
                                     "position", "true_friction", "true_v"]


def test_mass_and_area_options_and_no_silent_default(tmp_path: Path) -> None:
    path = tmp_path / "nometa.csv"
    make_log(path, n=600, sidecar=False)
    log = read_log(path)
    with pytest.raises(InputError, match=r"nometa.csv: no moving mass.*--mass.*--estimate-mass"):
        make_patterns(log)
    with pytest.raises(InputError, match=r"no piston area.*--area.*--area-a"):
        make_patterns(log, mass_kg=M_KG)
    # (a fixed cut-off: the automatic one is chosen on force − M·ÿ, so it moves with M, A)
    fixed = {"cutoff_hz": 30.0}
    p = make_patterns(log, mass_kg=M_KG, area_m2=A_M2, params=fixed)
    assert p.metadata["mass_source"] == "option" and p.metadata["area_source"] == "option"
    q = make_patterns(log, mass_kg=10.0, area_m2=2 * A_M2, params=fixed)
    assert q.metadata["mass_source"] == "option"
    np.testing.assert_allclose(q.frame["force"], 2 * p.frame["force"], rtol=1e-12)
    np.testing.assert_allclose(q.frame["friction"],
                               q.frame["force"] - 10.0 * q.frame["acceleration"], atol=1e-9)


def test_units_and_mapping_convert_to_si(tmp_path: Path, log_csv: Path) -> None:
    ref = read_log(log_csv).frame
    other = pd.DataFrame({"time_ms": ref["t"] * 1e3, "pos_mm": ref["y"] * 1e3,
                          "pA_bar": ref["pa"] / 1e5, "pB_psi": ref["pb"] / 6894.757293168361})
    path = tmp_path / "foreign.csv"
    other.to_csv(path, index=False, float_format="%.15g")
    log = read_log(path, columns={"t": "time_ms", "y": "pos_mm", "pa": "pA_bar", "pb": "pB_psi"},
                   units={"t": "ms", "y": "mm", "pa": "bar", "pb": "psi"})
    for c in ("t", "y", "pa", "pb"):
        np.testing.assert_allclose(log.frame[c], ref[c], rtol=1e-13)
    assert log.info["units"] == {"t": "ms", "y": "mm", "pa": "bar", "pb": "psi"}
    assert log.sample_period_s == pytest.approx(1e-3, rel=1e-9)


def test_micrometre_and_kilonewton_units(tmp_path: Path) -> None:
    t = np.arange(500) * 1e-3
    df = pd.DataFrame({"t": t, "pos": 1e6 * 0.01 * np.sin(t), "F": 0.5 * np.cos(t)})
    path = tmp_path / "um.csv"
    df.to_csv(path, index=False)
    log = read_log(path, columns={"y": "pos", "force": "F"}, units={"y": "µm", "force": "kN"})
    assert log.input_kind == "force"
    np.testing.assert_allclose(log.frame["y"], 0.01 * np.sin(t), rtol=1e-12)
    np.testing.assert_allclose(log.frame["force"], 500 * np.cos(t), rtol=1e-12)


def test_drop_invalid_counts_rows(tmp_path: Path) -> None:
    path = tmp_path / "holes.csv"
    make_log(path, n=1000)
    lines = path.read_text().splitlines()
    for k in (10, 20, 30):  # data rows → file lines 11, 21, 31
        parts = lines[k].split(",")
        parts[2] = "nan" if k != 20 else "inf"
        lines[k] = ",".join(parts)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match=r"line 11: column 'pa'"):
        read_log(path)
    log = read_log(path, drop_invalid=True, resample=True)
    assert log.info["rows_dropped_invalid"] == 3
    assert log.info["resampled"]["rows_after"] == 1000  # gaps filled back on the 1 ms grid
    p = make_patterns(log)
    assert p.metadata["rows_dropped_invalid"] == 3


def test_resample_irregular_log(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.8e-3, 1.2e-3, 3000))
    tr = truth(t)
    df = pd.DataFrame({"t": t, "y": tr["y"], "force": tr["force"]})
    path = tmp_path / "irregular.csv"
    df.to_csv(path, index=False, float_format="%.15g")
    with pytest.raises(InputError, match="irregular sampling"):
        read_log(path)
    log = read_log(path, resample=True)
    dt = np.diff(log.frame["t"])
    np.testing.assert_allclose(dt, dt[0], rtol=1e-9)
    np.testing.assert_allclose(log.frame["y"], truth(log.frame["t"].to_numpy())["y"], atol=1e-8)


def test_decimation(log_csv: Path) -> None:
    log = read_log(log_csv)
    fixed = {"cutoff_hz": 36.0}  # (the velocity bound below is for this filter)
    p1 = make_patterns(log, params=fixed)
    p5 = make_patterns(log, decimate=5, params=fixed)
    assert len(p5) == -(-len(p1) // 5) - 20  # 10 decimated samples dropped at each end
    np.testing.assert_array_equal(p5.frame["t"], p1.frame["t"].to_numpy()[::5][10:-10])
    assert p5.metadata["sample_period_s"] == pytest.approx(5e-3)
    tr = truth(p5.frame["t"].to_numpy())
    err = _rms(p5.frame["friction"] - tr["friction"]) / np.ptp(tr["friction"])
    assert err < 1.02 * _rms(p1.frame["friction"] - truth(p1.frame["t"].to_numpy())["friction"]
                             ) / np.ptp(tr["friction"])
    assert _rms(p5.frame["velocity"] - tr["v"]) / np.ptp(tr["v"]) < 2e-4  # unity DC gain


def test_registry_accepts_a_new_method(log_csv: Path) -> None:
    from dataclasses import asdict, dataclass

    @register_differentiator("test-gradient")
    @dataclass(frozen=True)
    class _Grad:
        edge: int = 3

        def params(self) -> dict:
            return asdict(self)

        def edge_samples(self, sample_period_s: float) -> int:
            return self.edge

        def differentiate(self, y, dt):
            v = np.gradient(y, dt)
            return y, v, np.gradient(v, dt)

        def smooth(self, x, dt):
            return x

    assert "test-gradient" in differentiator_names()
    p = make_patterns(read_log(log_csv), method="test-gradient", params={"edge": 7})
    assert p.metadata["params"] == {"edge": 7} and len(p) == 4000 - 14
    with pytest.raises(InputError, match="unknown method"):
        get_differentiator("nope")


def test_patterns_csv_is_plain_and_lossless(tmp_path: Path, log_csv: Path) -> None:
    """The patterns CSV: a plain header line, each value the shortest text that reads back
    to the same float64 (Python's repr), so the file is the patterns, bit for bit."""
    p = prepare(log_csv, tmp_path / "P.csv")
    lines = (tmp_path / "P.csv").read_text().splitlines()
    assert lines[0] == ",".join(p.frame.columns)
    row = p.frame.iloc[10].to_numpy()
    assert [float(x) for x in lines[11].split(",")] == list(row)
    assert all(len(x) <= len(repr(float(v))) for x, v in zip(lines[11].split(","), row,
                                                              strict=True))
    back = pd.read_csv(tmp_path / "P.csv").to_numpy()
    assert np.array_equal(back, p.frame.to_numpy())


def test_prepare_writes_patterns_json_and_figure(tmp_path: Path, log_csv: Path) -> None:
    out = tmp_path / "out" / "PATTERNS.csv"
    assert main(["prepare", str(log_csv), "--out", str(out), "--method", "savgol",
                 "--window", "31"]) == 0
    png = out.with_suffix(".png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    md = json.loads(out.with_suffix(".json").read_text())
    assert md["params"]["window"] == 31 and md["source_log"] == str(log_csv)
    p = read_patterns(out)
    direct = make_patterns(read_log(log_csv), method="savgol", params={"window": 31}).frame
    np.testing.assert_array_equal(p.frame.to_numpy(), direct.to_numpy())  # lossless CSV
    assert p.mass_kg == M_KG
    assert sorted(x.name for x in out.parent.iterdir()) == ["PATTERNS.csv", "PATTERNS.json",
                                                            "PATTERNS.png"]


def test_prepare_api_custom_plot_path(tmp_path: Path, log_csv: Path) -> None:
    prepare(log_csv, tmp_path / "p.csv", plot_path=tmp_path / "fig" / "f.png",
            method="butter-central", params={"cutoff_hz": 40.0, "edge": 60})
    assert (tmp_path / "fig" / "f.png").stat().st_size > 10_000
    assert read_patterns(tmp_path / "p.csv").metadata["params"] == {
        "cutoff_hz": 40.0, "order": 4, "edge": 60}


def test_patterns_figure_envelope_keeps_every_bins_extremes():
    from frictionnet.data._plot import _envelope

    rng = np.random.default_rng(4)
    y = np.cumsum(rng.normal(size=40_001))
    i = _envelope(y, bins=100)
    assert i.size <= 2 * 100 + 4 and np.all(np.diff(i) > 0)     # fewer points, in time order
    assert i[0] == 0 and i[-1] == y.size - 1
    k = -(-y.size // 100)                                       # samples per bin
    for start in range(0, y.size, k):                           # each bin's extremes are kept
        run = y[start:start + k]
        assert start + int(np.argmin(run)) in i and start + int(np.argmax(run)) in i
    np.testing.assert_array_equal(_envelope(y[:150], bins=100), np.arange(150))
