"""All-or-none outputs for every command: each command's files and folders (data, sidecar
JSON, figures, report, run folders) appear together at the end, or none does and the previous
ones stay byte for byte — when the last output cannot be written (a full disk) and when the
run is interrupted while writing it. Also: nothing left behind (temporaries, stage folders,
lock files), a killed run's temporaries removed by the next run in that folder, and output
folders that cannot be replaced refused before any work.
"""

from __future__ import annotations

import errno
import os
import tempfile
from pathlib import Path

import pytest
from _robust import assert_refused, leftovers, run_main, tree

from frictionnet._io import TMP_TAG, atomic_path, staged_folder, write_json
from frictionnet.errors import InputError


def staged_outputs():  # noqa: ANN201 - imported when used: the CLI cases also run on old code
    from frictionnet._io import staged_outputs as unit

    return unit()

#: command -> (argv with @ for the test folder, its outputs (files; folders end in /), the
#: output written last, which the fault hits)
COMMANDS = {
    "simulate": (["simulate", "--out", "@/S.csv"], ["S.csv", "S.json", "S.png"], "S.png"),
    "prepare": (["prepare", "@/LOG.csv", "--out", "@/Q.csv"], ["Q.csv", "Q.json", "Q.png"],
                "Q.png"),
    "fit-baseline": (["fit-baseline", "@/P.csv", "--json", "@/B.json"], ["B.json"], "B.json"),
    "compare": (["compare", "@/P.csv", "--models", "coulomb-viscous,asymmetric", "--json",
                 "@/C.json", "--plot", "@/C.png", "--report", "@/C.md"],
                ["C.json", "C.png", "C.md"], "C.md"),
    "train": (["train", "@/P.csv", "--out", "@/RUN", "--overwrite", "--max-iterations", "5"],
              ["RUN/"], "train_summary.json"),
    "export": (["export", "@/W.npz", "--format", "c", "--out", "@/w.h"], ["w.h"], "w.h"),
    "evaluate": (["evaluate", "--weights", "@/W.npz", "--no-second", "--plots", "@/figs",
                  "--report", "@/E.md", "--json", "@/E.json"],
                 ["figs/", "E.md", "E.json"], "E.json"),
    "stability": (["stability", "--json", "@/T.json"], ["T.json"], "T.json"),
    "rig init": (["rig", "init", "--out", "@/R.toml"], ["R.toml"], "R.toml"),
    "bench": (["bench", "--only", "controller", "--json", "@/bench.json"], ["bench.json"],
              "bench.json"),
}


def _previous(d: Path, outputs: list[str]) -> None:
    """The outputs of an earlier run (placeholders: the test checks they survive)."""
    for name in outputs:
        if name.endswith("/"):
            (d / name / "sub").mkdir(parents=True)
            (d / name / "old.txt").write_text(f"earlier {name}")
            (d / name / "sub" / "old.bin").write_bytes(b"\x00\x01earlier")
        else:
            (d / name).write_bytes(f"earlier {name}\n".encode())


def _fail_on(monkeypatch: pytest.MonkeyPatch, name: str, exc: BaseException) -> None:
    """Make the temporary file of output ``name`` impossible to create (``exc``)."""
    real = tempfile.mkstemp

    def mkstemp(*args: object, prefix: str | None = None, **kw: object) -> tuple[int, str]:
        if prefix == f".{name}.{TMP_TAG}-{os.getpid()}-":
            raise exc
        return real(*args, prefix=prefix, **kw)

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)


def _argv(cmd: str, d: Path) -> list[str]:
    return [a.replace("@", str(d)) for a in COMMANDS[cmd][0]]


