"""The public API itself: names, laziness, and the NumPy-only promise."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

import frictionnet

SUBPACKAGES = ("frictionnet.control", "frictionnet.rig", "frictionnet.data",
               "frictionnet.network", "frictionnet.evaluation", "frictionnet.estimators")


def test_every_public_name_resolves_and_is_documented():
    for name in frictionnet.__all__:
        obj = getattr(frictionnet, name)
        if name != "__version__":
            assert (obj.__doc__ or "").strip(), name
    assert sorted(dir(frictionnet)) == sorted(frictionnet.__all__)
    with pytest.raises(AttributeError):
        frictionnet.no_such_name  # noqa: B018


@pytest.mark.parametrize("module", SUBPACKAGES)
def test_subpackage_all_is_exact(module):
    mod = importlib.import_module(module)
    assert len(set(mod.__all__)) == len(mod.__all__)
    for name in mod.__all__:
        assert not name.startswith("_") and hasattr(mod, name), (module, name)


def _imported_after(statement: str) -> set[str]:
    code = f"import sys; {statement}; print(' '.join(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    return set(out.split())


@pytest.mark.parametrize("statement", [
    "import frictionnet",
    "import frictionnet.control",
    "import frictionnet.estimators",
    "from frictionnet.estimators import NetworkEstimator; NetworkEstimator.table1()",
    "from frictionnet.estimators import load_estimator, StribeckBaseline, export_weights",
    "from frictionnet import CascadeController, NetworkEstimator, OracleEstimator, NetSpec",
])
def test_controller_and_estimator_import_numpy_only(statement):
    mods = _imported_after(statement)
    heavy = {"torch", "lightning", "numba", "pandas", "matplotlib", "scipy"} & {
        m.split(".")[0] for m in mods}
    assert not heavy, f"{statement!r} imported {sorted(heavy)}"


def test_cli_help_lists_every_command(capsys):
    from frictionnet.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    for cmd in ("simulate", "prepare", "fit-baseline", "train", "export", "evaluate",
                "stability", "demo", "bench"):
        assert cmd in text
