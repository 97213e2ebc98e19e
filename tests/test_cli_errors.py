"""Bad input to every command (docs/SPEC.md §8): exit status 2, ONE line on stderr naming the
file and the line/column or the option, and nothing written, replaced or left behind (no partial
output, no temporary files, no half run folder).

Cases are the ones a user produces: broken CSVs, clashing output paths, corrupt weights files,
out-of-range options. Everything runs in-process through `frictionnet.cli.main`.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from _synthlog import make_log

from frictionnet._io import TMP_TAG
from frictionnet.cli import main
from frictionnet.estimators import TABLE1

Setup = Callable[[Path], None] | None


@pytest.fixture(scope="module")
def base(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A good log (LOG.csv), its patterns (P.csv + P.json) and weights (W.npz, W.json)."""
    d = tmp_path_factory.mktemp("base")
    make_log(d / "LOG.csv", n=500, sidecar=False)
    assert main(["prepare", str(d / "LOG.csv"), "--out", str(d / "P.csv"), "--no-plot",
                 "--mass", "20.66", "--area", "7.6576e-4"]) == 0  # no LOG.json: say them
    TABLE1.save(d / "W.npz")
    TABLE1.save(d / "W.json")
    return d


def _tree(d: Path) -> dict[str, bytes | None]:
    return {str(p.relative_to(d)): (p.read_bytes() if p.is_file() else None)
            for p in sorted(d.rglob("*"))}


def _check(tmp_path: Path, base: Path, capsys: pytest.CaptureFixture[str], setup: Setup,
           argv: list[str], needles: list[str]) -> None:
    for f in base.iterdir():
        shutil.copy(f, tmp_path / f.name)
    if setup is not None:
        setup(tmp_path)
    before = _tree(tmp_path)
    capsys.readouterr()
    try:
        status = main([a.replace("@", str(tmp_path)) for a in argv])
    except SystemExit as exc:  # usage errors are reported by argparse
        status = exc.code
    err = capsys.readouterr().err.strip()
    assert status == 2, err
    assert err and "\n" not in err, err
    assert err.startswith(f"frictionnet {argv[0]}: error: "), err
    for needle in needles:
        assert needle in err, err
    assert _tree(tmp_path) == before  # nothing new, nothing changed, no temp files


# ----------------------------------------------------------------------- file makers
def _log_lines(d: Path) -> list[str]:
    return (d / "LOG.csv").read_text().splitlines()


def _write(name: str, text: Callable[[Path], str | bytes]) -> Callable[[Path], None]:
    def make(d: Path) -> None:
        content = text(d)
        if isinstance(content, bytes):
            (d / name).write_bytes(content)
        else:
            (d / name).write_text(content)
    return make


def _lines(d: Path, edit: Callable[[list[str]], list[str]]) -> str:
    return "\n".join(edit(_log_lines(d))) + "\n"


def _extra_field(lines: list[str]) -> list[str]:
    lines[5] += ",9"
    return lines


def _blank_line(lines: list[str]) -> list[str]:
    return [*lines[:100], "", *lines[100:]]


def _dup_y(lines: list[str]) -> list[str]:
    return [lines[0] + ",y", *(ln + ",0.5" for ln in lines[1:])]


def _npz(**change: object) -> Callable[[Path], None]:
    def make(d: Path) -> None:
        with np.load(d / "W.npz") as z:
            arrays = {k: z[k] for k in z.files}
        for k, v in change.items():
            if v is None:
                arrays.pop(k)
            else:
                arrays[k] = v
        np.savez(d / "X.npz", **arrays)
    return make


def _wjson(**change: object) -> Callable[[Path], None]:
    def make(d: Path) -> None:
        raw = json.loads((d / "W.json").read_text())
        raw.update(change)
        (d / "X.json").write_text(json.dumps(raw))
    return make


def _mkdir(name: str) -> Callable[[Path], None]:
    return lambda d: (d / name).mkdir()


def _run_dir_with_old_weights(d: Path) -> None:
    (d / "RUN").mkdir()
    TABLE1.save(d / "RUN" / "weights.npz")


PREP = ["prepare", "@/X.csv", "--out", "@/OUT.csv"]
PREP_LOG = ["prepare", "@/LOG.csv", "--out", "@/OUT.csv"]
TRAIN = ["train", "@/P.csv", "--out", "@/RUN", "--max-iterations", "5", "--no-progress"]
EVAL = ["evaluate", "--weights", "@/W.npz", "--no-second"]

