"""OS errors are input errors: unwritable or too long output paths, pipes given as
input files, special files as outputs, OS failures while writing, temporaries left by killed
runs. Exit status 2, one line naming the user's path, nothing left behind."""

from __future__ import annotations

import errno
import os
import threading
from pathlib import Path

import pytest
from _robust import assert_refused, leftovers, run_cli, run_main, tree

LONG = "n" * 300     # longer than any file system's NAME_MAX (255 bytes)


# every command with an output, the output given by OUT
OUTPUTS = {
    "simulate": ["simulate", "--out", "OUT.csv", "--no-plot"],
    "prepare": ["prepare", "@/LOG.csv", "--out", "OUT.csv", "--no-plot"],
    "fit-baseline": ["fit-baseline", "@/P.csv", "--json", "OUT.json"],
    "train": ["train", "@/P.csv", "--out", "OUT", "--max-iterations", "5"],
    "export": ["export", "@/W.npz", "--format", "json", "--out", "OUT.json"],
    "evaluate": ["evaluate", "--weights", "@/W.npz", "--json", "OUT.json"],
    "stability": ["stability", "--json", "OUT.json"],
    "demo": ["demo", "--out", "OUT"],
    "bench": ["bench", "--json", "OUT.json"],
}


def _argv(cmd: str, d: Path, out: str) -> list[str]:
    return [a.replace("@", str(d)).replace("OUT", out, 1) if "OUT" in a or "@" in a else a
            for a in OUTPUTS[cmd]]


@pytest.mark.parametrize("cmd", sorted(OUTPUTS))
def test_output_under_proc_is_refused(cmd: str, d: Path, capsys: pytest.CaptureFixture[str]
                                      ) -> None:
    before = tree(d)
    status, _, err = run_main(_argv(cmd, d, "/proc/frictionnet-x"), capsys)
    assert_refused(status, err, cmd, ["/proc/frictionnet-x"])
    assert tree(d) == before


@pytest.mark.parametrize("cmd", ["simulate", "prepare", "train", "export", "stability", "demo"])
def test_output_name_too_long_is_refused(cmd: str, d: Path, capsys: pytest.CaptureFixture[str]
                                         ) -> None:
    before = tree(d)
    status, _, err = run_main(_argv(cmd, d, str(d / LONG)), capsys)
    assert_refused(status, err, cmd, [LONG, "too long"])
    assert tree(d) == before and not leftovers(d)


