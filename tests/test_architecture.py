"""Package boundaries, checked on the source's syntax trees (not a text search).

* No package imports another package's private module or private name: inside
  ``frictionnet/rig/`` neither ``from ..control._law import cascade_law`` nor
  ``from frictionnet.control import _law_params`` nor ``import frictionnet.control._law``
  (nor ``importlib.import_module("frictionnet.control._law")``) is allowed; a package uses
  what another package re-exports from its ``__init__``. A package's own private modules,
  and the private helper modules of the packages that contain it (``frictionnet._io``,
  ``frictionnet._version``, shared by the whole library), are fine.
* The rig reads no private attribute of the controller (``controller._x``,
  ``getattr(controller, "_x")``) and never checks its type (``type(controller)``,
  ``isinstance(controller, ...)``): it asks ``controller.kernel_spec()``.
* Stages point one way: the simulated rig imports nothing from identification (which builds
  on the rig), and closed-loop evaluation nothing from model selection — not even its public
  names, lazily or by a module-name string —, and the estimators nothing from selection or
  training.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "frictionnet"


def _module_name(path: Path) -> tuple[str, ...]:
    parts = ("frictionnet", *path.relative_to(ROOT).with_suffix("").parts)
    return parts[:-1] if parts[-1] == "__init__" else parts


def _package_of(path: Path) -> tuple[str, ...]:
    """The package a file belongs to (the folder holding it)."""
    return ("frictionnet", *path.relative_to(ROOT).parent.parts)


def _private(part: str) -> bool:
    return part.startswith("_") and not (part.startswith("__") and part.endswith("__"))


def _resolve(path: Path, node: ast.ImportFrom) -> tuple[str, ...]:
    """Absolute module of a ``from X import ...`` (relative levels resolved)."""
    mod = tuple(node.module.split(".")) if node.module else ()
    if node.level == 0:
        return mod
    base = _package_of(path)
    if node.level > 1:
        base = base[: len(base) - (node.level - 1)]
    return (*base, *mod)


def _violation(importer: Path, target: tuple[str, ...]) -> str | None:
    """Why importing ``target`` (a module path, maybe ending in a name) breaks the rule."""
    if not target or target[0] != "frictionnet":
        return None
    own = _package_of(importer)
    common = 0
    while common < min(len(own), len(target)) and own[common] == target[common]:
        common += 1
    below = target[common:]  # the path from the nearest package enclosing both
    if not below or _private(below[0]):
        return None  # that package itself, or one of its private helper modules
    if not ROOT.joinpath(*target[1:common], below[0]).is_dir() and common == len(own):
        return None  # a module of one's own package
    if any(_private(part) for part in below[1:]):
        return ".".join(target)  # another package's private module, or a private name
    return None


def _python_files() -> list[Path]:
    return sorted(p for p in ROOT.rglob("*.py") if "__pycache__" not in p.parts)


def _statement_targets(path: Path, node: ast.AST, *, module_too: bool = False
                       ) -> list[tuple[str, ...]]:
    """The dotted names an import statement in the file at ``path`` imports: ``import a.b`` ->
    ``(a, b)``; ``from m import x`` -> ``(*m, x)`` (never ``*``), and ``m`` itself with
    ``module_too``; nothing for any other node.
    """
    if isinstance(node, ast.Import):
        return [tuple(alias.name.split(".")) for alias in node.names]
    if isinstance(node, ast.ImportFrom):
        mod = _resolve(path, node)
        names = [(*mod, alias.name) for alias in node.names if alias.name != "*"]
        return [mod, *names] if module_too else names
    return []


def import_violations(path: Path, tree: ast.AST) -> list[str]:
    """Imports in ``tree`` (the file at ``path``) of another package's private parts."""
    found = []
    for node in ast.walk(tree):
        targets = _statement_targets(path, node)
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute | ast.Name)
              and (getattr(node.func, "attr", None) == "import_module"
                   or getattr(node.func, "id", None) == "import_module")
              and node.args and isinstance(node.args[0], ast.Constant)
              and isinstance(node.args[0].value, str)):
            targets = [tuple(node.args[0].value.split("."))]
        for target in targets:
            why = _violation(path, target)
            if why:
                found.append(f"{path.relative_to(ROOT.parent)}:{node.lineno}: imports {why}")
    # string constants naming a private module of another package (a lazy-import table)
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) \
                and node.value.startswith("frictionnet.") and " " not in node.value:
            why = _violation(path, tuple(node.value.split(".")))
            if why:
                found.append(f"{path.relative_to(ROOT.parent)}:{node.lineno}: names module "
                             f"{why}")
    return sorted(set(found))


