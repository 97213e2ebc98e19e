"""Rig file (TOML): round trip, the paper preset, and every bad form exits 2 naming the key."""

from __future__ import annotations

import dataclasses
import re

import pytest

from frictionnet.cli import main
from frictionnet.control import CascadeGains
from frictionnet.errors import InputError
from frictionnet.params import CylinderParams, ValveParams
from frictionnet.rig import (
    LuGreFriction,
    Provenance,
    RigConfig,
    SensorParams,
    StribeckFriction,
    load_rig,
    paper_rig,
    save_rig,
)


@pytest.fixture()
def paper_file(tmp_path):
    path = tmp_path / "rig.toml"
    assert main(["rig", "init", "--out", str(path)]) == 0
    return path


def test_paper_rig_is_every_default():
    rig = paper_rig()
    assert rig.cylinder == CylinderParams() and rig.valve == ValveParams()
    assert rig.friction == LuGreFriction() and rig.sensors == SensorParams()
    assert rig.gains == CascadeGains() and rig.delay_samples == 0
    assert rig.controller_cylinder is None and rig.provenance is None
    assert rig.cylinder.mass_kg == 20.66 and rig.valve.cd_V == 0.9


def test_init_load_save_is_byte_identical(paper_file, tmp_path):
    rig = load_rig(paper_file)
    assert rig == paper_rig()
    again = save_rig(rig, tmp_path / "again.toml")
    assert again.read_bytes() == paper_file.read_bytes()
    text = paper_file.read_text()
    # commented: a comment line right above every key
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if re.match(r"^[a-z_A-Z]+ = ", line) and not line.startswith("format_version"):
            assert lines[i - 1].startswith("# "), line
    assert "# Moving mass M [kg].\nmass_kg = 20.66\n" in text
    assert "[cylinder]" in text and "[controller]" in text and 'model = "lugre"' in text


def test_round_trip_of_a_non_default_rig(tmp_path):
    rig = RigConfig(
        cylinder=CylinderParams(mass_kg=26.0, bulk_modulus_Pa=1.1e9, valve_gain=5.9e-8),
        valve=ValveParams(ce_V=-0.7, cd_V=0.6, spool_order=2,
                          spool_bandwidth_rad_per_s=600.0, spool_damping=0.7),
        friction=StribeckFriction(coulomb_N=200.0, static_N=300.0),
        sensors=SensorParams(velocity_filter_rad_per_s=400.0, pressure_filter_rad_per_s=None),
        gains=CascadeGains(lambda_per_s=30.0, ts_s=5e-4),
        delay_samples=1,
        controller_cylinder=CylinderParams(mass_kg=20.66),
        controller_valve=ValveParams(ce_V=-0.5, cd_V=0.9, spool_order=2,
                                     spool_bandwidth_rad_per_s=600.0, spool_damping=0.7),
        provenance=Provenance(identified=("cylinder.mass_kg", "valve.ce_V"),
                              assumed=("cylinder.volume_m3",), source="log.csv",
                              std={"cylinder.mass_kg": 0.4}),
    )
    a = save_rig(rig, tmp_path / "a.toml")
    back = load_rig(a)
    assert back == rig
    b = save_rig(back, tmp_path / "b.toml")
    assert a.read_bytes() == b.read_bytes()
    text = a.read_text()
    assert "[controller.cylinder]" in text and "[identification.std]" in text
    # the believed cylinder is written as its differences from the rig's only
    block = text.split("[controller.cylinder]\n")[1].split("\n\n")[0]
    assert re.findall(r"^(\w+) =", block, re.M) == ["mass_kg", "bulk_modulus_Pa", "valve_gain"]
    sensors = text.split("[sensors]\n")[1].split("\n\n")[0]
    assert "\npressure_filter_rad_per_s" not in sensors  # None: an absent key
    assert "# pressure_filter_rad_per_s = <float>" in sensors
    assert rig.believed_cylinder.mass_kg == 20.66 and rig.cylinder.mass_kg == 26.0
    assert rig.to_dict()["controller"]["cylinder"] == {
        "mass_kg": 20.66, "bulk_modulus_Pa": 9e8, "valve_gain": 6.55e-8}


def test_equal_beliefs_are_no_beliefs():
    rig = RigConfig(controller_cylinder=CylinderParams())
    assert rig.controller_cylinder is None


def _edit(path, old, new):
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new, 1))


def _line_of(path, needle):
    for i, line in enumerate(path.read_text().splitlines(), start=1):
        if line.startswith(needle):
            return i
    raise AssertionError(needle)