@pytest.mark.parametrize("argv", [
    ["prepare", "FIFO", "--out", "@/O.csv"],
    ["train", "FIFO", "--out", "@/RUN"],
    ["fit-baseline", "FIFO"],
    ["export", "FIFO", "--format", "table"],
    ["evaluate", "--weights", "FIFO"],
    ["simulate", "--out", "@/O.csv", "--controller", "ccnn", "--weights", "FIFO"],
], ids=lambda a: a[0])
def test_pipe_as_input_file_is_refused(argv: list[str], d: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    """A FIFO (like ``/dev/stdin`` or ``<(...)``) cannot be read twice: refused, not hung."""
    fifo = d / "in.fifo"
    os.mkfifo(fifo)
    before = tree(d)
    status, _, err = run_main([a.replace("FIFO", str(fifo)).replace("@", str(d))
                               for a in argv], capsys)
    assert_refused(status, err, argv[0], [str(fifo), "pipe"])
    assert tree(d) == before and not leftovers(d)


def test_dev_stdin_log_is_refused(d: Path) -> None:
    """``prepare /dev/stdin < LOG.csv`` in a real process: exit 2, one line."""
    proc = run_cli(["prepare", "/dev/stdin", "--out", str(d / "O.csv")],
                   stdin=(d / "LOG.csv").read_bytes(), timeout=120)
    err = proc.stderr.decode()
    # /dev/stdin is a pipe here: refused (a regular file behind it would be read normally)
    assert_refused(proc.returncode, err, "prepare", ["/dev/stdin"])
    assert not (d / "O.csv").exists() and not leftovers(d)


def test_fifo_output_is_written_in_place(d: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A FIFO as --out is written into, never replaced by a rename."""
    fifo = d / "out.fifo"
    os.mkfifo(fifo)
    got: list[bytes] = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()))
    reader.start()
    status, out, err = run_main(["export", str(d / "W.npz"), "--format", "table",
                                 "--out", str(fifo)], capsys)
    reader.join(timeout=30)
    assert status == 0, err
    assert fifo.is_fifo()                                    # still the FIFO
    assert b"hidden" in got[0].lower() or len(got[0]) > 100  # the Table 1 text came through
    assert not leftovers(d)


def test_dev_stdout_output_goes_to_stdout(d: Path) -> None:
    proc = run_cli(["export", str(d / "W.npz"), "--format", "json", "--out", "/dev/stdout"],
                   timeout=120)
    assert proc.returncode == 0, proc.stderr.decode()
    assert b'"format": "frictionnet-weights"' in proc.stdout
    assert Path("/dev/stdout").exists()


def test_dev_null_output(d: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status, out, err = run_main(["stability", "--json", "/dev/null"], capsys)
    assert status == 0, err
    assert Path("/dev/null").is_char_device()


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EACCES, errno.EROFS])
def test_os_error_while_writing_names_the_users_file(code: int, d: Path,
                                                     capsys: pytest.CaptureFixture[str],
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """The rename into place fails (disk full, …): exit 2 naming OUT.json, not the temp."""
    real = os.replace

    def failing(src: str | os.PathLike[str], dst: str | os.PathLike[str]) -> None:
        if str(dst).endswith("OUT.json"):
            raise OSError(code, os.strerror(code), str(src))
        real(src, dst)

    monkeypatch.setattr(os, "replace", failing)
    before = tree(d)
    status, _, err = run_main(["stability", "--json", str(d / "OUT.json")], capsys)
    assert_refused(status, err, "stability", [str(d / "OUT.json"), os.strerror(code)])
    assert tree(d) == before and not leftovers(d)


def test_stale_temporaries_of_a_killed_run_are_removed(d: Path,
                                                       capsys: pytest.CaptureFixture[str]
                                                       ) -> None:
    """A killed ``prepare`` leaves ``.O.csv.frictionnet-tmp-PID-…`` (and its figure's); the
    next run writing in that folder removes every temporary whose PID is gone — also the
    figure's when this run writes no figure —, while a live process's temporary is kept."""
    dead = d / ".O.csv.frictionnet-tmp-999999999-abc.csv"
    dead_json = d / ".O.json.frictionnet-tmp-999999999-abc.json"
    dead_png = d / ".O.png.frictionnet-tmp-999999999-abc.png"
    live = d / f".O.csv.frictionnet-tmp-{os.getppid()}-abc.csv"
    for f in (dead, dead_json, dead_png, live):
        f.write_text("partial")
    status, _, err = run_main(["prepare", str(d / "LOG.csv"), "--out", str(d / "O.csv"),
                               "--no-plot"], capsys)
    assert status == 0, err
    assert not dead.exists() and not dead_json.exists() and not dead_png.exists()
    assert live.exists()
    assert (d / "O.csv").is_file() and (d / "O.json").is_file()


def test_stale_stage_folder_of_a_killed_train_is_removed(d: Path,
                                                         capsys: pytest.CaptureFixture[str]
                                                         ) -> None:
    stage = d / ".RUN.frictionnet-tmp-999999999-stage-abc"
    (stage / "tensorboard").mkdir(parents=True)
    (stage / "tensorboard" / "events").write_text("x")
    status, out, err = run_main(["train", str(d / "P.csv"), "--out", str(d / "RUN"),
                                 "--max-iterations", "5"], capsys)
    assert status == 0, err
    assert not stage.exists() and (d / "RUN" / "weights.npz").is_file()
    assert not leftovers(d)


def test_output_folder_is_a_file(d: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (d / "blocker").write_text("a file")
    status, _, err = run_main(["simulate", "--out", str(d / "blocker" / "x.csv"), "--no-plot"],
                              capsys)
    assert_refused(status, err, "simulate", [str(d / "blocker")])
    assert (d / "blocker").read_text() == "a file"


def test_dev_stdout_redirected_to_a_file_is_not_replaced(d: Path) -> None:
    """``--out /dev/stdout > file``: the file holds exactly the output (no rename onto the
    shell's file, no ``wrote`` line inside it)."""
    target = d / "redirected.json"
    with open(target, "wb") as fh:
        proc = __import__("subprocess").run(
            [__import__("sys").executable, "-m", "frictionnet", "export", str(d / "W.npz"),
             "--format", "json", "--out", "/dev/stdout"], stdout=fh, stderr=-1,
            env={**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])})
    assert proc.returncode == 0, proc.stderr.decode()
    assert json_load(target)["format"] == "frictionnet-weights"


def json_load(p: Path) -> dict:
    import json

    return json.loads(p.read_text())


def test_reader_gone_is_not_an_error(capsys: pytest.CaptureFixture[str],
                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """``frictionnet ... | head -1``: the pipe closing early is exit 141 (SIGPIPE), silently,
    while any other OS error is exit 2 with a message."""
    import frictionnet.cli._stability as stab

    def closed(args: object) -> int:
        raise BrokenPipeError(errno.EPIPE, "Broken pipe")

    monkeypatch.setattr(stab, "run", closed)
    status, out, err = run_main(["stability"], capsys)
    assert status == 141 and err == ""


def test_regular_files_under_dev_shm_are_still_atomic(tmp_path: Path) -> None:
    from frictionnet._io import is_special_file

    assert is_special_file(Path("/dev/stdout")) and is_special_file(Path("/dev/null"))
    assert is_special_file(Path("/proc/x.csv"))
    assert not is_special_file(tmp_path / "x.csv")
    if Path("/dev/shm").is_dir():
        f = Path("/dev/shm") / f"frictionnet-test-{os.getpid()}.csv"
        f.write_text("x")
        try:
            assert not is_special_file(f)
        finally:
            f.unlink()
