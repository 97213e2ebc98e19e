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
               "frictionnet.selection",
               "frictionnet.identification")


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


# -- the stage packages' own API (python-control style: the API itself is tested) ----------

def _sections(doc: str) -> set[str]:
    """numpydoc section titles of a docstring (a title line underlined by dashes)."""
    lines = [ln.strip() for ln in inspect.cleandoc(doc or "").splitlines()]
    pairs = zip(lines[:-1], lines[1:], strict=True)
    return {a for a, b in pairs if b and set(b) == {"-"} and len(b) >= 3}


def test_identification_exports_exactly_its_api():
    import frictionnet.identification as ident

    assert ident.__all__ == ["identify", "IdentifySettings", "IdentificationResult",
                             "FREE_GROUPS", "fit_percent", "plot_identification"]
    for name in ident.__all__:  # the lazy exports load on first use (so do other tests')
        getattr(ident, name)
    public = {n for n in vars(ident) if not n.startswith("_") and n != "annotations"}
    assert public == set(ident.__all__)  # no stray helpers or submodules
    for name in ident.__all__:
        assert name in ident.__doc__, name  # the package docstring lists it


@pytest.mark.parametrize("func", ["identify", "fit_percent", "plot_identification"])
def test_identification_functions_have_numpydoc(func):
    import frictionnet.identification as ident

    assert {"Parameters", "Returns"} <= _sections(getattr(ident, func).__doc__), func


@pytest.mark.parametrize("cls", ["IdentifySettings", "IdentificationResult"])
def test_identification_classes_document_every_field_and_method(cls):
    import dataclasses

    import frictionnet.identification as ident

    obj = getattr(ident, cls)
    doc = inspect.cleandoc(obj.__doc__)
    section = "Parameters" if cls == "IdentifySettings" else "Attributes"
    assert section in _sections(doc)
    for f in dataclasses.fields(obj):
        assert re.search(rf"^{f.name}\b", doc, flags=re.M), (cls, f.name)
    for name, member in vars(obj).items():
        if not name.startswith("_") and callable(member) or isinstance(member, property):
            assert (getattr(member, "__doc__", None) or "").strip(), (cls, name)
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(obj.__new__(obj), "details" if cls != "IdentifySettings" else "window_s", 1)


def test_identify_takes_the_log_and_keyword_arguments_only():
    from frictionnet.identification import identify

    params = inspect.signature(identify).parameters
    assert list(params) == ["log", "start", "free", "validate", "trajectory", "seed",
                            "delay_samples", "controller", "settings"]
    assert params["delay_samples"].default == "auto"
    assert params["log"].kind is inspect.Parameter.POSITIONAL_OR_KEYWORD
    assert all(p.kind is inspect.Parameter.KEYWORD_ONLY for n, p in params.items()
               if n != "log")


def test_identify_settings_defaults_are_the_documented_method():
    from frictionnet.errors import ParameterError
    from frictionnet.identification import IdentifySettings

    s = IdentifySettings()
    assert (s.mech_cutoff_hz, s.friction_cutoff_hz, s.state_cutoff_hz, s.pre_cutoff_hz,
            s.chamber_cutoff_hz) == (15.0, 20.0, 200.0, 300.0, 8.0)
    assert (s.stroke_margin, s.edge_span_V, s.window_s) == (0.9, 1.5, 1.0)
    assert (s.refine, s.refine_window_s, s.refine_min_speed_m_per_s) == (True, 0.1, 0.05)
    assert (s.instrumental_variables, s.iv_iterations) == (False, 2)
    assert s.to_dict()["window_s"] == 1.0 and s.replace(window_s=0.5).window_s == 0.5
    for bad in ({"window_s": 0.0}, {"stroke_margin": 1.0}, {"chamber_cutoff_hz": float("nan")},
                {"iv_iterations": 1.5}, {"refine": "yes"}, {"min_speed_m_per_s": -1.0}):
        name = next(iter(bad))
        with pytest.raises(ParameterError, match=f"IdentifySettings.{name}"):
            IdentifySettings(**bad)
    with pytest.raises(ParameterError, match="Nyquist"):
        IdentifySettings(pre_cutoff_hz=600.0).check_sampling(1e-3)


def test_one_rig_object_is_what_simulate_and_the_experiments_take():
    import dataclasses

    from frictionnet.evaluation import (
        ExperimentSettings,
        evaluate,
        run_comparison,
        run_one,
        run_sweep,
        second_experiment,
        sweep_cases,
    )
    from frictionnet.rig import RigConfig, paper_rig, simulate

    params = inspect.signature(simulate).parameters
    assert list(params) == ["rig", "trajectory", "controller", "estimator", "seed",
                            "duration_s", "y0_m", "substeps", "hydraulics", "fast"]
    assert all(p.kind is inspect.Parameter.KEYWORD_ONLY for p in list(params.values())[2:])
    assert {"Parameters", "Returns", "Raises"} <= _sections(simulate.__doc__)
    for func in (run_one, run_comparison, evaluate, run_sweep, sweep_cases, second_experiment):
        assert next(iter(inspect.signature(func).parameters)) == "rig", func.__name__
        assert {"Parameters", "Returns"} <= _sections(func.__doc__), func.__name__
    # the experiment is only the trajectory and the seed; the rig is the rest
    assert [f.name for f in dataclasses.fields(ExperimentSettings)] == [
        "amplitude_m", "seed", "reference"]
    for gone in ("from_rig", "rig", "gains", "cylinder"):
        assert not hasattr(ExperimentSettings, gone), gone
    assert not hasattr(RigConfig, "simulate_kwargs")
    rig = paper_rig()
    assert second_experiment(rig) == rig.with_gains(lambda_per_s=30.0, ts_s=5e-4)
