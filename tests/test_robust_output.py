"""Quiet, conventional output: results on stdout, messages on stderr, progress bars
only on a terminal (or ``--progress``) and never on stdout; ``-q`` silences messages; library
calls print nothing; commands say where every output went."""

from __future__ import annotations

from pathlib import Path

import pytest
from _helpers import synthetic_patterns
from _robust import leftovers, make_inputs, run_cli, run_main

SMALL_DEMO = ["--duration", "8", "--restarts", "1", "--max-iterations", "30", "--no-sweep"]


@pytest.fixture(scope="module")
def inputs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = make_inputs(tmp_path_factory.mktemp("inputs"))
    synthetic_patterns(1000).to_csv(d / "S.csv", index=False)
    return d


@pytest.mark.parametrize("extra", [[], pytest.param(["--progress"], marks=pytest.mark.slow)],
                         ids=["piped", "piped-progress"])
def test_piped_demo_output_is_small_and_readable(extra: list[str], tmp_path: Path) -> None:
    """``frictionnet demo > out.txt 2> err.txt``: a few lines, no bar redraws on stdout."""
    proc = run_cli([*extra, "demo", "--out", str(tmp_path / "D"), *SMALL_DEMO], timeout=600)
    out, err = proc.stdout.decode(), proc.stderr.decode()
    assert proc.returncode == 0, err[-2000:]
    assert "\r" not in out and out.count("\n") <= 3, out
    assert out.startswith("RMS tracking error: CC ") and f"wrote {tmp_path / 'D'}/" in out
    assert "[1/5] simulate" in err and "[5/5] evaluate" in err
    if extra:      # asked for: the bar goes to stderr, still not to stdout
        assert "\r" in err
    else:
        assert "\r" not in err and len(out) + len(err) <= 2000
    assert len(out) + len(err) <= 20_000
    assert (tmp_path / "D" / "report.md").is_file() and not leftovers(tmp_path)


def test_quiet_demo_prints_only_results(tmp_path: Path) -> None:
    proc = run_cli(["demo", "-q", "--out", str(tmp_path / "D"), *SMALL_DEMO], timeout=600)
    assert proc.returncode == 0, proc.stderr.decode()[-2000:]
    assert proc.stderr == b"" and proc.stdout.startswith(b"RMS tracking error")


def test_library_calls_print_nothing(d: Path, capfd: pytest.CaptureFixture[str]) -> None:
    import frictionnet as fn

    capfd.readouterr()
    from frictionnet.network import StoppingConfig, TrainConfig, ValidationConfig

    res = fn.train_network(d / "S.csv", TrainConfig(stopping=StoppingConfig(max_iterations=30),
                                                    validation=ValidationConfig(restarts=2)),
                           out_dir=d / "RUN")
    patterns = fn.prepare(d / "LOG.csv", d / "Q.csv")
    cap = capfd.readouterr()
    assert cap.out == "" and cap.err == ""
    assert res.weights_path == d / "RUN" / "weights.npz" and len(patterns) > 100


def test_train_says_where_every_output_went(d: Path, capsys: pytest.CaptureFixture[str]
                                            ) -> None:
    status, out, err = run_main(["train", str(d / "S.csv"), "--out", str(d / "RUN"),
                                 "--max-iterations", "20", "--restarts", "2"], capsys)
    assert status == 0, err
    listed = [line.split(":", 1)[1].strip() for line in out.splitlines()
              if line.startswith("  ") and ":" in line]
    names = {Path(p).name for p in listed}
    assert {"weights.npz", "training_curve.png", "friction_validation.png",
            "train_summary.json"} <= names
    for p in listed:
        assert list(Path(p).parent.glob(Path(p).name)), p        # every listed path exists
    tb = out.split("TensorBoard: tensorboard --logdir ")[1].split()[0]
    assert Path(tb) == d / "RUN" and Path(tb).is_dir()
    kept = out.split("kept restart: ")[1].rstrip(")\n").strip()
    assert list(Path(kept).glob("events.out.tfevents.*"))      # the folder that exists
    assert "frictionnet-tmp" not in out and not leftovers(d)


def test_train_single_run_tensorboard_hint_exists(d: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    status, out, _ = run_main(["train", str(d / "S.csv"), "--out", str(d / "R1"),
                               "--max-iterations", "10"], capsys)
    assert status == 0
    tb = Path(out.split("TensorBoard: tensorboard --logdir ")[1].split()[0])
    assert list(tb.glob("events.out.tfevents.*"))


def test_evaluate_says_what_it_wrote(d: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status, out, err = run_main(["evaluate", "--weights", str(d / "W.npz"), "--no-second",
                                 "--json", str(d / "M.json"), "--plots", str(d / "figs")],
                                capsys)
    assert status == 0, err
    line = out.strip().splitlines()[-1]
    assert line == f"wrote metrics {d / 'M.json'}, figures in {d / 'figs'}/"
    assert (d / "M.json").is_file() and list((d / "figs").glob("*.png"))


@pytest.mark.parametrize("argv, name", [
    (["fit-baseline", "@/P.csv", "--json", "@/B.json"], "B.json"),
    (["stability", "--json", "@/S.json"], "S.json"),
    (["export", "@/W.npz", "--format", "c", "--out", "@/w.h"], "w.h"),
], ids=["fit-baseline", "stability", "export"])
def test_commands_say_what_they_wrote(argv: list[str], name: str, d: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    status, out, err = run_main([a.replace("@", str(d)) for a in argv], capsys)
    assert status == 0, err
    assert f"wrote {d / name}" in out and (d / name).is_file()
