"""The automatic cut-off of `prepare` (SPEC §5): chosen on the friction target's spectrum,
checked against the truth of synthetic and simulated records, and loud when a bound decides.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from _synthlog import A_M2, M_KG, make_log, truth

from frictionnet.cli import main
from frictionnet.data import choose_cutoff, make_patterns, noise_floor_cutoff_hz, read_log

ROOT = Path(__file__).resolve().parents[1]


def _rms_vs_truth(p, t0: float = 0.3, t1: float = 3.7) -> float:
    f = p.frame
    m = ((f["t"] >= t0) & (f["t"] <= t1)).to_numpy()
    return float(np.sqrt(np.mean((f["friction"] - f["true_friction"]).to_numpy()[m] ** 2)))


def _synthetic(sy_m: float, sp_pa: float, *, n: int = 4000, seed: int = 1) -> pd.DataFrame:
    """The synthetic truth (tests/_synthlog.py) with position and pressure noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-3
    tr = truth(t)
    dp = tr["force"] / A_M2
    return pd.DataFrame({"t": t, "y": tr["y"] + rng.normal(0, sy_m, n),
                         "pa": 5e6 + 0.5 * dp + rng.normal(0, sp_pa, n),
                         "pb": 5e6 - 0.5 * dp + rng.normal(0, sp_pa, n),
                         "true_friction": tr["friction"]})


@pytest.fixture()
def log(tmp_path: Path):
    make_log(tmp_path / "log.csv")
    return read_log(tmp_path / "log.csv")


def test_default_choice_is_near_the_best_fixed_cutoff(log) -> None:
    best = min(_rms_vs_truth(make_patterns(log, params={"cutoff_hz": fc}))
               for fc in np.geomspace(5.0, 200.0, 24))
    default = make_patterns(log)
    # measured: 12.4 N at 84 Hz; best fixed 12.4 N (~90 Hz); the position noise floor alone
    # (the former default) gives 36 Hz and 19.0 N: it ignores the friction content above
    assert _rms_vs_truth(default) <= 1.05 * best
    old = noise_floor_cutoff_hz(log.frame["y"].to_numpy(), log.sample_period_s)
    assert _rms_vs_truth(make_patterns(log, params={"cutoff_hz": old})) > 1.3 * best
    md = default.metadata
    assert md["cutoff_source"] == "chosen from the data: friction-target spectrum"
    assert md["warnings"] == []
    c = md["cutoff_choice"]
    assert c["method"] == "friction-target spectrum" and c["at_bound"] is None
    lo, hi = c["floor_band_hz"]
    assert lo < md["params"]["cutoff_hz"] == c["cutoff_hz"] < hi
    assert c["search_hz"] == pytest.approx([4.0, 200.0])  # 4 × fs/nperseg, 0.2 fs
    # the candidates carry their scores; the floor band holds the lowest of them
    psd = {round(x["cutoff_hz"], 3): x["target_psd_N2_per_Hz"] for x in c["candidates"]}
    f_min = min(psd, key=psd.get)
    assert lo <= f_min <= hi and len(psd) > 20
    assert c["mass_kg"] == M_KG


def test_force_noise_moves_the_choice() -> None:
    # the same motion; the force (pressure) noise raises the friction target's floor, so the
    # band within 2× of it widens: its lower edge (where friction sinks into noise) drops
    quiet = choose_cutoff(*_force_position(_synthetic(5e-6, 2e3)), 1e-3, M_KG)
    noisy = choose_cutoff(*_force_position(_synthetic(5e-6, 1e5)), 1e-3, M_KG)
    assert noisy.floor_band_hz[0] < 0.8 * quiet.floor_band_hz[0]
    assert min(p for _, p in noisy.candidates) > 3 * min(p for _, p in quiet.candidates)
    # the position spectrum alone cannot see it: the same cut-off for both
    assert noise_floor_cutoff_hz(_synthetic(5e-6, 2e3)["y"].to_numpy(), 1e-3) == \
        noise_floor_cutoff_hz(_synthetic(5e-6, 1e5)["y"].to_numpy(), 1e-3)


