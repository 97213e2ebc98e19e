"""The project stands alone: docs/SPEC.md is the reference, every citation of it names a section
that exists, and nothing points outside the repository."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).parents[1]
SPEC = ROOT / "docs" / "SPEC.md"
_TEXT_SUFFIXES = {".py", ".md", ".ipynb", ".toml", ".txt", ".cfg", ".json", ".h"}
_OUTSIDE = ("../" + "shared", "/work/" + "shared", "seed-" + "paper")


def _project_files() -> list[Path]:
    files = [ROOT / "README.md", ROOT / "Makefile", ROOT / "pyproject.toml"]
    for folder in ("frictionnet", "tests", "scripts", "notebooks", "datasets", "docs"):
        files += [p for p in (ROOT / folder).rglob("*")
                  if p.is_file() and p.suffix in _TEXT_SUFFIXES and "__pycache__" not in p.parts]
    return [p for p in files if p.is_file()]


def _spec_sections() -> set[str]:
    heads = re.findall(r"^#{2,3} (?:Appendix )?([0-9A-Z]+(?:\.[0-9]+)?)\.? ", SPEC.read_text(),
                       flags=re.MULTILINE)
    return set(heads)


def test_spec_has_the_sections_the_code_cites():
    assert {"1", "2", "3", "4", "5", "6", "7", "8", "9", "8.2", "8.5", "8.7"} <= _spec_sections()


def test_every_spec_citation_names_an_existing_section():
    sections = _spec_sections()
    cite = re.compile(r"SPEC(?:\.md)?\s*§\s*([0-9]+(?:\.[0-9]+)?)(?:\s*[–-]\s*([0-9]+))?")
    bad = []
    for path in _project_files():
        for k, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            for m in cite.finditer(line):
                for sec in filter(None, m.groups()):
                    if sec not in sections:
                        bad.append(f"{path.relative_to(ROOT)}:{k}: §{sec}")
    assert not bad, bad


def test_nothing_refers_outside_the_repository():
    hits = [f"{p.relative_to(ROOT)}: {word}" for p in _project_files()
            for word in _OUTSIDE if word in p.read_text(errors="replace")]
    assert not hits, hits


# "issue N", "issue_N", "#N" with N a number: a tracker that is not in the repository (built
# from pieces so that this file does not match itself)
_TRACKER_REF = re.compile("(?<![a-z])" + "issues?" + r"[\s_]*(?:no\.?\s*)?#?\s*\d+"
                          + r"|(?:^|[\s(])" + "#" + r"\d+(?![-\w])", re.IGNORECASE)


def test_nothing_cites_an_issue_number():
    """Code, docs and test names explain themselves: no reference to an issue tracker's
    numbers (Markdown anchors such as ``(#1-what-the-toolkit-is-for)`` are not references)."""
    hits = [f"{p.relative_to(ROOT)}:{k}: {line.strip()[:80]}" for p in _project_files()
            for k, line in enumerate(p.read_text(errors="replace").splitlines(), 1)
            if _TRACKER_REF.search(line)]
    hits += [str(p.relative_to(ROOT)) for p in _project_files()
             if _TRACKER_REF.search(str(p.relative_to(ROOT)))]
    assert not hits, hits


def test_readme_names_the_paper_and_points_to_the_spec():
    text = (ROOT / "README.md").read_text()
    assert "an ASME paper (2006)" in text
    assert "](docs/SPEC.md)" in text
    spec = SPEC.read_text()
    # the corrections the project rests on are stated with their reason
    for printed in ("`ṗΔ = A f(y) ẏ + Ks g u`", "`u − ce`", "−2t⁷ + 7t⁶ − 8.4t⁵ + 3.5t⁴"):
        assert printed in spec
    assert spec.count("*Correction") >= 3


_GLOBAL = {"-h", "--help", "-q", "--quiet", "-v", "--verbose", "--progress", "--no-progress"}


def _command_options() -> dict[str, set[str]]:
    import argparse

    from frictionnet.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    out = {}
    for name, p in sub.choices.items():
        opts = {s for a in p._actions for s in a.option_strings if s.startswith("--")}
        nested = [a for a in p._actions if isinstance(a, argparse._SubParsersAction)]
        for a in nested:  # e.g. `datasets list|path`: the actions are named instead
            opts |= set(a.choices)
        out[name] = opts - _GLOBAL
    return out


def test_spec_commands_table_lists_every_command_and_option():
    """docs/SPEC.md §8.2 describes the CLI as it is: each command has a row naming each option."""
    text = SPEC.read_text()
    table = text[text.index("### 8.2 Commands"):text.index("### 8.3")]
    rows = [line for line in table.splitlines() if line.startswith("| `frictionnet ")]
    missing = []
    for command, options in _command_options().items():
        # a command with sub-commands (`rig init`, `rig show`) may take one row each
        row = " ".join(r for r in rows if r.startswith(f"| `frictionnet {command} ")) or None
        if row is None:
            missing.append(command)
            continue
        missing += [f"{command} {o}" for o in sorted(options)
                    if not re.search(re.escape(o) + r"(?![\w-])", row)]
    assert not missing, f"docs/SPEC.md §8.2 lacks: {missing}"


def test_spec_documents_the_global_options():
    text = SPEC.read_text()
    table = text[text.index("### 8.2 Commands"):text.index("### 8.3")]
    for opt in ("-q/--quiet", "-v/--verbose", "--progress/--no-progress", "-V"):
        assert opt in table


def test_spec_python_blocks_run(tmp_path, monkeypatch):
    """docs/SPEC.md's Python examples run as written (the API they show is the API)."""
    blocks = re.findall(r"^```python\n(.*?)^```", SPEC.read_text(encoding="utf-8"),
                        flags=re.S | re.M)
    assert blocks
    monkeypatch.chdir(tmp_path)
    for i, code in enumerate(blocks):
        exec(compile(code, f"docs/SPEC.md python block {i + 1}", "exec"),
             {"__name__": "__spec__"})
