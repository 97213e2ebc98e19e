"""The README's "Bring your own rig" commands run as written (a 15 s log, fewer iterations)."""

from __future__ import annotations

import re
import shlex
import shutil
from pathlib import Path

import pytest

from frictionnet.cli import main
from frictionnet.rig import load_rig

ROOT = Path(__file__).parents[1]

#: what the test shortens (the README's values → the test's), nothing else changes
_SHORTER = {"--duration": ("40", "15"), "--max-iterations": ("20000", "300")}


def _section_commands() -> list[list[str]]:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("## Bring your own rig\n", 1)[1].split("\n## ", 1)[0]
    block = re.search(r"```sh\n(.*?)```", section, flags=re.S).group(1)
    commands = []
    for line in block.replace("\\\n", " ").splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            commands.append(shlex.split(line))
    return commands


def _shortened(argv: list[str]) -> list[str]:
    out = list(argv)
    for option, (readme, test) in _SHORTER.items():
        if option in out:
            i = out.index(option)
            assert out[i + 1] == readme, (option, out[i + 1])
            out[i + 1] = test
    if out[1] == "compare":  # the parametric families only: the networks are tested elsewhere
        out += ["--models", "coulomb-viscous,stribeck"]
    if out[1] == "evaluate" and "--no-second" not in out:
        out.append("--no-second")
    return out


def test_readme_byor_covers_the_whole_path():
    cmds = [" ".join(c) for c in _section_commands()]
    assert all(c.startswith("frictionnet ") for c in cmds)
    order = ["simulate", "identify", "prepare", "train", "compare", "evaluate", "evaluate",
             "export"]
    assert [c.split()[1] for c in cmds] == order
    assert "--rig twin.toml" in cmds[2] and "--rig twin.toml" in cmds[5]
    assert "--trajectory docs/examples/ref_move.csv" in cmds[6]
    for fig in ("byor_identify_validation.png", "byor_twin_tracking.png"):
        assert (ROOT / "docs" / "figures" / fig).stat().st_size > 10_000


def test_readme_byor_commands_run(tmp_path, monkeypatch, capsys):
    shutil.copytree(ROOT / "docs" / "examples", tmp_path / "docs" / "examples")
    monkeypatch.chdir(tmp_path)
    for argv in _section_commands():
        assert argv[0] == "frictionnet"
        args = _shortened(argv)
        assert main(args[1:]) == 0, args
    out = capsys.readouterr().out
    truth = load_rig(tmp_path / "docs" / "examples" / "other_rig.toml")
    twin = load_rig(tmp_path / "twin.toml")
    # a 15 s log still pins the valve gain and the dead zone
    assert twin.cylinder.valve_gain == pytest.approx(truth.cylinder.valve_gain, rel=0.05)
    assert abs(twin.valve.cd_V - truth.valve.cd_V) < 0.1
    assert "cylinder.mass_kg" in twin.provenance.identified
    assert "closed loop: fit tracking error" in out
    for name in ("identify.png", "twin.json", "patterns.csv", "run/weights.npz",
                 "compare.json", "eval.json", "eval/fig18_cc_vs_ccnn_tracking_error.png",
                 "eval-ref/fig18_cc_vs_ccnn_tracking_error.png", "friction_nn.h"):
        assert (tmp_path / name).stat().st_size > 0, name
    import json

    report = json.loads((tmp_path / "eval.json").read_text())
    assert "twin.toml" in json.dumps(report)
