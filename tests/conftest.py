"""Fixtures shared by the test modules.

The suite runs in parallel (pytest-xdist, ``-n auto --dist loadgroup`` in pyproject.toml):
each worker is its own session, so a ``scope="session"`` fixture is built at most once per
worker, and a module whose tests share an expensive module fixture or compiled kernels can
keep them on one worker with ``pytestmark = pytest.mark.xdist_group("NAME")``. Build a log,
patterns or a trained network here once rather than in each module:

* `sim_log_20s` — a 20 s closed-loop log of the paper's rig on the excitation trajectory
  (seed 0), in memory; `sim_log_20s_csv` — the same written as ``LOG.csv`` + ``LOG.json``;
  `sim_patterns_20s` — its patterns read back from that file, decimated by 5 (~4000 rows).
* `emps_patterns` — the EMPS record through `frictionnet.data.prepare` with the defaults
  (mass 95.1089 kg), as `Patterns`.
* `synthetic_log_csv` — tests/_synthlog.py's log with known friction (``LOG.csv`` + JSON),
  and `synthetic_patterns_csv` its patterns file.
* `table1_weights` — the paper's Table 1 network as a weights file.
* `inputs` / `d` — the small input set of the robustness modules (tests/_robust.py): ``d`` is
  a fresh copy for one test.

Session fixtures are shared: never write into their folders (copy first, as `d` does, or
with `_helpers.copy_to`).
"""

from __future__ import annotations

import signal
from pathlib import Path

import pytest
from _robust import copy_inputs, make_inputs

# A run started in the background of a non-interactive shell inherits SIGINT ignored, and so
# would every command a test starts (an ignored signal stays ignored across exec): the Ctrl-C
# tests would never interrupt theirs. Handled here, it is at its default in the children.
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture(scope="module")
def inputs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder of valid inputs (log, patterns, weights) made once per module."""
    return make_inputs(tmp_path_factory.mktemp("inputs"))


@pytest.fixture()
def d(tmp_path: Path, inputs: Path) -> Path:
    """A fresh copy of `inputs` for one test (tests may write into it)."""
    return copy_inputs(inputs, tmp_path)


@pytest.fixture(scope="session")
def sim_log_20s():  # noqa: ANN201
    """A 20 s excitation run of the paper's rig with the cascade controller (seed 0)."""
    from frictionnet.rig import paper_rig, simulate
    from frictionnet.trajectory import excitation_trajectory

    return simulate(paper_rig(), excitation_trajectory(20.0, seed=0), seed=0)


@pytest.fixture(scope="session")
def sim_log_20s_csv(sim_log_20s, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """`sim_log_20s` as ``LOG.csv`` + ``LOG.json`` (read-only: copy before writing beside it)."""
    return sim_log_20s.write(tmp_path_factory.mktemp("sim20") / "LOG.csv")


@pytest.fixture(scope="session")
def sim_patterns_20s(sim_log_20s_csv: Path):  # noqa: ANN201
    """Patterns of `sim_log_20s_csv` read back from the file, decimated by 5 (a DataFrame)."""
    from frictionnet.data import make_patterns, read_log

    return make_patterns(read_log(sim_log_20s_csv), decimate=5).frame


@pytest.fixture(scope="session")
def emps_patterns():  # noqa: ANN201
    """The EMPS record (t_s, qm_m, force_N) through `prepare` with the defaults."""
    from frictionnet.data import prepare
    from frictionnet.datasets import emps

    return prepare(emps(), columns={"t": "t_s", "y": "qm_m", "force": "force_N"},
                   mass_kg=95.1089)


@pytest.fixture(scope="session")
def synthetic_log_csv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """tests/_synthlog.py's 4000-row log with known friction, ``LOG.csv`` + ``LOG.json``."""
    from _synthlog import make_log

    path = tmp_path_factory.mktemp("synthlog") / "LOG.csv"
    make_log(path)
    return path


@pytest.fixture(scope="session")
def synthetic_patterns_csv(synthetic_log_csv: Path) -> Path:
    """The patterns of `synthetic_log_csv` (``P.csv`` + ``P.json``, no figure)."""
    from frictionnet.cli import main

    out = synthetic_log_csv.with_name("P.csv")
    assert main(["-q", "prepare", str(synthetic_log_csv), "--out", str(out), "--no-plot"]) == 0
    return out


@pytest.fixture(scope="session")
def table1_weights(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The paper's Table 1 network saved as a weights file."""
    from frictionnet.estimators import NetworkEstimator

    return NetworkEstimator.table1().save(tmp_path_factory.mktemp("table1") / "W.npz")

