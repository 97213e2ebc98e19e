"""Rig files through the plausibility table: absurd-but-finite values and what they imply
(natural frequency, maximum force, maximum speed, stroke) exit 2 in one line naming the file
and the key; suspicious ones warn.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from _robust import assert_refused, run_main

from frictionnet.cli import main


@pytest.fixture(scope="module")
def rig_text(tmp_path_factory: pytest.TempPathFactory) -> str:
    d = tmp_path_factory.mktemp("rig")
    assert main(["-q", "rig", "init", "--out", str(d / "r.toml")]) == 0
    return (d / "r.toml").read_text()


def _with(text: str, key: str, value: str) -> str:
    new, n = re.subn(rf"(?m)^{re.escape(key)} = .*$", f"{key} = {value}", text, count=1)
    assert n == 1, key
    return new


CASES = [
    ({"volume_m3": "1e-308"}, ["cylinder.volume_m3", "1e-308 m³", "plausible"]),
    ({"volume_m3": "1e-12"}, ["cylinder.volume_m3", "1e-12 m³"]),
    ({"mass_kg": "1" + "0" * 400}, ["cylinder.mass_kg", "integer of 401 digits"]),
    ({"bulk_modulus_Pa": "1e308"}, ["cylinder.bulk_modulus_Pa", "1e+308 Pa"]),
    ({"valve_gain": "1e-4"}, ["cylinder", "maximum speed", "m/s", "valve_gain"]),
    ({"area_m2": "5.0", "volume_m3": "100.0", "mass_kg": "1e5", "supply_pressure_Pa": "5e8"},
     ["cylinder", "maximum force", "2.5e+09 N", "plausible force"]),
    ({"sigma0_N_per_m": "1e300"}, ["friction.sigma0_N_per_m", "stiffness"]),
    ({"kp_per_s": "1e300"}, ["controller.kp_per_s", "rate"]),
    ({"mass_kg": "1e-9"}, ["cylinder", "natural frequency", "Hz", "mass_kg"]),
    ({"area_m2": "1e-6"}, ["cylinder", "geometric stroke", "m"]),
]


@pytest.mark.parametrize(("change", "needles"), CASES,
                         ids=["+".join(f"{k}={v[:8]}" for k, v in c.items()) for c, _ in CASES])
@pytest.mark.parametrize("command", [["rig", "show"], ["stability", "--rig"]])
def test_implausible_rig_file_exits_2(tmp_path: Path, capsys, rig_text: str, change: dict,
                                      needles: list[str], command: list[str]) -> None:
    path = tmp_path / "bad.toml"
    text = rig_text
    for key, value in change.items():
        text = _with(text, key, value)
    path.write_text(text)
    status, out, err = run_main([*command, str(path)], capsys)
    name = "rig show" if command[0] == "rig" else command[0]     # the sub-command's name
    assert_refused(status, err, name, [str(path), *needles])
    assert out == "" and sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


def test_suspicious_rig_file_warns(tmp_path: Path, capsys, rig_text: str) -> None:
    path = tmp_path / "stiff.toml"
    path.write_text(_with(rig_text, "mass_kg", "0.001"))       # a 1 g piston: 7.5 kHz
    status, out, err = run_main(["rig", "show", str(path)], capsys)
    assert status == 0, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"warning: {path}: [cylinder]: ")
    assert "natural frequency" in lines[0] and "suspicious" in lines[0]


def test_paper_rig_and_example_rig_pass_silently(tmp_path: Path, capsys, rig_text) -> None:
    (tmp_path / "r.toml").write_text(rig_text)
    root = Path(__file__).resolve().parents[1]
    for path in (tmp_path / "r.toml", root / "docs" / "examples" / "other_rig.toml"):
        status, _, err = run_main(["rig", "show", str(path)], capsys)
        assert status == 0 and err == "", err