def _is_controller(node: ast.AST) -> bool:
    return isinstance(node, ast.Name) and "controller" in node.id.lower()


def controller_violations(path: Path, tree: ast.AST) -> list[str]:
    """Private attribute reads and type checks of a controller in ``tree``."""
    found = []
    for node in ast.walk(tree):
        where = f"{path.relative_to(ROOT.parent)}:{getattr(node, 'lineno', 0)}"
        if isinstance(node, ast.Attribute) and _is_controller(node.value) \
                and _private(node.attr):
            found.append(f"{where}: reads {node.value.id}.{node.attr}")
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            name = node.func.id
            if name in ("getattr", "hasattr") and len(node.args) >= 2 \
                    and _is_controller(node.args[0]) and isinstance(node.args[1], ast.Constant) \
                    and isinstance(node.args[1].value, str) and _private(node.args[1].value):
                found.append(f"{where}: {name}(controller, {node.args[1].value!r})")
            if name in ("isinstance", "issubclass") and node.args \
                    and _is_controller(node.args[0]):
                found.append(f"{where}: checks the controller's type with {name}()")
        if isinstance(node, ast.Compare):
            for side in (node.left, *node.comparators):
                if isinstance(side, ast.Call) and isinstance(side.func, ast.Name) \
                        and side.func.id == "type" and side.args \
                        and _is_controller(side.args[0]):
                    found.append(f"{where}: compares type(controller)")
    return found


def _all_import_violations() -> list[str]:
    out = []
    for path in _python_files():
        out += import_violations(path, ast.parse(path.read_text(encoding="utf-8")))
    return out


def test_no_package_imports_another_packages_private_parts():
    assert _all_import_violations() == []


def test_rig_reads_no_private_controller_attribute_and_checks_no_type():
    found = []
    for path in sorted((ROOT / "rig").rglob("*.py")):
        found += controller_violations(path, ast.parse(path.read_text(encoding="utf-8")))
    assert found == []


def stage_imports(path: Path, tree: ast.AST, forbidden: str) -> list[str]:
    """Imports in ``tree`` (the file at ``path``) of package ``forbidden`` (dotted), any part
    of it: ``import``, ``from ... import`` (relative levels resolved), ``import_module`` and
    module-name strings.
    """
    banned = tuple(forbidden.split("."))

    def hits(target: tuple[str, ...]) -> bool:
        return target[: len(banned)] == banned

    found = []
    for node in ast.walk(tree):
        targets = _statement_targets(path, node, module_too=True)
        if isinstance(node, ast.Constant) and isinstance(node.value, str) \
                and node.value.startswith("frictionnet.") and " " not in node.value:
            targets = [tuple(node.value.split("."))]
        if any(hits(t) for t in targets):
            found.append(f"{path.relative_to(ROOT.parent)}:{node.lineno}: imports {forbidden}")
    return found


#: (importing package, package it must not import)
STAGE_RULES = (("rig", "frictionnet.identification"), ("evaluation", "frictionnet.selection"),
               ("estimators", "frictionnet.selection"), ("estimators", "frictionnet.network"))


@pytest.mark.parametrize("package,forbidden", STAGE_RULES)
def test_stage_does_not_import_the_stage_built_on_it(package, forbidden):
    found = []
    for path in sorted((ROOT / package).rglob("*.py")):
        found += stage_imports(path, ast.parse(path.read_text(encoding="utf-8")), forbidden)
    assert found == []


_IN_RIG = ROOT / "rig" / "_example.py"
_IN_EVALUATION = ROOT / "evaluation" / "_example.py"


