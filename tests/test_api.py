"""The public API itself: names, laziness, the NumPy-only promise, and (python-control style)
every public name of `frictionnet.selection` and `frictionnet.estimators` documented."""

from __future__ import annotations

import importlib
import inspect
import re
import subprocess
import sys

import pytest

import frictionnet

SUBPACKAGES = ("frictionnet.control", "frictionnet.rig", "frictionnet.data",
               "frictionnet.network", "frictionnet.evaluation", "frictionnet.estimators",
               "frictionnet.selection")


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


def test_selection_imports_no_torch():
    """`frictionnet.selection` trains networks through `frictionnet.network` only when it fits
    one, so importing it (and building the registry) costs no torch import."""
    mods = _imported_after("import frictionnet.selection as s; s.MODEL_FAMILIES['paper-net']")
    assert not {"torch", "lightning"} & {m.split(".")[0] for m in mods}


def _parameters(obj) -> list[str]:
    target = obj.__init__ if inspect.isclass(obj) else obj
    try:
        sig = inspect.signature(target)
    except (TypeError, ValueError):
        return []
    return [p.name for p in sig.parameters.values()
            if p.name not in ("self", "cls") and p.kind not in (p.VAR_POSITIONAL,
                                                               p.VAR_KEYWORD)]


def _documented(doc: str, name: str) -> bool:
    """``name`` is described in a numpydoc Parameters section (alone or in a group)."""
    return re.search(rf"^\s*(\w+\s*,\s*)*{re.escape(name)}(\s*,\s*\w+)*\s*(:|$)", doc,
                     re.MULTILINE) is not None


@pytest.mark.parametrize("module", ["frictionnet.selection", "frictionnet.estimators"])
def test_every_public_name_is_documented(module):
    """Functions and classes have a docstring that describes every parameter; constants and
    data are named in the package docstring."""
    mod = importlib.import_module(module)
    package_doc = mod.__doc__ or ""
    missing = []
    for name in mod.__all__:
        obj = getattr(mod, name)
        if inspect.isfunction(obj) or inspect.isclass(obj):
            doc = inspect.getdoc(obj) or ""
            if inspect.isclass(obj) and len(doc) < 40:
                missing.append(f"{name}: no class docstring")
                continue
            if not doc:
                missing.append(f"{name}: no docstring")
                continue
            if getattr(obj, "__module__", "").startswith("frictionnet"):
                for param in _parameters(obj):
                    if not _documented(doc, param):
                        missing.append(f"{name}: parameter {param!r} not documented")
        elif f"`{name}`" not in package_doc:
            missing.append(f"{name}: not named in the {module} docstring")
    assert missing == []


def test_cli_help_lists_every_command(capsys):
    from frictionnet.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    for cmd in ("simulate", "prepare", "fit-baseline", "train", "export", "evaluate",
                "stability", "demo", "bench"):
        assert cmd in text
