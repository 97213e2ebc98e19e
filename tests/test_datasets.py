"""The EMPS record in the repo: package data, `frictionnet datasets path emps`, and
the published inverse-model table reproduced with prepare's defaults (no method flags)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from frictionnet.cli import main
from frictionnet.datasets import DATASETS, dataset_path, emps
from frictionnet.errors import InputError

# the EMPS benchmark's published identification (SPEC §7)
PUBLISHED = {"mass_kg": 95.1089, "viscous_Ns_per_m": 203.5034, "coulomb_N": 20.3935,
             "offset_N": -3.1648}
PUBLISHED_REL_ERROR_PERCENT = 4.0834
MAP = ["--column", "t=t_s", "--column", "y=qm_m", "--column", "force=force_N"]


def test_emps_is_package_data_and_in_the_clone() -> None:
    path = emps()
    assert path.is_file() and path.name == "DATA_EMPS.csv"
    assert path.read_text().splitlines()[0] == "t_s,qm_m,qg_m,vir_V,force_N"
    assert len(path.read_text().splitlines()) == 24842  # header + 24841 samples
    clone = Path(__file__).resolve().parents[1] / "datasets" / "emps" / "DATA_EMPS.csv"
    assert clone.is_file() and clone.samefile(path)
    readme = (path.parent / "README.md").read_text()
    for needle in ("Janot", "Gautier", "Brunot", "2019", "95.1089", "203.5034", "20.3935",
                   "3.1648", "4.0834", "Licence"):
        assert needle in readme
    assert dataset_path("emps") == path and "emps" in DATASETS
    with pytest.raises(InputError, match="unknown"):
        dataset_path("nope")


def test_datasets_cli(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["datasets", "path", "emps"]) == 0
    assert Path(capsys.readouterr().out.strip()) == emps()
    assert main(["datasets", "list"]) == 0
    assert capsys.readouterr().out.startswith("emps: ")


@pytest.fixture(scope="module")
def emps_default_patterns(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("emps") / "emps.csv"
    assert main(["prepare", str(emps()), "--out", str(out), *MAP, "--mass", "95.1089",
                 "--no-plot"]) == 0
    return out


def test_defaults_record_the_chosen_cutoff(emps_default_patterns: Path) -> None:
    md = json.loads(emps_default_patterns.with_suffix(".json").read_text())
    assert md["method"] == "butter-central"
    assert md["cutoff_source"].startswith("chosen from the data")
    # the noise floor of qm's spectrum: ~81 Hz (the benchmark's recipe uses 100 Hz)
    assert 40 < md["params"]["cutoff_hz"] < 150
    assert md["mass_kg"] == 95.1089 and md["mass_source"] == "option"
    assert "area_m2" not in md  # a force log: no area recorded


def test_emps_table_with_default_prepare(emps_default_patterns: Path, tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    fit = tmp_path / "fit.json"
    assert main(["fit-baseline", str(emps_default_patterns), "--estimate-mass",
                 "--decimate", "10", "--json", str(fit)]) == 0
    d = json.loads(fit.read_text())
    # measured: M 95.114, Fv 203.37, Fc 20.409, offset −3.170 N, 4.039 %
    for key, value in PUBLISHED.items():
        assert d[key] == pytest.approx(value, rel=0.01), key
    assert abs(d["relative_error_percent"] - PUBLISHED_REL_ERROR_PERCENT) < 0.3


def test_emps_estimated_mass_at_prepare(tmp_path: Path) -> None:
    out = tmp_path / "emps.csv"
    assert main(["prepare", str(emps()), "--out", str(out), *MAP, "--estimate-mass",
                 "--no-plot"]) == 0
    md = json.loads(out.with_suffix(".json").read_text())
    assert md["mass_kg"] == pytest.approx(PUBLISHED["mass_kg"], rel=0.01)
    assert 0 < md["mass_std_kg"] < 0.5
    fit = tmp_path / "fit.json"
    assert main(["fit-baseline", str(out), "--decimate", "10", "--json", str(fit)]) == 0
    d = json.loads(fit.read_text())
    for key in ("viscous_Ns_per_m", "coulomb_N", "offset_N"):
        assert d[key] == pytest.approx(PUBLISHED[key], rel=0.01), key


def test_emps_without_mass_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                      ) -> None:
    assert main(["prepare", str(emps()), "--out", str(tmp_path / "e.csv"), *MAP]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "DATA_EMPS.csv: no moving mass" in err
