"""One input-file check for every file any command reads: logs, patterns, weights, rig files,
``--trajectory REF.csv``, sidecar JSON, Parquet. A FIFO (``/dev/stdin``, ``<(...)``), a
device or a folder given where a file is read is refused before any work: exit 2, one line
naming the file, nothing written — never a hang (a FIFO nobody writes to blocks ``open``;
a watchdog opens it for writing so that a regression fails instead of hanging).
"""

from __future__ import annotations

import os
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest
from _robust import assert_refused, leftovers, run_main, tree

from frictionnet.estimators import TABLE1


@pytest.fixture()
def fifo(d: Path) -> Iterator[Path]:
    """``d/in.fifo``; a watchdog unblocks a reader stuck on it after 20 s."""
    path = d / "in.fifo"
    os.mkfifo(path)
    done = threading.Event()

    def unblock() -> None:
        while not done.wait(20.0):
            try:           # succeeds only while someone is blocked opening it to read
                os.close(os.open(path, os.O_WRONLY | os.O_NONBLOCK))
            except OSError:
                pass

    watchdog = threading.Thread(target=unblock, daemon=True)
    watchdog.start()
    yield path
    done.set()
    watchdog.join(timeout=5)


def _run(argv: list[str], d: Path, special: Path, capsys: pytest.CaptureFixture[str]
         ) -> tuple[int, str, str]:
    return run_main([a.replace("SPECIAL", str(special)).replace("@", str(d)) for a in argv],
                    capsys)


#: every reader, with the special file in the place of its input
READERS = {
    "identify-log": ["identify", "SPECIAL", "--out", "@/twin.toml", "--no-validate"],
    "identify-rig": ["identify", "@/LOG.csv", "--rig", "SPECIAL", "--out", "@/twin.toml"],
    "rig-show": ["rig", "show", "SPECIAL"],
    "simulate-rig": ["simulate", "--out", "@/O.csv", "--rig", "SPECIAL"],
    "evaluate-rig": ["evaluate", "--weights", "@/W.npz", "--rig", "SPECIAL"],
    "stability-rig": ["stability", "--rig", "SPECIAL"],
    "prepare-rig": ["prepare", "@/LOG.csv", "--out", "@/O.csv", "--rig", "SPECIAL"],
    "demo-rig": ["demo", "--out", "@/D", "--rig", "SPECIAL"],
    "fit-baseline-validate": ["fit-baseline", "@/P.csv", "--validate", "SPECIAL"],
    "compare-patterns": ["compare", "SPECIAL", "--json", "@/c.json"],
    "compare-validate": ["compare", "@/P.csv", "--validate", "SPECIAL", "--json", "@/c.json",
                         "--models", "coulomb-viscous"],
    "evaluate-weights": ["evaluate", "--weights", "SPECIAL"],
    "export-weights": ["export", "SPECIAL", "--format", "table"],
}
#: readers of a .csv reference: the special file gets that name
CSV_READERS = {
    "simulate-trajectory": ["simulate", "--out", "@/O.csv", "--trajectory", "SPECIAL"],
    "evaluate-trajectory": ["evaluate", "--weights", "@/W.npz", "--trajectory", "SPECIAL"],
}


def _command(argv: list[str]) -> str:
    return " ".join(argv[:2]) if argv[0] == "rig" else argv[0]


@pytest.mark.parametrize("case", sorted(READERS))
def test_fifo_input_is_refused_not_hung(case: str, d: Path, fifo: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    argv = READERS[case]
    before = tree(d)
    status, out, err = _run(argv, d, fifo, capsys)
    assert_refused(status, err, _command(argv), [str(fifo), "pipe or device"])
    assert out == "" and tree(d) == before and not leftovers(d)


@pytest.mark.parametrize("case", sorted(CSV_READERS))
def test_fifo_reference_trajectory_is_refused(case: str, d: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    ref = d / "ref.csv"
    os.mkfifo(ref)
    argv = CSV_READERS[case]
    before = tree(d)
    status, out, err = _run(argv, d, ref, capsys)
    assert_refused(status, err, argv[0], [str(ref), "pipe or device"])
    assert tree(d) == before and not leftovers(d)


@pytest.mark.parametrize("case", ["rig-show", "identify-rig", "simulate-rig",
                                  "evaluate-weights", "compare-patterns"])
def test_folder_as_input_file_is_refused(case: str, d: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    folder = d / "a_folder"
    folder.mkdir()
    argv = READERS[case]
    before = tree(d)
    status, _, err = _run(argv, d, folder, capsys)
    assert_refused(status, err, _command(argv), [str(folder), "folder"])
    assert tree(d) == before


@pytest.mark.parametrize("argv, sidecar", [
    (["prepare", "@/LOG.csv", "--out", "@/O.csv", "--no-plot"], "LOG.json"),
    (["fit-baseline", "@/P.csv"], "P.json"),
    (["train", "@/P.csv", "--out", "@/RUN"], "P.json"),
    (["compare", "@/P.csv", "--json", "@/c.json", "--models", "coulomb-viscous"], "P.json"),
    (["identify", "@/LOG.csv", "--out", "@/twin.toml", "--no-validate"], "LOG.json"),
], ids=["prepare", "fit-baseline", "train", "compare", "identify"])
def test_fifo_sidecar_is_refused_not_hung(argv: list[str], sidecar: str, d: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    """A LOG.json / PATTERNS.json beside the data that is a FIFO: named and refused."""
    side = d / sidecar
    side.unlink()
    os.mkfifo(side)
    before = tree(d)
    status, _, err = _run(argv, d, side, capsys)
    assert_refused(status, err, argv[0], [str(side), "pipe or device"])
    assert tree(d) == before and not leftovers(d)


def test_fifo_parquet_and_json_weights_are_refused(d: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    for name, argv in (("P.parquet", ["train", "SPECIAL", "--out", "@/RUN"]),
                       ("LOG.parquet", ["prepare", "SPECIAL", "--out", "@/O.csv"]),
                       ("W.json", ["export", "SPECIAL", "--format", "table"]),
                       ("B.json", ["simulate", "--out", "@/O.csv", "--controller", "ccnn",
                                   "--weights", "SPECIAL"])):
        special = d / name
        os.mkfifo(special)
        before = tree(d)
        status, _, err = _run(argv, d, special, capsys)
        assert_refused(status, err, argv[0], [str(special), "pipe or device"])
        assert tree(d) == before and not leftovers(d)
        special.unlink()


def test_readers_refuse_a_fifo_themselves(d: Path) -> None:
    """The check sits in the reading functions, not only in the CLI."""
    from frictionnet._io import read_json
    from frictionnet.data import read_log, read_patterns
    from frictionnet.errors import InputError
    from frictionnet.estimators import NetworkEstimator, load_estimator
    from frictionnet.rig import load_rig
    from frictionnet.trajectory import read_reference_csv

    special = d / "x.csv"
    os.mkfifo(special)
    for reader in (load_rig, read_reference_csv, read_json, read_log, read_patterns,
                   NetworkEstimator.load, load_estimator):
        with pytest.raises(InputError, match="pipe or device"):
            reader(special)
    assert TABLE1 is not None