# (id, setup, argv, substrings of the message)
CASES: list[tuple[str, Setup, list[str], list[str]]] = [
    # ---- prepare: malformed logs
    ("prepare-binary-garbage", _write("X.csv", lambda d: bytes(range(256)) * 8), PREP,
     ["X.csv", "line 1", "UTF-8"]),
    ("prepare-semicolon-csv", _write("X.csv", lambda d: _lines(
        d, lambda ls: [ln.replace(",", ";") for ln in ls])), PREP,
     ["X.csv", "line 1", "semicolon-delimited", "';'"]),
    ("prepare-decimal-comma", _write("X.csv", lambda d: _lines(
        d, lambda ls: [ln.replace(",", ";").replace(".", ",") for ln in ls])), PREP,
     ["X.csv", "line 1", "semicolon-delimited", "decimal"]),
    ("prepare-extra-field", _write("X.csv", lambda d: _lines(d, _extra_field)), PREP,
     ["X.csv", "line 6", "7 fields", "header (line 1) has 6"]),
    ("prepare-blank-line", _write("X.csv", lambda d: _lines(d, _blank_line)), PREP,
     ["X.csv", "line 101", "empty row"]),
    ("prepare-duplicate-column", _write("X.csv", lambda d: _lines(d, _dup_y)), PREP,
     ["X.csv", "line 1", "duplicate column name 'y'", "columns 2 and 7"]),
    ("prepare-duplicate-pa", _write("X.csv", lambda d: _lines(
        d, lambda ls: [ls[0].replace("pb", "pa"), *ls[1:]])), PREP,
     ["X.csv", "duplicate column name 'pa'"]),
    ("prepare-nan-message-plain-float", _write("X.csv", lambda d: _lines(
        d, lambda ls: [*ls[:4], "nan" + ls[4][ls[4].index(","):], *ls[5:]])), PREP,
     ["X.csv", "line 5", "column 't'", "nan is not a finite number"]),
    ("prepare-log-is-folder", _mkdir("X.csv"), PREP, ["X.csv", "directory"]),
    ("prepare-sidecar-binary", _write("LOG.json", lambda d: b"\xff\xfe\x00garbage"),
     PREP_LOG, ["LOG.json", "UTF-8"]),
    # ---- prepare: options
    ("prepare-same-source-twice", None, [*PREP_LOG, "--column", "pa=y"],
     ["LOG.csv", "--column", "'y'", "'pa'"]),
    ("prepare-unit-for-unread-column", None, [*PREP_LOG, "--unit", "force=kN"],
     ["LOG.csv", "--unit force=kN", "not read"]),
    ("prepare-decimate-zero", None, [*PREP_LOG, "--decimate", "0"], ["--decimate", "≥ 1"]),
    ("prepare-decimate-text", None, [*PREP_LOG, "--decimate", "abc"],
     ["--decimate", "'abc'"]),
    ("prepare-mass-negative", None, [*PREP_LOG, "--mass", "-1"], ["--mass", "> 0"]),
    ("prepare-missing-out", None, ["prepare", "@/LOG.csv"], ["--out", "required"]),
    # ---- prepare: output paths
    ("prepare-plot-is-log", None, [*PREP_LOG, "--plot", "@/LOG.csv"], ["LOG.csv", "--plot"]),
    ("prepare-plot-is-out", None, [*PREP_LOG, "--plot", "@/OUT.csv"], ["OUT.csv", "--plot"]),
    ("prepare-out-sidecar-is-log-sidecar", lambda d: (
        shutil.copy(d / "LOG.csv", d / "X.txt"), (d / "X.json").write_text("{}")),
     ["prepare", "@/X.txt", "--out", "@/X.csv"], ["X.json", "overwrite the input"]),
    ("prepare-out-is-folder", _mkdir("OUT.csv"), PREP_LOG, ["OUT.csv", "--out", "folder"]),
    ("prepare-out-under-a-file", None, ["prepare", "@/LOG.csv", "--out", "@/P.csv/OUT.csv"],
     ["OUT.csv", "--out", "P.csv is a file"]),
    ("prepare-json-sidecar-is-folder", _mkdir("OUT.json"), PREP_LOG,
     ["OUT.json", "folder"]),
    # ---- fit-baseline
    ("fit-binary-garbage", _write("X.csv", lambda d: bytes(range(128, 256)) * 8),
     ["fit-baseline", "@/X.csv"], ["X.csv", "UTF-8"]),
    ("fit-patterns-is-folder", _mkdir("X.csv"), ["fit-baseline", "@/X.csv"],
     ["X.csv", "folder"]),
    ("fit-duplicate-column", _write("X.csv", lambda d: (d / "P.csv").read_text().replace(
        "acceleration", "force", 1)), ["fit-baseline", "@/X.csv"],
     ["X.csv", "line 1", "duplicate column name 'force'"]),
    ("fit-json-is-patterns-sidecar", None, ["fit-baseline", "@/P.csv", "--json", "@/P.json"],
     ["P.json", "--json", "overwrite"]),
    ("fit-json-is-folder", _mkdir("f.json"), ["fit-baseline", "@/P.csv", "--json", "@/f.json"],
     ["f.json", "--json", "folder"]),
    ("fit-min-speed-negative", None, ["fit-baseline", "@/P.csv", "--min-speed", "-1"],
     ["--min-speed", "≥ 0"]),
    ("fit-decimate-zero", None, ["fit-baseline", "@/P.csv", "--decimate", "0"],
     ["--decimate"]),
    ("fit-smooth-velocity-zero", None, ["fit-baseline", "@/P.csv", "--model", "stribeck",
                                        "--smooth-velocity", "0"], ["--smooth-velocity"]),
    # ---- train (all refused before any training or folder creation)
    ("train-too-few-rows", _write("X.csv", lambda d: "\n".join(
        (d / "P.csv").read_text().splitlines()[:6]) + "\n"),
     ["train", "@/X.csv", "--out", "@/RUN", "--no-progress"], ["X.csv", "5 rows", "too few"]),
    ("train-too-few-rows-old-run-kept", lambda d: (_run_dir_with_old_weights(d), _write(
        "X.csv", lambda d: "\n".join((d / "P.csv").read_text().splitlines()[:6]) + "\n")(d)),
     ["train", "@/X.csv", "--out", "@/RUN", "--overwrite", "--no-progress"],
     ["X.csv", "too few"]),
    ("train-lr-zero", None, [*TRAIN, "--lr", "0"], ["--lr", "> 0"]),
    ("train-momentum-one", None, [*TRAIN, "--momentum", "1"], ["--momentum", "[0, 1)"]),
    ("train-validation-fraction-zero", None, [*TRAIN, "--validation-fraction", "0"],
     ["--validation-fraction"]),
    ("train-strategy-unknown", None, [*TRAIN, "--strategy", "bogus"], ["--strategy", "bogus"]),
    ("train-batch-size-text", None, [*TRAIN, "--batch-size", "abc"],
     ["--batch-size", "'abc'"]),
    ("train-max-iterations-zero", None, [*TRAIN, "--max-iterations", "0"],
     ["--max-iterations"]),
    ("train-out-is-a-file", None, ["train", "@/P.csv", "--out", "@/LOG.csv"],
     ["LOG.csv", "--out", "is a file"]),
    # ---- export: corrupt weights, clashing outputs
    ("export-npy-renamed-npz", lambda d: (np.save(d / "X.npy", np.zeros(3)),
                                          os.replace(d / "X.npy", d / "X.npz")),
     ["export", "@/X.npz", "--format", "table"], ["X.npz", "not a valid .npz"]),
    ("export-huge-weights", _npz(layer0_weight=np.full((4, 3), 1e308)),
     ["export", "@/X.npz", "--format", "table"], ["X.npz", "'layer0_weight'", "magnitude"]),
    ("export-weights-is-folder", _mkdir("X.npz"), ["export", "@/X.npz", "--format", "table"],
     ["X.npz", "folder"]),
    ("export-json-string-number", _wjson(output_scale="400"),
     ["export", "@/X.json", "--format", "table"], ["X.json", "'output_scale'"]),
    ("export-json-booleans", _wjson(layer0_weight=[[True, False, True]] * 4),
     ["export", "@/X.json", "--format", "table"], ["X.json", "'layer0_weight'"]),
    ("export-json-huge-integer", _write("X.json", lambda d: (d / "W.json").read_text().replace(
        '"output_scale": 400.0', '"output_scale": 1' + "0" * 400)),
     ["export", "@/X.json", "--format", "table"], ["X.json", "'output_scale'"]),
    ("export-json-deeply-nested", _write("X.json", lambda d: "[" * 50000 + "]" * 50000),
     ["export", "@/X.json", "--format", "table"], ["X.json", "not a valid JSON"]),
    ("export-c-over-input", None, ["export", "@/W.npz", "--format", "c", "--out", "@/W.npz"],
     ["W.npz", "--out", "overwrite"]),
    ("export-npz-over-input", None,
     ["export", "@/W.npz", "--format", "npz", "--out", "@/W.npz"], ["W.npz", "overwrite"]),
    ("export-out-is-folder", _mkdir("w.h"), ["export", "@/W.npz", "--format", "c", "--out",
                                             "@/w.h"], ["w.h", "--out", "folder"]),
    ("export-unknown-format", None, ["export", "@/W.npz", "--format", "xml"],
     ["--format", "'xml'"]),
    # ---- evaluate: refused before the (slow) simulation
    ("evaluate-weights-huge", _npz(layer1_weight=np.full((1, 5), -1e300)),
     ["evaluate", "--weights", "@/X.npz"], ["X.npz", "'layer1_weight'"]),
    ("evaluate-weights-json-types", _wjson(layer0_weight="abc"),
     ["evaluate", "--weights", "@/X.json"], ["X.json", "'layer0_weight'"]),
    ("evaluate-ts-negative", None, [*EVAL, "--ts", "-1"], ["--ts", "> 0"]),
    ("evaluate-ts-too-long", None, [*EVAL, "--ts", "10"], ["--ts", "≤"]),
    ("evaluate-lambda-zero", None, [*EVAL, "--lambda", "0"], ["--lambda", "> 0"]),
    ("evaluate-kp-negative", None, [*EVAL, "--kp", "-1"], ["--kp", "> 0"]),
    ("evaluate-json-over-weights", None,
     ["evaluate", "--weights", "@/W.json", "--json", "@/W.json"], ["W.json", "--json"]),
    ("evaluate-plots-is-a-file", None, [*EVAL, "--plots", "@/LOG.csv"],
     ["LOG.csv", "--plots"]),
    ("evaluate-report-is-folder", _mkdir("r.md"), [*EVAL, "--report", "@/r.md"],
     ["r.md", "--report"]),
    # ---- stability
    ("stability-json-is-folder", _mkdir("s.json"), ["stability", "--json", "@/s.json"],
     ["s.json", "--json", "folder"]),
    ("stability-kp-text", None, ["stability", "--kp", "fast"], ["--kp", "'fast'"]),
    # ---- demo: refused before the first stage
    ("demo-duration-zero", None, ["demo", "--out", "@/D", "--duration", "0"], ["--duration"]),
    ("demo-duration-nan", None, ["demo", "--out", "@/D", "--duration", "nan"], ["--duration"]),
    ("demo-max-iterations-zero", None, ["demo", "--out", "@/D", "--max-iterations", "0"],
     ["--max-iterations"]),
    ("demo-restarts-zero", None, ["demo", "--out", "@/D", "--restarts", "0"], ["--restarts"]),
    ("demo-out-is-a-file", None, ["demo", "--out", "@/LOG.csv"], ["LOG.csv", "--out"]),
]


