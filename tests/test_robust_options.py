"""Options validated up front: every numeric option of every command is refused by the parser
when out of its range (negative seeds, inf, NaN, zero counts) or absurd though finite
(``--lambda 1e308``, ``--lr 1e308``), malformed lists and conflicting options too, before any
work, with one line naming the option; a metadata sidecar nested too deeply is refused naming
it. Global options are accepted before and after the command, also a nested one (``rig show``),
and ``-v``/``-vv`` add real information."""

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


# ----------------------------------------------------------------------------- absurd values
#: (command, option, value, words the one-line message holds): finite but absurd values and
#: malformed lists, refused before any work
ABSURD = [
    ("train", "--lr", "1e308", ["--lr", "1e+308", "(0, 100]"]),
    ("train", "--lr", "1000", ["--lr", "(0, 100]"]),
    ("train", "--hidden", "4,,4", ["--hidden", "'4,,4'"]),
    ("train", "--hidden", "4,", ["--hidden", "'4,'"]),
    ("train", "--inputs", "force,,velocity", ["--inputs", "'force,,velocity'"]),
    ("simulate", "--lambda", "1e308", ["--lambda", "1e+308"]),
    ("simulate", "--lambda", "2500", ["--lambda", "≤ 2000 1/s"]),
    ("simulate", "--ts", "10", ["--ts 10", "kp_per_s"]),
    ("evaluate", "--lambda", "1e308", ["--lambda", "1e+308"]),
    ("evaluate", "--kp", "1e308", ["--kp", "1e+308"]),
    ("evaluate", "--kd", "1e308", ["--kd", "1e+308"]),
    ("stability", "--lambda", "1e308", ["--lambda", "1e+308"]),
    ("stability", "--kp", "1e12", ["--kp", "1e+12"]),
    ("stability", "--kd", "1e10", ["--kd", "1e+10"]),
]


@pytest.mark.parametrize("cmd, option, value, needles", ABSURD,
                         ids=[f"{c}{o}={v}" for c, o, v, _ in ABSURD])
def test_absurd_but_finite_option_refused_up_front(cmd: str, option: str, value: str,
                                                   needles: list[str], d: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    """``--lambda 1e308`` ran an all-faulted simulation with exit 0, ``--lr 1e308`` crashed
    in training, ``--hidden 4,,4`` was read as 4,4: now each is one line, exit 2, at once."""
    before = tree(d)
    argv = [a.replace("@", str(d)) for a in BASE[cmd]] + [option, value]
    t0 = time.perf_counter()
    status, out, err = run_main(argv, capsys)
    assert_refused(status, err, cmd, needles)
    assert time.perf_counter() - t0 < 5.0
    assert out == "" and tree(d) == before and not leftovers(d)


#: options of the commands that were parsed as bare int/float (negative seeds, NaN windows)
TYPED = [
    (["identify", "@/LOG.csv", "--out", "@/t.toml"], "--seed", "-1"),
    (["identify", "@/LOG.csv", "--out", "@/t.toml"], "--window", "nan"),
    (["identify", "@/LOG.csv", "--out", "@/t.toml"], "--refine-window", "-0.1"),
    (["identify", "@/LOG.csv", "--out", "@/t.toml"], "--refine-min-speed", "inf"),
    (["compare", "@/P.csv", "--json", "@/c.json"], "--seed", "-5"),
    (["compare", "@/P.csv", "--json", "@/c.json"], "--seed", "99999999999"),
    (["compare", "@/P.csv", "--json", "@/c.json"], "--holdout", "nan"),
    (["compare", "@/P.csv", "--json", "@/c.json"], "--folds", "1"),
    (["compare", "@/P.csv", "--json", "@/c.json"], "--restarts", "0"),
    (["rig", "show", "@/R.toml"], "--friction-error", "nan"),
]


@pytest.mark.parametrize("argv, option, value", TYPED,
                         ids=[f"{a[0]}{o}={v}" for a, o, v in TYPED])
def test_option_types_of_identify_compare_and_rig_show(argv: list[str], option: str,
                                                       value: str, d: Path,
                                                       capsys: pytest.CaptureFixture[str]
                                                       ) -> None:
    assert run_main(["rig", "init", "--out", str(d / "R.toml")], capsys)[0] == 0
    before = tree(d)
    status, out, err = run_main([a.replace("@", str(d)) for a in argv] + [option, value],
                                capsys)
    assert_refused(status, err, " ".join(argv[:2]) if argv[0] == "rig" else argv[0],
                   [option, value])
    assert out == "" and tree(d) == before


@pytest.mark.parametrize("cmd", ["simulate", "prepare"])
def test_plot_and_no_plot_together_are_refused(cmd: str, d: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    before = tree(d)
    argv = [a.replace("@", str(d)) for a in BASE[cmd] if a != "--no-plot"]
    status, _, err = run_main([*argv, "--plot", str(d / "f.png"), "--no-plot"], capsys)
    assert_refused(status, err, cmd, ["--no-plot", "not allowed with", "--plot"])
    assert tree(d) == before


@pytest.mark.parametrize("argv", [
    ["rig", "show", "@/R.toml", "-q"], ["rig", "show", "-q", "@/R.toml"],
    ["rig", "show", "@/R.toml", "--no-progress"], ["rig", "init", "--out", "@/R2.toml", "-v"],
    ["datasets", "list", "-v"], ["datasets", "path", "emps", "-q"],
    ["datasets", "list", "--progress"], ["-q", "datasets", "list"],
], ids=lambda a: "_".join(a).replace("@/", ""))
def test_global_options_after_nested_commands(argv: list[str], d: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    """The README says the global options are accepted anywhere: also after ``rig show``
    and ``datasets list`` (they used to exit 2)."""
    assert run_main(["rig", "init", "--out", str(d / "R.toml")], capsys)[0] == 0
    status, out, err = run_main([a.replace("@", str(d)) for a in argv], capsys)
    assert status == 0, err
    assert out.strip()


def test_verbose_adds_real_information_to_train(d: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    """-v: the data, the settings and each restart's result; -vv: the iteration trace."""
    errs = {}
    for k, flags in enumerate(([], ["-v"], ["-vv"])):
        status, _, err = run_main(["train", str(d / "P.csv"), "--out", str(d / f"RUN{k}"),
                                   "--max-iterations", "20", "--restarts", "2", *flags],
                                  capsys)
        assert status == 0, err
        errs[k] = err
    assert "patterns; training part" not in errs[0]
    assert "patterns; training part" in errs[1] and "optimizer sgd (lr 0.5" in errs[1]
    assert "restart 1 (seed 0): " in errs[1] and "kept restart" in errs[1]
    assert "trace.network: restart 1 iteration" not in errs[1]
    assert "trace.network: restart 1 iteration" in errs[2]
    assert len(errs[0].splitlines()) < len(errs[1].splitlines()) < len(errs[2].splitlines())


def test_quiet_train_prints_no_message(d: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status, out, err = run_main(["-q", "train", str(d / "P.csv"), "--out", str(d / "R"),
                                 "--max-iterations", "5", "-v"], capsys)
    assert status == 0 and "weights" in out
    assert "patterns; training part" not in err
