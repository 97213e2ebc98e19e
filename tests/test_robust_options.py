"""Options validated up front: every numeric option of every command is refused
by the parser when out of its range (negative seeds, inf, NaN, zero counts), before any work,
with one line naming the option; a metadata sidecar nested too deeply is refused naming it.
Global options are accepted before and after the command."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest
from _robust import assert_refused, leftovers, run_main, tree

from frictionnet._version import __version__

BASE = {
    "simulate": ["simulate", "--out", "@/O.csv", "--no-plot"],
    "prepare": ["prepare", "@/LOG.csv", "--out", "@/O.csv", "--no-plot"],
    "fit-baseline": ["fit-baseline", "@/P.csv"],
    "train": ["train", "@/P.csv", "--out", "@/RUN"],
    "evaluate": ["evaluate", "--weights", "@/W.npz"],
    "stability": ["stability"],
    "demo": ["demo", "--out", "@/D"],
}

CASES = [
    ("train", "--seed", "-1"), ("train", "--seed", "4294967296"), ("train", "--seed", "1.5"),
    ("train", "--target-error", "inf"), ("train", "--target-error", "nan"),
    ("train", "--lr", "nan"), ("train", "--lr", "-0.1"), ("train", "--momentum", "1.5"),
    ("train", "--validation-fraction", "1"), ("train", "--max-iterations", "0"),
    ("train", "--restarts", "0"), ("train", "--devices", "0"),
    ("simulate", "--seed", "-1"), ("simulate", "--ts", "0"), ("simulate", "--ts", "inf"),
    ("simulate", "--duration", "nan"), ("simulate", "--substeps", "0"),
    ("simulate", "--lambda", "-25"), ("simulate", "--amplitude", "inf"),
    ("evaluate", "--seed", "-3"), ("evaluate", "--ts", "-0.001"), ("evaluate", "--kp", "nan"),
    ("evaluate", "--kd", "0"), ("evaluate", "--amplitude", "-0.3"),
    ("stability", "--kp", "-500"), ("stability", "--area", "inf"),
    ("stability", "--friction-error", "-1"), ("stability", "--lambda", "0"),
    ("fit-baseline", "--decimate", "0"), ("fit-baseline", "--min-speed", "-1"),
    ("fit-baseline", "--smooth-velocity", "0"),
    ("prepare", "--decimate", "0"), ("prepare", "--mass", "nan"), ("prepare", "--area", "0"),
    ("prepare", "--window", "-5"), ("prepare", "--edge", "-1"),
    ("demo", "--seed", "-1"), ("demo", "--target-error", "inf"), ("demo", "--restarts", "0"),
    ("demo", "--max-iterations", "-1"), ("demo", "--duration", "inf"),
]


@pytest.mark.parametrize("cmd, option, value", CASES, ids=[f"{c}{o}={v}" for c, o, v in CASES])
def test_bad_numeric_option_refused_before_any_work(cmd: str, option: str, value: str, d: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    before = tree(d)
    argv = [a.replace("@", str(d)) for a in BASE[cmd]] + [option, value]
    t0 = time.perf_counter()
    status, out, err = run_main(argv, capsys)
    assert_refused(status, err, cmd, [option, value])
    assert time.perf_counter() - t0 < 5.0           # refused by the parser, no run
    assert out == "" and tree(d) == before and not leftovers(d)


def _nested(depth: int) -> str:
    return '{"format": "frictionnet-log", "rig": ' + "[" * depth + "]" * depth + "}"


@pytest.mark.parametrize("argv, sidecar", [
    (["prepare", "@/LOG.csv", "--out", "@/O.csv", "--no-plot"], "LOG.json"),
    (["train", "@/P.csv", "--out", "@/RUN"], "P.json"),
    (["fit-baseline", "@/P.csv"], "P.json"),
], ids=["prepare", "train", "fit-baseline"])
def test_deeply_nested_sidecar_refused(argv: list[str], sidecar: str, d: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    """A LOG.json/PATTERNS.json nested 100 000 deep (RecursionError in json) is exit 2."""
    (d / sidecar).write_text(_nested(100_000))
    before = tree(d)
    status, out, err = run_main([a.replace("@", str(d)) for a in argv], capsys)
    assert_refused(status, err, argv[0], [sidecar, "nested"])
    assert tree(d) == before and not leftovers(d)


def test_huge_sidecar_refused(d: Path, capsys: pytest.CaptureFixture[str],
                              monkeypatch: pytest.MonkeyPatch) -> None:
    import frictionnet._io as io

    monkeypatch.setattr(io, "MAX_JSON_BYTES", 1000)
    (d / "LOG.json").write_text(json.dumps({"format": "frictionnet-log", "pad": "x" * 2000}))
    status, _, err = run_main(["prepare", str(d / "LOG.csv"), "--out", str(d / "O.csv")], capsys)
    assert_refused(status, err, "prepare", ["LOG.json", "larger than"])


@pytest.mark.parametrize("argv", [
    ["-q", "stability"], ["stability", "-q"], ["--quiet", "stability", "--kp", "400"],
    ["-v", "stability"], ["stability", "-vv"], ["stability", "--no-progress"],
    ["--progress", "stability"],
])
def test_global_options_before_or_after_the_command(argv: list[str],
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    status, out, err = run_main(argv, capsys)
    assert status == 0, err
    assert "λmin" in out or "lambda" in out.lower()


def test_quiet_after_command_overrides_nothing_given_before(d: Path,
                                                            capsys: pytest.CaptureFixture[str]
                                                            ) -> None:
    """``-q`` after the command silences messages (restart progress) just as before it."""
    for argv in (["-q", "train"], ["train", "-q"]):
        status, out, err = run_main([*argv, str(d / "P.csv"), "--out", str(d / argv[0]),
                                     "--max-iterations", "3", "--restarts", "2"], capsys)
        assert status == 0, err
        assert err == "" and "weights" in out


@pytest.mark.parametrize("flag", ["-V", "--version"])
def test_version(flag: str, capsys: pytest.CaptureFixture[str]) -> None:
    status, out, _ = run_main([flag], capsys)
    assert status == 0 and out.strip() == f"frictionnet {__version__}"
