"""README.md runs as written: every shell and Python block, in order, in one fresh folder.

The default tier checks the blocks without running them (each command parses with the real
parser, every file a command reads is in the repository or written by an earlier block, no
block overwrites what an earlier one wrote, the PATH advice and `make demo` match the
Makefile) and that the numbers regions are what scripts/readme_numbers.py writes from the
committed docs/readme_numbers.json. The slow tier runs every block in order in a copy of the
repository's tracked files, `frictionnet` on PATH as after ``source .venv/bin/activate``.
"""

from __future__ import annotations

import importlib.util
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
TEXT = README.read_text(encoding="utf-8")

#: options whose value is a file or folder the command writes
_OUTPUT_OPTIONS = ("--out", "--json", "--plot", "--plots", "--report", "--save-selected")
#: options whose value is a file the command reads
_INPUT_OPTIONS = ("--rig", "--weights", "--validate")
#: commands whose positional arguments are input files
_READS_POSITIONALS = ("prepare", "identify", "fit-baseline", "compare", "train", "export",
                      "show")
_FILE = re.compile(r"\.(csv|toml|npz|json|parquet|h|png|md)$")


def blocks() -> list[tuple[str, str]]:
    """(language, code) of every ```sh and ```python block, in README order."""
    return [(m.group(1), m.group(2)) for m in
            re.finditer(r"^```(sh|python)\n(.*?)^```", TEXT, flags=re.S | re.M)]


def shell_lines(code: str) -> list[str]:
    """The commands of a shell block: continuations joined, comments and blank lines gone."""
    lines = []
    for line in code.replace("\\\n", " ").splitlines():
        line = line.split("#", 1)[0].strip() if not line.lstrip().startswith("#") else ""
        if line:
            lines.append(" ".join(line.split()))
    return lines


def _makefile_demo() -> list[str]:
    """`make demo`'s command, as a user on PATH would type it."""
    text = (ROOT / "Makefile").read_text()
    recipe = re.search(r"^demo:.*\n\t(.+)$", text, flags=re.M).group(1)
    out = re.search(r"^OUT\s*\?=\s*(\S+)", text, flags=re.M).group(1)
    recipe = recipe.replace("$(VENV)/bin/frictionnet", "frictionnet").replace("$(OUT)", out)
    return shlex.split(recipe)


def commands() -> list[tuple[str, list[str] | str]]:
    """Every step in order: ("sh", argv) for a command, ("python", code) for a block.

    ``make demo`` becomes the Makefile's recipe; ``source .venv/bin/activate`` and
    ``make test`` (this very suite) are not steps.
    """
    steps: list[tuple[str, list[str] | str]] = []
    for lang, code in blocks():
        if lang == "python":
            steps.append(("python", code))
            continue
        for line in shell_lines(code):
            argv = shlex.split(line)
            if argv == ["make", "demo"]:
                steps.append(("sh", _makefile_demo()))
            elif argv in (["make", "test"], ["source", ".venv/bin/activate"]):
                continue
            else:
                steps.append(("sh", argv))
    return steps


def _io(argv: list[str]) -> tuple[list[str], list[str]]:
    """(inputs, outputs) of one ``frictionnet`` command line, as paths relative to the folder."""
    ins, outs = [], []
    positional = []
    i = 1
    while i < len(argv):
        a = argv[i]
        if a.startswith("--") and "=" not in a:
            value = argv[i + 1] if i + 1 < len(argv) and not argv[i + 1].startswith("-") \
                else None
            if value is not None:
                if a in _OUTPUT_OPTIONS:
                    outs.append(value)
                elif a in _INPUT_OPTIONS or (a == "--trajectory" and _FILE.search(value)):
                    ins.append(value)
                i += 2
                continue
        elif not a.startswith("-"):
            positional.append(a)
        i += 1
    if positional and positional[0] in _READS_POSITIONALS:
        ins += [p for p in positional[1:] if _FILE.search(p)]
    if positional[:2] == ["rig", "show"]:
        ins += positional[2:]
    return ins, outs


