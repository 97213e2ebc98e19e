"""Every command imports only what it uses, asserted from a fresh interpreter per command: no
command imports torch, Lightning or TensorBoard unless it trains, none imports numba unless it
simulates or identifies, and building the parser (``-V``, ``--help``, a usage error) imports
none of them, nor NumPy. (Importing torch and Lightning while building the parser made every
command, even ``-V``, take 10–14 s on a cold start.) Times are measured by ``frictionnet
bench``, not here.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from _robust import ROOT

TRAINING = {"torch", "lightning", "tensorboard"}
COMPILER = {"numba", "llvmlite"}
WATCHED = (*TRAINING, *COMPILER, "numpy", "scipy", "pandas", "matplotlib", "pyarrow")

_CODE = """
import json, sys
from frictionnet.cli import main
try:
    status = main(sys.argv[1:])
except SystemExit as exc:
    status = exc.code
watched = {watched!r}
sys.stderr.write("\\nIMPORTED " + json.dumps({{"status": status, "modules": sorted(
    m for m in watched if m in sys.modules)}}) + "\\n")
"""


def _imported(argv: list[str], cwd: Path) -> tuple[int, set[str], str]:
    """Run ``frictionnet ARGV`` in a fresh interpreter: (status, watched modules imported)."""
    proc = subprocess.run([sys.executable, "-c", _CODE.format(watched=WATCHED), *argv],
                          cwd=cwd, capture_output=True, timeout=600,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    err = proc.stderr.decode()
    line = err.strip().splitlines()[-1]
    assert line.startswith("IMPORTED "), err
    got = json.loads(line.removeprefix("IMPORTED "))
    return int(got["status"] or 0), set(got["modules"]), err


#: command -> (argv with @ for the inputs folder, exit status, modules it must NOT import)
LIGHT = {
    "-V": (["-V"], 0, {*TRAINING, *COMPILER, "numpy"}),
    "--help": (["--help"], 0, {*TRAINING, *COMPILER, "numpy"}),
    "usage-error": (["train"], 2, {*TRAINING, *COMPILER, "numpy"}),
    "train --help": (["train", "--help"], 0, {*TRAINING, *COMPILER, "numpy"}),
    "datasets list": (["datasets", "list"], 0, {*TRAINING, *COMPILER, "numpy"}),
    "datasets path": (["datasets", "path", "emps"], 0, {*TRAINING, *COMPILER, "numpy"}),
    "rig init": (["rig", "init", "--out", "@/new.toml"], 0, {*TRAINING, *COMPILER}),
    "rig show": (["rig", "show", "@/R.toml"], 0, {*TRAINING, *COMPILER, "pandas"}),
    "export": (["export", "@/W.npz", "--format", "table"], 0,
               {*TRAINING, *COMPILER, "pandas", "scipy"}),
    "stability": (["stability", "--rig", "@/R.toml"], 0, {*TRAINING, *COMPILER, "pandas"}),
    "missing-file": (["prepare", "@/missing.csv", "--out", "@/x.csv"], 2,
                     {*TRAINING, *COMPILER}),
    "prepare": (["prepare", "@/LOG.csv", "--out", "@/Q.csv", "--no-plot"], 0,
                {*TRAINING, *COMPILER}),
    "fit-baseline": (["fit-baseline", "@/P.csv"], 0, {*TRAINING, *COMPILER}),
    "compare-baselines": (["compare", "@/P.csv", "--models", "coulomb-viscous,stribeck",
                           "--json", "@/c.json"], 0, {*TRAINING, *COMPILER}),
    "compare --list": (["compare", "--list"], 0, {*TRAINING, *COMPILER}),
    "bench controller": (["bench", "--only", "controller", "--no-calibration"], 0,
                         {*TRAINING, *COMPILER}),
}

#: commands that simulate (numba, no torch) or train (torch)
HEAVY = {
    "simulate": (["simulate", "--out", "@/S.csv", "--no-plot"], 0, TRAINING, COMPILER),
    "evaluate": (["evaluate", "--weights", "@/W.npz", "--no-second"], 0, TRAINING, COMPILER),
    "identify": (["identify", "@/S8.csv", "--out", "@/twin.toml", "--no-validate",
                  "--no-refine"], 0, TRAINING, {"numba"}),
    "train": (["train", "@/P.csv", "--out", "@/RUN", "--max-iterations", "5"], 0, COMPILER,
              {"torch", "lightning"}),
}


@pytest.fixture(scope="module")
def folder(inputs: Path) -> Path:
    from frictionnet.cli import main

    assert main(["-q", "rig", "init", "--out", str(inputs / "R.toml")]) == 0
    return inputs


@pytest.mark.parametrize("name", sorted(LIGHT))
def test_command_imports_nothing_it_does_not_use(name: str, folder: Path,
                                                 tmp_path: Path) -> None:
    argv, status, banned = LIGHT[name]
    got, modules, err = _imported([a.replace("@", str(folder)) for a in argv], tmp_path)
    assert got == status, err
    assert not modules & banned, f"{name} imported {sorted(modules & banned)}"


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow)
                                  if n in ("identify", "train") else n for n in sorted(HEAVY)])
def test_simulating_and_training_commands_import_only_their_engine(
        name: str, folder: Path, tmp_path: Path) -> None:
    argv, status, banned, needed = HEAVY[name]
    if name == "identify" and not (folder / "S8.csv").exists():
        assert _imported(["simulate", "--out", str(folder / "S8.csv"), "--no-plot"],
                         tmp_path)[0] == 0
    got, modules, err = _imported([a.replace("@", str(folder)) for a in argv], tmp_path)
    assert got == status, err
    assert not modules & banned, f"{name} imported {sorted(modules & banned)}"
    assert needed <= modules                      # the engine it needs is really used


def _fresh(code: str, cwd: Path) -> list[str]:
    proc = subprocess.run([sys.executable, "-c", code + f"\nimport sys\nprint(sorted(m for m "
                           f"in {WATCHED!r} if m in sys.modules))"], capture_output=True,
                          timeout=300, cwd=cwd, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.returncode == 0, proc.stderr.decode()
    return json.loads(proc.stdout.decode().strip().replace("'", '"'))


def test_building_the_parser_imports_no_third_party_module(tmp_path: Path) -> None:
    assert _fresh("from frictionnet.cli import build_parser\nbuild_parser()", tmp_path) == []


@pytest.mark.parametrize("package", ["frictionnet", "frictionnet.network", "frictionnet.rig",
                                     "frictionnet.identification", "frictionnet.control",
                                     "frictionnet.estimators"])
def test_importing_a_package_loads_no_engine(package: str, tmp_path: Path) -> None:
    """The engines load on first use of a name that needs them, not on import."""
    assert not set(_fresh(f"import {package}", tmp_path)) & (TRAINING | COMPILER)
