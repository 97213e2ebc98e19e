"""notebooks/paper_reproduction.ipynb: committed clean, in sync with its generator, calling only
current public API, and it runs.

The execution test (slow tier) runs the whole notebook in a fresh "python3" kernel at small settings
(10 s training log, 1500 iterations, 1 restart) and checks the numbers it reports.
"""

from __future__ import annotations

import importlib.util
import json
import re
import sys
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "notebooks"
NOTEBOOK = NOTEBOOKS / "paper_reproduction.ipynb"
GENERATOR = ROOT / "scripts" / "build_paper_notebook.py"


def _read() -> nbformat.NotebookNode:
    return nbformat.read(str(NOTEBOOK), as_version=4)


def _generator():
    spec = importlib.util.spec_from_file_location("_build_paper_notebook", GENERATOR)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_notebook_is_committed_clean_and_generated():
    nb = _read()
    nbformat.validate(nb)
    assert nb.nbformat == 4
    assert nb.metadata["kernelspec"]["name"] == "python3"
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert len(code) >= 12
    for cell in code:
        assert cell.outputs == [] and cell.execution_count is None
    # the first code cell is the parameters cell, read from the environment
    assert "parameters" in code[0].metadata.get("tags", [])
    for var in ("FRICTIONNET_NB_DURATION_S", "FRICTIONNET_NB_ITERATIONS",
                "FRICTIONNET_NB_RESTARTS", "FRICTIONNET_NB_OUT"):
        assert var in code[0].source
    # the committed file is exactly what the generator script writes
    built = _generator().build()
    assert [(c.cell_type, c.source) for c in built.cells] == \
        [(c.cell_type, c.source) for c in nb.cells]
    # the pipeline is walked through the public API, not run_demo
    text = "\n".join(c.source for c in code)
    assert "run_demo(" not in text
    for call in ("fn.simulate(", "fn.prepare(", "fn.StribeckBaseline(", "fn.train_network(",
                 "to_c_header(", "fn.run_comparison(", "second_experiment(",
                 "metrics_table(", "fn.stability_report("):
        assert call in text, call


def _outputs(nb: nbformat.NotebookNode) -> tuple[str, list[str]]:
    """All stream text and all Markdown outputs of an executed notebook."""
    streams, markdown = [], []
    for cell in nb.cells:
        for out in cell.get("outputs", []):
            if out.output_type == "stream" and out.name == "stdout":
                streams.append(out.text)
            elif "data" in out and "text/markdown" in out["data"]:
                markdown.append(out["data"]["text/markdown"])
    return "".join(streams), markdown


def test_notebook_calls_only_current_public_api():
    """Every ``fn.NAME`` and ``from frictionnet... import NAME`` of the notebook exists and is
    public (the full run is in the slow tier)."""
    import ast
    import importlib

    import frictionnet as fn

    code = "\n".join(line for c in _read().cells if c.cell_type == "code"
                     for line in c.source.splitlines() if not line.lstrip().startswith("%"))
    tree = ast.parse(code)
    missing = [f"fn.{n.attr}" for n in ast.walk(tree)
               if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name)
               and n.value.id == "fn" and n.attr not in fn.__all__]
    # each fn.NAME(...) call passes arguments its signature accepts (keywords by name)
    import inspect

    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) \
                and isinstance(node.func.value, ast.Name) and node.func.value.id == "fn" \
                and node.func.attr in fn.__all__:
            sig = inspect.signature(getattr(fn, node.func.attr))
            args = [None] * len(node.args)
            kwargs = {k.arg: None for k in node.keywords if k.arg is not None}
            try:
                sig.bind(*args, **kwargs)
            except TypeError as exc:
                missing.append(f"fn.{node.func.attr}: {exc}")
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module.startswith("frictionnet"):
            module = importlib.import_module(node.module)
            public = getattr(module, "__all__", ())
            missing += [f"{node.module}.{a.name}" for a in node.names if a.name not in public]
    assert not missing, missing


@pytest.mark.slow
def test_notebook_runs_small(tmp_path, monkeypatch):
    pytest.importorskip("ipykernel")
    nbclient = pytest.importorskip("nbclient")
    out = tmp_path / "out"
    for name, value in (("FRICTIONNET_NB_DURATION_S", "10"), ("FRICTIONNET_NB_ITERATIONS", "1500"),
                        ("FRICTIONNET_NB_RESTARTS", "1"), ("FRICTIONNET_NB_SEED", "0"),
                        ("FRICTIONNET_NB_OUT", str(out))):
        monkeypatch.setenv(name, value)  # the kernel inherits this process's environment
    nb = _read()
    client = nbclient.NotebookClient(nb, kernel_name="python3", timeout=300,
                                     resources={"metadata": {"path": str(NOTEBOOKS)}})
    client.execute()  # raises CellExecutionError if any cell fails

    stdout, markdown = _outputs(nb)
    lines = [ln for ln in stdout.splitlines() if ln.startswith("RESULT ")]
    assert len(lines) == 1
    result = json.loads(lines[0][len("RESULT "):])

    # the kernel ran this interpreter (the venv's python), with the small settings
    assert Path(result["python"]).resolve() == Path(sys.executable).resolve()
    assert result["iterations"] == 1500 and result["stop_reason"] == "max_iterations"
    assert 1500 < result["n_patterns"] < 2100  # 10 s at 1 kHz, decimated by 5, edges dropped
    assert f"{out}" in stdout

    # the paper's claim: friction compensation reduces the tracking error, and the oracle
    # (true friction fed forward) bounds what is achievable far below the CC error
    cc, ccnn, oracle = result["cc_rms_mm"], result["ccnn_rms_mm"], result["oracle_rms_mm"]
    assert 0.5 < cc < 5.0
    assert ccnn < cc
    assert oracle < 0.35 * cc
    assert oracle <= 1.05 * ccnn
    assert result["ccnn_lambda30_rms_mm"] < ccnn  # Fig. 20: the higher gain tracks better
    assert result["stability_condition_holds"] is True

    # the metrics table was displayed as Markdown and agrees with the RESULT line
    tables = [m for m in markdown if "| RMS tracking error [mm] |" in m]
    assert len(tables) == 2  # λ = 25 and λ = 30
    row = next(ln for ln in tables[0].splitlines() if ln.startswith("| RMS tracking error"))
    values = [float(v) for v in re.findall(r"\|\s*([-0-9.e+]+)\s*(?=\|)", row)]
    assert values == pytest.approx([cc, ccnn, oracle], rel=1e-3)

    # the rig numbers printed in §1 and the exported files of §6
    assert "omega_h = 327.0 rad/s" in stdout
    for name in ("weights.npz", "weights.json", "frictionnet_weights.h", "table1.txt"):
        assert (out / "export" / name).is_file()
    assert "static inline double frictionnet_estimate" in \
        (out / "export" / "frictionnet_weights.h").read_text()