_PY_WRITES = (r'\.write\("([^"]+)"\)', r'out_dir="([^"]+)"', r'save_rig\([^,]+, "([^"]+)"\)',
              r'fn\.prepare\("[^"]+", "([^"]+)"\)', r'\.save\("([^"]+)"\)')
_PY_READS = (r'\.load\("([^"]+)"\)', r'fn\.prepare\("([^"]+)", ')


def _python_io(code: str) -> list[tuple[str, str]]:
    """("read" | "write", path) of a Python block, in the order they appear."""
    found = [(m.start(), "read", m.group(1)) for pat in _PY_READS
             for m in re.finditer(pat, code)]
    found += [(m.start() + 1, "write", m.group(1)) for pat in _PY_WRITES
              for m in re.finditer(pat, code)]
    return [(what, path) for _, what, path in sorted(found)]


def _tracked() -> set[Path]:
    """The repository's tracked files (or every file under docs/ and datasets/ without git)."""
    try:
        out = subprocess.run(["git", "-C", str(ROOT), "ls-files"], capture_output=True,
                             text=True, check=True).stdout.splitlines()
    except (OSError, subprocess.CalledProcessError):
        out = [str(p.relative_to(ROOT)) for d in ("docs", "datasets")
               for p in (ROOT / d).rglob("*") if p.is_file()]
    return {Path(f) for f in out}


def test_readme_has_its_blocks():
    langs = [lang for lang, _ in blocks()]
    assert langs.count("sh") >= 5 and langs.count("python") >= 3
    kinds = [argv[1] for kind, argv in commands() if kind == "sh"]
    for command in ("demo", "simulate", "identify", "prepare", "train", "compare", "evaluate",
                    "export", "fit-baseline"):
        assert command in kinds, command


def test_every_shell_command_parses_with_the_real_parser():
    from frictionnet.cli import build_parser

    parser = build_parser()
    for kind, argv in commands():
        if kind != "sh":
            continue
        assert argv[0] == "frictionnet", argv
        parser.parse_args(argv[1:])          # exits 2 (fails the test) on a wrong option


def test_python_blocks_compile():
    for k, (lang, code) in enumerate(blocks()):
        if lang == "python":
            compile(code, f"README.md python block {k + 1}", "exec")


def test_every_file_read_exists_or_was_written_before_and_nothing_is_written_twice():
    tracked = _tracked()
    written: list[Path] = []
    problems = []

    def inside(p: Path, w: Path) -> bool:
        return p == w or w in p.parents

    for kind, step in commands():
        if kind == "python":
            ops = _python_io(step)
            label = "python block"
        else:
            ins, outs = _io(step)
            ops = [("read", p) for p in ins] + [("write", p) for p in outs]
            label = " ".join(step[:2])
        for what, path in ops:
            p = Path(path)
            if what == "read":
                real = Path(os.path.relpath((ROOT / p).resolve(), ROOT))
                if real not in tracked and not any(inside(p, w) for w in written):
                    problems.append(f"{label}: reads {p}, which nothing wrote before")
                continue
            if any(inside(p, w) or inside(w, p) for w in written):
                problems.append(f"{label}: writes {p} over an earlier block's output")
            if any(inside(t, p) for t in tracked):
                problems.append(f"{label}: writes {p} over a file of the repository")
            written.append(p)
    assert not problems, problems


def test_bring_your_own_rig_covers_the_whole_path():
    section = TEXT.split("## Bring your own rig\n", 1)[1].split("\n## ", 1)[0]
    code = re.search(r"```sh\n(.*?)```", section, flags=re.S).group(1)
    cmds = shell_lines(code)
    assert [c.split()[1] for c in cmds] == ["simulate", "identify", "prepare", "train",
                                            "compare", "evaluate", "evaluate", "export"]
    assert "--rig twin.toml" in cmds[2] and "--rig twin.toml" in cmds[5]
    assert "--trajectory docs/examples/ref_move.csv" in cmds[6]
    for fig in ("byor_identify_validation.png", "byor_twin_tracking.png"):
        assert (ROOT / "docs" / "figures" / fig).stat().st_size > 10_000


