"""`prepare` never writes patterns that the toolkit later refuses: too few rows after the
spoiled edges, values outside the patterns reader's bounds, settings the sidecar validator
refuses; and it warns when a command (compare) would refuse them.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from _robust import assert_refused, leftovers, run_main, tree
from _synthlog import A_M2, M_KG, make_log

from frictionnet.data import LogData, make_patterns, read_patterns
from frictionnet.errors import InputError

AREA = ["--mass", str(M_KG), "--area", str(A_M2)]


def test_too_few_patterns_after_the_edges_are_refused(tmp_path: Path, capsys) -> None:
    make_log(tmp_path / "LOG.csv", n=115)         # 50 edge rows each end leave 15
    before = tree(tmp_path)
    status, _, err = run_main(["prepare", str(tmp_path / "LOG.csv"), "--out",
                               str(tmp_path / "P.csv")], capsys)
    err = "\n".join(ln for ln in err.splitlines() if not ln.startswith("warning:"))
    assert_refused(status, err, "prepare", [str(tmp_path / "LOG.csv"), "only 15 patterns",
                                            "100 edge rows", "need at least 20"])
    assert tree(tmp_path) == before and leftovers(tmp_path) == []


def test_patterns_compare_would_refuse_are_written_with_a_warning(tmp_path: Path,
                                                                   capsys) -> None:
    make_log(tmp_path / "LOG.csv", n=300, ts_s=5e-3)   # 1 s kept: the velocity changes sign
    status, _, err = run_main(["prepare", str(tmp_path / "LOG.csv"), "--out",
                               str(tmp_path / "P.csv"), "--cutoff-hz", "20", "--no-plot"],
                              capsys)
    assert status == 0, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert lines == [f"warning: {tmp_path / 'LOG.csv'}: only 200 patterns: compare needs at "
                     "least 250 (its default split); fit-baseline and train accept them"]
    md = json.loads((tmp_path / "P.json").read_text())
    assert md["warnings"] == [lines[0].split(": ", 2)[2]]
    # ... and compare does refuse them, fit-baseline does not
    status, _, err = run_main(["compare", str(tmp_path / "P.csv"), "--json",
                               str(tmp_path / "c.json")], capsys)
    assert_refused(status, err, "compare", ["too few to compare"])
    assert run_main(["fit-baseline", str(tmp_path / "P.csv")], capsys)[0] == 0


def test_implausible_pattern_values_are_not_written() -> None:
    # an in-memory log (no read_log plausibility check) whose logged force has a 1e12 N
    # glitch: the filtered force and the friction target leave the patterns reader's bounds
    # (±1e9 N); make_patterns refuses, naming the pattern row and the column
    n = 4000
    t = np.arange(n) * 1e-3
    y = 0.1 * np.sin(2 * np.pi * 0.5 * t)
    force = 250.0 * np.tanh(np.gradient(y, t) / 0.005)
    force[2000] = 1e12
    log = LogData(path=None, frame=pd.DataFrame({"t": t, "y": y, "force": force}),
                  sample_period_s=1e-3, info={"source": "glitch"})
    with pytest.raises(InputError) as err:
        make_patterns(log, mass_kg=20.0)
    msg = str(err.value)
    assert msg.startswith("glitch: the patterns: pattern "), msg
    assert "column 'force'" in msg and "is not a plausible force" in msg
    assert "not written" in msg


def test_what_prepare_writes_reads_back(tmp_path: Path, capsys) -> None:
    make_log(tmp_path / "LOG.csv", n=3000)
    for extra in ([], ["--decimate", "3"], ["--method", "savgol"], ["--estimate-mass"]):
        out = tmp_path / f"P{len(extra)}.csv"
        args = extra if extra != ["--estimate-mass"] else [*extra]
        assert run_main(["-q", "prepare", str(tmp_path / "LOG.csv"), "--out", str(out),
                         "--no-plot", *args], capsys)[0] == 0
        p = read_patterns(out)
        assert len(p) >= 20 and p.metadata["format"] == "frictionnet-patterns"