@pytest.mark.parametrize("old,new,needle,key,what", [
    ("mass_kg = 20.66", "mass_kg = 20.66\nmass_lb = 45.5", "mass_lb", "cylinder.mass_lb",
     "unknown key"),
    ("mass_kg = 20.66", 'mass_kg = "heavy"', "mass_kg", "cylinder.mass_kg", "must be a number"),
    ("mass_kg = 20.66", "mass_kg = -20.66", "mass_kg", "cylinder.mass_kg",
     "not plausible (expected (0, 1e+07] kg"),
    ("volume_m3 = 0.00095583", "volume_m3 = -1.0", "volume_m3", "cylinder.volume_m3",
     "not plausible (expected [1e-09, 1000] m³"),
    ("ce_V = -0.5", "ce_V = 0.5", "ce_V", "valve.ce_V", "must be ≤ 0"),
    # plausibility bounds of frictionnet.bounds (a unit mistake: tonnes, bar written as kPa·1e6)
    ("mass_kg = 20.66", "mass_kg = 2.066e7", "mass_kg", "cylinder.mass_kg", "not plausible"),
    ("supply_pressure_Pa = 10000000.0", "supply_pressure_Pa = 1e13", "supply_pressure_Pa",
     "cylinder.supply_pressure_Pa", "not plausible (expected [-1e+09, 1e+09] Pa"),
    ("ts_s = 0.001", "ts_s = 1e-12", "ts_s", "controller.ts_s", "not plausible"),
    ("static_N = 350.0", "static_N = 100.0", "static_N", "friction.static_N", "coulomb_N"),
    ("spool_order = 0", "spool_order = 1", "spool_order", "valve.spool_bandwidth_rad_per_s",
     "required"),
    ("spool_order = 0", "spool_order = 1.0", "spool_order", "valve.spool_order",
     "must be an integer"),
    ("delay_samples = 0", "delay_samples = -1", "delay_samples", "controller.delay_samples",
     "must be in"),
    ("ts_s = 0.001", "ts_s = true", "ts_s", "controller.ts_s", "must be a number"),
    ('\nmodel = "lugre"', '\nmodel = "coulomb"', "model", "friction.model", "expected one of"),
    ("sigma0_N_per_m = 1000000.0", "sigma0_N_per_m = nan", "sigma0_N_per_m",
     "friction.sigma0_N_per_m", "finite"),
])
def test_bad_value_exits_2_naming_key_and_line(paper_file, capsys, old, new, needle, key, what):
    _edit(paper_file, old, new)
    line = _line_of(paper_file, needle)
    with pytest.raises(InputError) as exc:
        load_rig(paper_file)
    msg = str(exc.value)
    assert str(paper_file) in msg and key in msg and what in msg
    assert "\n" not in msg
    if key.endswith(needle):
        assert f"line {line}:" in msg
    assert main(["rig", "show", str(paper_file)]) == 2
    err = capsys.readouterr().err
    assert key in err and err.count("\n") == 1


def test_missing_table_and_missing_key(paper_file):
    text = paper_file.read_text()
    start = text.index("[sensors]")
    end = text.index("\n# Cascade controller")
    no_sensors = paper_file.with_name("nosensors.toml")
    no_sensors.write_text(text[:start] + text[end:])
    with pytest.raises(InputError, match=r"nosensors.toml: sensors: missing table"):
        load_rig(no_sensors)
    no_key = paper_file.with_name("nokey.toml")
    no_key.write_text(text.replace("valve_gain = 6.55e-08\n", ""))
    with pytest.raises(InputError, match=r"cylinder.valve_gain: missing key"):
        load_rig(no_key)


def test_toml_syntax_error_gives_the_line(paper_file):
    _edit(paper_file, "cd_V = 0.9", "cd_V = = 0.9")
    line = _line_of(paper_file, "cd_V")
    with pytest.raises(InputError, match=rf"line {line}: TOML syntax error"):
        load_rig(paper_file)


def test_unknown_table_and_bad_provenance(paper_file):
    text = paper_file.read_text()
    bad = paper_file.with_name("bad.toml")
    bad.write_text(text + "\n[pump]\nflow = 1.0\n")
    line = len(text.splitlines()) + 2
    with pytest.raises(InputError, match=rf"line {line}: pump: unknown table"):
        load_rig(bad)
    bad.write_text(text + '\n[identification]\nidentified = ["cylinder.mass"]\n')
    with pytest.raises(InputError, match=r"identification.identified: 'cylinder.mass' is not"):
        load_rig(bad)
    bad.write_text(text + '\n[controller.cylinder]\nvalve_gain = 0.0\n')
    with pytest.raises(InputError,
                       match=r"controller.cylinder.valve_gain: 0 m³/\(s·V·√Pa\) is not plausible"):
        load_rig(bad)


def test_missing_file_and_init_refuses_non_toml(tmp_path, capsys):
    with pytest.raises(InputError, match="rig file not found"):
        load_rig(tmp_path / "nope.toml")
    assert main(["rig", "init", "--out", str(tmp_path / "rig.txt")]) == 2
    assert not (tmp_path / "rig.txt").exists()


def test_show_prints_derived_figures(paper_file, capsys):
    assert main(["rig", "show", str(paper_file)]) == 0
    out = capsys.readouterr().out
    c = CylinderParams()
    assert f"{c.natural_frequency_rad_per_s:.4g} rad/s" in out  # 327 rad/s
    assert "7657.6 N" in out  # A·ps = 7.6576e-4 · 1e7
    assert "±0.6241 m" in out  # v/(2A)
    assert "-> holds" in out and "residual-set radius" in out
    # Ks·(umax − cd)·√ps / A = 6.55e-8 · 9.1 · 3162.28 / 7.6576e-4
    assert "2.461 m/s" in out


def test_rig_is_frozen_and_validated():
    rig = paper_rig()
    with pytest.raises(dataclasses.FrozenInstanceError):
        rig.delay_samples = 2  # type: ignore[misc]
    with pytest.raises(InputError, match="delay_samples"):
        RigConfig(delay_samples=1.5)  # type: ignore[arg-type]
    assert rig.with_gains(lambda_per_s=30.0).gains.lambda_per_s == 30.0