@pytest.mark.parametrize("cmd", sorted(COMMANDS))
def test_full_disk_on_the_last_output_keeps_every_previous_output(
        cmd: str, d: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    """ENOSPC on the last output: exit 2, one line naming that file; every output of the
    earlier run is still there byte for byte (``simulate`` used to delete its log,
    ``evaluate`` to replace its figures and report), nothing else is left."""
    _, outputs, last = COMMANDS[cmd]
    _previous(d, outputs)
    before = tree(d)
    _fail_on(monkeypatch, last, OSError(errno.ENOSPC, os.strerror(errno.ENOSPC)))
    status, out, err = run_main(_argv(cmd, d), capsys)
    err = "\n".join(ln for ln in err.splitlines() if not ln.startswith("warning: "))
    assert_refused(status, err, cmd, [last, os.strerror(errno.ENOSPC)])
    assert tree(d) == before and not leftovers(d)


@pytest.mark.parametrize("cmd", sorted(COMMANDS))
def test_interrupt_while_writing_keeps_every_previous_output(
        cmd: str, d: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Ctrl-C while the last output is written: exit 130, one line, the earlier outputs
    byte for byte, no temporaries."""
    _, outputs, last = COMMANDS[cmd]
    _previous(d, outputs)
    before = tree(d)
    _fail_on(monkeypatch, last, KeyboardInterrupt())
    status, out, err = run_main(_argv(cmd, d), capsys)
    assert status == 130, err
    assert "Traceback" not in err
    assert err.strip().splitlines()[-1] == f"frictionnet {cmd}: interrupted; no output written"
    assert tree(d) == before and not leftovers(d)


@pytest.mark.parametrize("cmd", ["simulate", "evaluate", "compare", "prepare"])
def test_new_outputs_appear_together(cmd: str, d: Path, capsys: pytest.CaptureFixture[str],
                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """Without a fault every output is replaced in one commit at the end (none of them is
    in place before the last one is written)."""
    _, outputs, _ = COMMANDS[cmd]
    files = [n for n in outputs if not n.endswith("/")]
    _previous(d, files)
    seen: list[list[str]] = []
    import frictionnet._staging as staging

    real = staging._commit

    def commit(files: list, folders: list) -> None:
        seen.append(sorted(Path(f).name for _, f in [*files, *folders]))
        real(files, folders)

    monkeypatch.setattr(staging, "_commit", commit)
    status, _, err = run_main(_argv(cmd, d), capsys)
    assert status == 0, err
    assert len(seen) == 1 and set(files) <= set(seen[0])
    if cmd == "evaluate":                                   # and the figures with them
        assert sum(n.endswith(".png") for n in seen[0]) >= 6
    for name in files:
        assert not (d / name).read_bytes().startswith(b"earlier")
    assert not leftovers(d)


def test_simulate_figure_failure_keeps_the_previous_log(d: Path,
                                                        capsys: pytest.CaptureFixture[str],
                                                        monkeypatch: pytest.MonkeyPatch
                                                        ) -> None:
    """The figure fails to render (not to be created): the previous log and its JSON stay
    (they used to be deleted)."""
    assert run_main(["simulate", "--out", str(d / "S.csv"), "--seed", "3"], capsys)[0] == 0
    before = tree(d)
    import frictionnet.evaluation as ev

    def broken(log: object, path: object) -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(ev, "plot_log", broken)
    status, _, err = run_main(["simulate", "--out", str(d / "S.csv")], capsys)
    assert status == 2 and "Traceback" not in err
    assert tree(d) == before and not leftovers(d)


# ----------------------------------------------------------------------------- folders
@pytest.mark.parametrize("argv", [
    ["train", "@/P.csv", "--out", ".", "--overwrite", "--max-iterations", "5"],
    ["demo", "--out", ".", "--overwrite"],
    ["compare", "@/P.csv", "--models", "coulomb-viscous", "--json", "@/c.json",
     "--save-selected", "."],
], ids=["train", "demo", "compare"])
def test_current_folder_as_output_folder_is_refused_up_front(
        argv: list[str], d: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    """``--out . --overwrite`` would replace the folder the user is in: refused before any
    work (it used to fail after training)."""
    monkeypatch.chdir(d)
    before = tree(d)
    status, out, err = run_main([a.replace("@", str(d)) for a in argv], capsys)
    assert_refused(status, err, argv[0], ["current folder"])
    assert tree(d) == before and not leftovers(d)


def test_overwrite_of_a_folder_holding_the_input_is_refused(d: Path,
                                                            capsys: pytest.CaptureFixture[str]
                                                            ) -> None:
    (d / "RUN").mkdir()
    (d / "P.csv").rename(d / "RUN" / "P.csv")
    (d / "P.json").rename(d / "RUN" / "P.json")
    before = tree(d)
    status, _, err = run_main(["train", str(d / "RUN" / "P.csv"), "--out", str(d / "RUN"),
                               "--overwrite", "--max-iterations", "5"], capsys)
    assert_refused(status, err, "train", ["would delete the input", "P.csv"])
    assert tree(d) == before


def test_train_leaves_no_lock_file(d: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for extra in ([], ["--overwrite", "--restarts", "2"]):
        status, _, err = run_main(["train", str(d / "P.csv"), "--out", str(d / "RUN"),
                                   "--max-iterations", "5", *extra], capsys)
        assert status == 0, err
        assert not leftovers(d)


def test_stale_lock_file_of_a_killed_run_is_removed(d: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    """A SIGKILLed run leaves its lock file (nobody holds its lock any more): the next run
    on that folder removes it; a lock someone holds is respected."""
    (d / ".RUN.frictionnet-lock").write_text("999999999")
    (d / ".OTHER.frictionnet-lock").write_text("999999998")
    status, _, err = run_main(["train", str(d / "P.csv"), "--out", str(d / "RUN"),
                               "--max-iterations", "5"], capsys)
    assert status == 0, err
    assert not leftovers(d)


def test_killed_runs_figure_temporary_is_removed_by_a_rerun_without_figure(
        d: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``simulate`` killed while writing S.png leaves ``.S.png.frictionnet-tmp-PID-…``;
    ``simulate --no-plot`` into the same folder removes it (it used to stay forever)."""
    stale = d / f".S.png.{TMP_TAG}-999999999-xyz.png"
    stale.write_bytes(b"\x89PNG half")
    status, _, err = run_main(["simulate", "--out", str(d / "S.csv"), "--no-plot"], capsys)
    assert status == 0, err
    assert not stale.exists() and not leftovers(d)


# ----------------------------------------------------------------------------- the unit
def test_staged_outputs_unit(tmp_path: Path) -> None:
    """Files and folders written inside one block appear only at its end; a failure in the
    block, or in one of the renames, leaves every destination as it was."""
    a, b, run = tmp_path / "a.txt", tmp_path / "new" / "b.json", tmp_path / "run"
    a.write_text("old a")
    with staged_outputs() as unit:
        with atomic_path(a) as tmp:
            tmp.write_text("new a")
        write_json(b, {"x": 1})
        with staged_folder(run) as staged:
            (staged.stage / "w.txt").write_text("w")
        assert a.read_text() == "old a" and not b.exists() and not run.exists()
        assert not unit.committed
    assert unit.committed
    assert a.read_text() == "new a" and b.is_file() and (run / "w.txt").is_file()
    assert not leftovers(tmp_path)

    before = tree(tmp_path)
    with pytest.raises(InputError, match="boom"), staged_outputs():
        with atomic_path(a) as tmp:
            tmp.write_text("newer a")
        write_json(tmp_path / "deep" / "er" / "c.json", {})
        raise InputError("boom")
    assert tree(tmp_path) == before and not (tmp_path / "deep").exists()


def test_staged_outputs_undo_a_failed_rename(tmp_path: Path,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    """The second rename fails (a read-only destination, say): the first is undone."""
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    a.write_text("old a")
    b.write_text("old b")
    before = tree(tmp_path)
    real = os.replace

    def replace(src: object, dst: object) -> None:
        if str(dst) == str(b) and "-bak-" not in str(src):   # the new b, not its backup
            raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(src))
        real(src, dst)

    monkeypatch.setattr(os, "replace", replace)
    with pytest.raises(InputError, match="b.txt"), staged_outputs():
        for p in (a, b):
            with atomic_path(p) as tmp:
                tmp.write_text("new")
    assert tree(tmp_path) == before and not leftovers(tmp_path)


def test_nested_blocks_join_the_outer_one(tmp_path: Path) -> None:
    a = tmp_path / "a.txt"
    with staged_outputs() as outer:
        with staged_outputs() as inner:
            write_json(a, [1])
        assert inner is outer and not a.exists()
    assert a.exists()


def test_writes_inside_a_stage_folder_are_in_place_at_once(tmp_path: Path) -> None:
    """A step may read what an earlier step wrote into the stage (the demo does)."""
    with staged_outputs(), staged_folder(tmp_path / "D") as staged:
        write_json(staged.stage / "x.json", {"a": 1})
        assert (staged.stage / "x.json").read_text().startswith("{")
        with staged_folder(staged.stage / "run") as inner:
            (inner.stage / "w").write_text("w")
        assert (staged.stage / "run" / "w").is_file()
    assert (tmp_path / "D" / "run" / "w").is_file() and not leftovers(tmp_path)