def _force_position(frame: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    return A_M2 * (frame["pa"] - frame["pb"]).to_numpy(), frame["y"].to_numpy()


def test_measured_velocity_is_differentiated_once() -> None:
    frame = _synthetic(5e-6, 2e4)
    frame["v"] = truth(frame["t"].to_numpy())["v"] + np.random.default_rng(2).normal(
        0, 1e-3, len(frame))
    log = read_log(frame, columns={"v": "v"})
    default = make_patterns(log, mass_kg=M_KG, area_m2=A_M2)
    best = min(_rms_vs_truth(make_patterns(log, mass_kg=M_KG, area_m2=A_M2,
                                           params={"cutoff_hz": fc}))
               for fc in np.geomspace(5.0, 200.0, 24))
    assert _rms_vs_truth(default) <= 1.1 * best
    c = default.metadata["cutoff_choice"]
    assert c["at_bound"] == "upper" and c["cutoff_hz"] == c["floor_band_hz"][0]


def _prepare_one_warning(tmp_path: Path, frame: pd.DataFrame, capsys) -> dict:
    log = tmp_path / "log.csv"
    frame.to_csv(log, index=False)
    out = tmp_path / "p.csv"
    assert main(["prepare", str(log), "--out", str(out), "--mass", str(M_KG), "--area",
                 str(A_M2), "--no-plot"]) == 0
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("warning: ") and "Traceback" not in err
    assert str(log) in lines[0]
    md = json.loads(out.with_suffix(".json").read_text())
    assert md["warnings"] and md["warnings"][0] in lines[0]
    return md


def test_noise_free_record_warns_that_the_upper_bound_decided(tmp_path: Path, capsys) -> None:
    md = _prepare_one_warning(tmp_path, _synthetic(0.0, 0.0), capsys)
    c = md["cutoff_choice"]
    assert c["at_bound"] == "upper" and c["method"] == "floor band's lower end"
    assert c["floor_band_hz"][1] == pytest.approx(200.0)   # 0.2·fs
    assert md["params"]["cutoff_hz"] == c["floor_band_hz"][0] > 100
    assert "set --cutoff-hz" in c["reason"]


def test_pure_noise_record_warns_that_the_lower_bound_decided(tmp_path: Path, capsys) -> None:
    rng = np.random.default_rng(1)
    n = 4000
    frame = pd.DataFrame({"t": np.arange(n) * 1e-3, "y": rng.normal(0, 5e-6, n),
                          "pa": 5e6 + rng.normal(0, 2e4, n), "pb": 5e6 + rng.normal(0, 2e4, n)})
    md = _prepare_one_warning(tmp_path, frame, capsys)
    c = md["cutoff_choice"]
    assert c["at_bound"] == "lower" and c["method"] == "bound"
    assert md["params"]["cutoff_hz"] == pytest.approx(4.0)  # 4 × the resolution, 1 kHz/1000
    assert "noise dominates" in c["reason"]


def test_explicit_cutoff_is_recorded_as_an_option(log) -> None:
    md = make_patterns(log, params={"cutoff_hz": 40.0}).metadata
    assert md["cutoff_source"] == "option" and md["cutoff_choice"] is None


def _script():
    spec = importlib.util.spec_from_file_location("cutoff_choice",
                                                  ROOT / "scripts" / "cutoff_choice.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.slow
@pytest.mark.parametrize("record", ["excitation, 2 kHz", "excitation, 5 kHz",
                                    "one-way move, 1 kHz", "one-way move, 2 kHz"])
def test_simulated_records_within_1_2_of_the_best_fixed_cutoff(record: str) -> None:
    """On simulated records sampled at 2 and 5 kHz and on a short one-direction move
    (accelerate, then decelerate: 1.6 s), the default friction target is within 1.2× the RMS
    error (against the simulator's true friction) of the best fixed cut-off chosen with the
    truth (measured 1.014–1.056; scripts/cutoff_choice.py prints the table).
    """
    mod = _script()
    log = mod.simulated_records(quick=True, names=[record])[record]
    row = mod.evaluate(record, read_log(log), kw={}, truth=True)
    assert row["new_ratio"] <= 1.2, row
    assert row["warnings"] == []


@pytest.mark.parametrize(("n", "nperseg"), [(40_000, 8192), (300_000, 8192), (777, 193)])
def test_welch_spectra_are_scipys_welch_and_csd_value_for_value(n, nperseg):
    from scipy.signal import csd, welch

    from frictionnet.data._cutoff import _detrend_linear, _welch_spectra

    rng = np.random.default_rng(n)
    x1, x2 = np.cumsum(rng.normal(size=n)), rng.normal(size=n)
    kw = {"fs": 1000.0, "nperseg": nperseg, "detrend": _detrend_linear}
    f, p11 = welch(x1, **kw)
    expected = (f, p11, welch(x2, **kw)[1], csd(x1, x2, **kw)[1])
    for got, want in zip(_welch_spectra(x1, x2, 1000.0, nperseg), expected, strict=True):
        assert got.dtype == want.dtype
        np.testing.assert_array_equal(got, want)