@pytest.mark.parametrize("path,source,forbidden", [
    (_IN_RIG, "from ..identification import identify", "frictionnet.identification"),
    (_IN_RIG, "from .. import identification", "frictionnet.identification"),
    (_IN_RIG, "from ..identification._result import IdentificationResult",
     "frictionnet.identification"),
    (_IN_RIG, "import frictionnet.identification as ident", "frictionnet.identification"),
    (_IN_RIG, "def f():\n    from frictionnet.identification import identify",
     "frictionnet.identification"),
    (_IN_RIG, "import importlib\nimportlib.import_module('frictionnet.identification')",
     "frictionnet.identification"),
    (_IN_EVALUATION, "from ..selection import compare_models", "frictionnet.selection"),
    (_IN_EVALUATION, "from frictionnet.selection._protocol import select",
     "frictionnet.selection"),
    (_IN_EVALUATION, "from .. import selection", "frictionnet.selection"),
    (_IN_EVALUATION, "import frictionnet.selection", "frictionnet.selection"),
    (_IN_EVALUATION, "def f():\n    from ..selection._compare import compare_models",
     "frictionnet.selection"),
    (_IN_EVALUATION, "import importlib\nimportlib.import_module('frictionnet.selection')",
     "frictionnet.selection"),
])
def test_stage_checker_flags_imports_of_the_later_stage(path, source, forbidden):
    assert stage_imports(path, ast.parse(source), forbidden), source


@pytest.mark.parametrize("path,source,forbidden", [
    (_IN_RIG, "from ..control import CascadeController", "frictionnet.identification"),
    (_IN_RIG, "from ._identify_helpers import x", "frictionnet.identification"),  # own module
    (_IN_RIG, "from .. import control", "frictionnet.identification"),
    (_IN_EVALUATION, "from ..rig import RigConfig", "frictionnet.selection"),
    (_IN_EVALUATION, "from ..selectionist import x", "frictionnet.selection"),
])
def test_stage_checker_accepts_other_imports(path, source, forbidden):
    assert stage_imports(path, ast.parse(source), forbidden) == [], source


# -- the checker itself: it must catch what it is meant to catch -------------------------
_RIG_FILE = ROOT / "rig" / "_example.py"


@pytest.mark.parametrize("source", [
    "from ..control._law import cascade_law",
    "from ..control import _law_params",
    "from frictionnet.control._law import cascade_law",
    "import frictionnet.control._law",
    "import frictionnet.control._law as law",
    "from frictionnet.control import _law",
    "from .. import control\nfrom ..control import _law as x",
    "import importlib\nimportlib.import_module('frictionnet.control._law')",
    "STAGES = (('x', 'frictionnet.control._bench', 'f'),)",
    "from ..estimators._netspec import NetSpec",
    "from ..estimator import _as_float_array",  # a private name of the library's module
])
def test_checker_flags_private_imports_of_another_package(source):
    assert import_violations(_RIG_FILE, ast.parse(source)), source


@pytest.mark.parametrize("source", [
    "from ..control import cascade_law, LAW_PARAMS",
    "from frictionnet.control import CascadeController",
    "from ._plant import _advance",             # the rig's own private module
    "from .friction import _helper",            # a module of one's own package
    "from .._io import atomic_path",            # the library's shared private helpers
    "from .._version import __version__",
    "from ..estimators import network_forward",
    "import numpy as np",
])
def test_checker_accepts_public_and_own_imports(source):
    assert import_violations(_RIG_FILE, ast.parse(source)) == [], source


@pytest.mark.parametrize("source,bad", [
    ("w = controller.estimator.flat_weights", False),
    ("w = controller._params", True),
    ("w = getattr(controller, '_estimator', None)", True),
    ("ok = type(controller) is CascadeController", True),
    ("name = type(controller).__name__", False),
    ("ok = isinstance(controller, CascadeController)", True),
    ("spec = controller.kernel_spec()", False),
])
def test_checker_flags_private_controller_reads(source, bad):
    assert bool(controller_violations(_RIG_FILE, ast.parse(source))) == bad, source