def test_path_advice_and_make_demo_match_the_makefile():
    quick = TEXT.split("## Quick start\n", 1)[1].split("\n## ", 1)[0]
    assert "source .venv/bin/activate" in quick and ".venv/bin/frictionnet" in quick
    assert _makefile_demo()[:2] == ["frictionnet", "demo"]
    make = (ROOT / "Makefile").read_text()
    assert "frictionnet = \"frictionnet.cli:main\"" in (ROOT / "pyproject.toml").read_text()
    assert re.search(r"^test-slow:", make, flags=re.M)


def test_the_example_log_is_a_loggers_log():
    """docs/examples/rig.csv: the "own log" block's input, in a logger's names and units."""
    import pandas as pd

    frame = pd.read_csv(ROOT / "docs" / "examples" / "rig.csv")
    assert list(frame.columns) == ["time", "pos", "p_A", "p_B"]
    assert frame["time"].dtype.kind == "i" and frame["time"].diff().iloc[1:].eq(1).all()  # ms
    assert len(frame) == 10_001
    assert frame["pos"].abs().max() < 400                          # mm
    assert 1.0 < frame["p_A"].mean() < 210.0                       # bar


def _numbers_script():
    spec = importlib.util.spec_from_file_location("_readme_numbers",
                                                  ROOT / "scripts" / "readme_numbers.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_numbers_regions_are_what_the_script_writes_from_the_committed_json():
    script = _numbers_script()
    data = json.loads((ROOT / "docs" / "readme_numbers.json").read_text())
    found = script.regions(TEXT)
    assert set(found) == {"quickstart", "demo", "performance", "byor-times"}
    assert script.rewrite(TEXT, data) == TEXT, \
        "README.md's numbers differ from docs/readme_numbers.json: run scripts/readme_numbers.py"


def test_numbers_script_renders_what_it_is_given():
    """A changed figure in the JSON changes the README region (the check can fail)."""
    script = _numbers_script()
    data = json.loads((ROOT / "docs" / "readme_numbers.json").read_text())
    data["demo"]["metrics"]["ccnn"]["rms_error_m"] = 1.234e-3
    new = script.regions(script.rewrite(TEXT, data))["demo"]
    row = next(ln for ln in new.splitlines() if ln.startswith("| RMS tracking error"))
    assert row.split("|")[3].strip() == "1.234"
    data["bench"]["cold_version_s"] = 42.0
    perf = script.regions(script.rewrite(TEXT, data))["performance"]
    assert "| 42 s (CPU" in perf


PY_BLOCKS = [code for lang, code in blocks() if lang == "python"]


@pytest.mark.parametrize("index", range(len(PY_BLOCKS)))
def test_python_block_runs_on_its_own(index, tmp_path, monkeypatch):
    """Each Python block in a fresh namespace and folder (the slow test runs them in order).

    The real-time block loads ``run/weights.npz``, which the shell steps above it write; here
    the built-in Table 1 network stands in.
    """
    from frictionnet.estimators import NetworkEstimator

    code = PY_BLOCKS[index]
    monkeypatch.chdir(tmp_path)
    if '"run/weights.npz"' in code and "train_network" not in code:
        (tmp_path / "run").mkdir()
        NetworkEstimator.table1().save(tmp_path / "run" / "weights.npz")
    namespace: dict = {"__name__": "__readme__"}
    exec(compile(code, f"README.md python block {index + 1}", "exec"), namespace)
    if "train_network" in code:
        result, comparison = namespace["result"], namespace["comparison"]
        assert Path(result.weights_path).resolve() == (tmp_path / "run20" / "weights.npz"
                                                       ).resolve()
        assert (tmp_path / "train20.csv").is_file() and (tmp_path / "train20.json").is_file()
        assert (tmp_path / "patterns20.csv").is_file()
        assert (tmp_path / "patterns20.json").is_file()
        assert not (tmp_path / "patterns20.png").exists()  # the figure only with plot_path
        assert result.config.optimizer.name == "lm" and result.config.validation.restarts == 2
        # the in-memory block: both models fitted, R² on the held-out block
        held = namespace["held"]
        for name in ("stribeck", "net"):
            model = namespace[name]
            assert 0.5 < model.score(held, held["friction"]) <= 1.0, name
        # the compensation works: CCNN well below CC on the paper trajectory
        assert comparison.ratio("ccnn", "cc") < 0.3
    if "fn.identify(" in code:
        res = namespace["res"]
        assert res.value("valve_gain") == pytest.approx(7.86e-8, rel=0.05)
        assert (tmp_path / "stand-in-twin.toml").is_file()


def _fresh_folder(dst: Path) -> Path:
    """A copy of the repository's tracked files (what a fresh clone holds)."""
    for f in _tracked():
        src, out = ROOT / f, dst / f
        out.parent.mkdir(parents=True, exist_ok=True)
        if src.is_symlink():
            os.symlink(os.readlink(src), out)
        elif src.is_file():
            shutil.copy2(src, out)
    return dst


@pytest.mark.slow
def test_readme_runs_in_order_in_one_fresh_folder(tmp_path):
    folder = _fresh_folder(tmp_path / "clone")
    bindir = tmp_path / "bin"
    bindir.mkdir()
    wrapper = bindir / "frictionnet"         # what `source .venv/bin/activate` puts on PATH
    wrapper.write_text(f'#!/bin/sh\nexec "{sys.executable}" -m frictionnet "$@"\n')
    wrapper.chmod(0o755)
    env = {**os.environ, "PATH": f"{bindir}{os.pathsep}{os.environ.get('PATH', '')}",
           "PYTHONPATH": str(ROOT) + (os.pathsep + os.environ["PYTHONPATH"]
                                      if os.environ.get("PYTHONPATH") else "")}
    printed = {}
    for kind, step in commands():
        if kind == "sh":
            cmd = ["bash", "-c", shlex.join(step)]
            label = shlex.join(step)
        else:
            cmd = [sys.executable, "-c", step]
            label = "python block:\n" + step
        proc = subprocess.run(cmd, cwd=folder, env=env, capture_output=True, text=True,
                              stdin=subprocess.DEVNULL, check=False)
        assert proc.returncode == 0, f"{label}\nexit {proc.returncode}\n{proc.stderr[-3000:]}"
        assert "Traceback" not in proc.stderr, label
        if kind == "sh":
            printed[" ".join(step[:2])] = proc.stdout
    for name in ("demo-output/report.md", "mylog.csv", "twin.toml", "twin.json", "identify.png",
                 "patterns.csv", "run/weights.npz", "compare.json", "eval.json",
                 "eval/fig18_cc_vs_ccnn_tracking_error.png",
                 "eval-ref/fig18_cc_vs_ccnn_tracking_error.png", "friction_nn.h",
                 "emps.csv", "emps-compare.json", "emps-model", "rig-patterns.csv",
                 "rig-run/weights.npz", "rig_friction_nn.h", "run20/weights.npz",
                 "stand-in-twin.toml"):
        assert (folder / name).exists(), name
    # the twin of "Bring your own rig": the 40 s log pins the valve gain and the dead zone
    from frictionnet.rig import load_rig

    truth = load_rig(folder / "docs" / "examples" / "other_rig.toml")
    twin = load_rig(folder / "twin.toml")
    assert twin.cylinder.valve_gain == pytest.approx(truth.cylinder.valve_gain, rel=0.05)
    assert abs(twin.valve.cd_V - truth.valve.cd_V) < 0.1
    assert "cylinder.mass_kg" in twin.provenance.identified
    assert "closed loop: fit tracking error" in printed["frictionnet identify"]
    assert "twin.toml" in (folder / "eval.json").read_text()
    for fig in ("byor_identify_validation.png", "byor_twin_tracking.png"):
        assert (ROOT / "docs" / "figures" / fig).stat().st_size > 10_000