@pytest.mark.parametrize(("setup", "argv", "needles"), [c[1:] for c in CASES],
                         ids=[c[0] for c in CASES])
def test_bad_input(tmp_path: Path, base: Path, capsys: pytest.CaptureFixture[str],
                   setup: Setup, argv: list[str], needles: list[str]) -> None:
    _check(tmp_path, base, capsys, setup, argv, needles)


def test_prepare_tolerates_trailing_blank_lines(tmp_path: Path, base: Path) -> None:
    """An editor's trailing empty lines are not data rows (and not an error)."""
    log = tmp_path / "LOG.csv"
    log.write_text((base / "LOG.csv").read_text() + "\n\n")
    assert main(["prepare", str(log), "--out", str(tmp_path / "P.csv"), "--no-plot",
                 "--mass", "20.66", "--area", "7.6576e-4"]) == 0


def test_prepare_failing_commit_keeps_old_outputs(tmp_path: Path, base: Path,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    """If moving the new files into place fails half-way, the previous outputs come back."""
    import frictionnet.data._patterns as patterns_mod

    out = tmp_path / "P.csv"
    assert main(["prepare", str(base / "LOG.csv"), "--out", str(out), "--mass", "20.66",
                 "--area", "7.6576e-4"]) == 0
    before = _tree(tmp_path)
    real_replace = os.replace
    calls = {"n": 0}

    def flaky(src: str | os.PathLike[str], dst: str | os.PathLike[str]) -> None:
        if Path(dst).suffix == ".png" and TMP_TAG in str(src) and "-bak-" not in str(src):
            raise OSError(28, "No space left on device")
        calls["n"] += 1
        real_replace(src, dst)

    monkeypatch.setattr(patterns_mod.os, "replace", flaky)
    # an OS error is an input error (exit 2) naming the user's file, not the temporary one
    assert main(["prepare", str(base / "LOG.csv"), "--out", str(out), "--decimate", "2",
                 "--mass", "20.66", "--area", "7.6576e-4"]) == 2
    assert calls["n"] > 0  # something was moved (and then put back)
    assert _tree(tmp_path) == before


def _train_fails_mid_run(monkeypatch: pytest.MonkeyPatch) -> None:
    import lightning as L

    def boom(self: object, *args: object, **kwargs: object) -> None:
        raise RuntimeError("simulated failure during training")

    monkeypatch.setattr(L.Trainer, "fit", boom)


def test_train_failing_mid_run_leaves_no_half_run(tmp_path: Path, base: Path,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    """A fresh RUN_DIR is removed when training fails after it was created (TensorBoard logs,
    checkpoints); a failure is an internal error (exit status 1 / the exception)."""
    _train_fails_mid_run(monkeypatch)
    run = tmp_path / "new" / "RUN"
    with pytest.raises(RuntimeError, match="simulated failure"):
        main(["train", str(base / "P.csv"), "--out", str(run), "--no-progress"])
    assert not run.exists() and not run.parent.exists()


def test_train_failing_mid_run_keeps_previous_run(tmp_path: Path, base: Path,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    """An existing RUN_DIR keeps exactly its previous files; the failed run's are removed."""
    _train_fails_mid_run(monkeypatch)
    run = tmp_path / "RUN"
    _run_dir_with_old_weights(tmp_path)
    (run / "notes.txt").write_text("mine")
    before = _tree(tmp_path)
    with pytest.raises(RuntimeError):
        main(["train", str(base / "P.csv"), "--out", str(run), "--no-progress",
              "--restarts", "2", "--overwrite"])
    assert _tree(tmp_path) == before


def test_demo_overwrite_failing_run_restores_old_folder(tmp_path: Path,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    """``demo --overwrite`` into a full folder: if the new run fails, the old one is back."""
    import frictionnet.data as data

    out = tmp_path / "D"
    out.mkdir()
    (out / "report.md").write_text("old report")

    def failing(log_path: str | os.PathLike[str], out_path: str | os.PathLike[str],
                **kwargs: object) -> None:
        # the simulate stage has written the training log by now; a later stage fails
        assert (Path(out_path).parent / "training_log.csv").is_file()
        Path(out_path).write_text("t\n")
        raise RuntimeError("simulated failure in a stage")

    monkeypatch.setattr(data, "prepare", failing)
    before = _tree(tmp_path)
    with pytest.raises(RuntimeError):
        main(["demo", "--out", str(out), "--overwrite"])
    assert _tree(tmp_path) == before
    new = tmp_path / "N"
    with pytest.raises(RuntimeError):
        main(["demo", "--out", str(new)])
    assert not new.exists()


def test_a_second_run_on_a_folder_being_written_is_refused(base: Path, tmp_path: Path,
                                                           capsys: pytest.CaptureFixture[str]
                                                           ) -> None:
    """While a run holds RUN_DIR (its stage folder and lock), ``train --out RUN_DIR
    --overwrite`` exits 2 naming the folder and touches nothing (the in-process form of the
    two-process test in test_robust_signals.py, slow tier)."""
    from frictionnet._io import staged_folder

    run = tmp_path / "RUN"
    with staged_folder(run) as staged:
        (staged.stage / "partial").write_text("the first run's work")
        before = _tree(tmp_path)
        capsys.readouterr()
        status = main(["train", str(base / "P.csv"), "--out", str(run), "--overwrite",
                       "--max-iterations", "5"])
        err = capsys.readouterr().err.strip().splitlines()
        assert status == 2 and len(err) == 1
        assert str(run) in err[0] and "another frictionnet run" in err[0]
        assert _tree(tmp_path) == before
    assert (run / "partial").read_text() == "the first run's work"
