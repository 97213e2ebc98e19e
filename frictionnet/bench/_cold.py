"""Bench stage ``cold``: what a user waits for — each command in a fresh process.

Every command runs as ``python -m frictionnet ...`` in a new interpreter (start-up, imports,
compiled-kernel cache loads and the work itself included) on inputs the stage makes first in a
temporary folder, through the command line too (so the stage can time any checkout with the
same command line). Wall time is measured around the child; CPU time (user + system, all
threads) from ``resource.getrusage(RUSAGE_CHILDREN)``.
"""

from __future__ import annotations

import logging
import os
import resource
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["COLD_COMMANDS", "ColdTime", "bench_cold", "time_cold"]

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ColdTime:
    """One fresh-process run of a command.

    Attributes
    ----------
    wall_s : float
        Wall-clock time from start to exit [s].
    cpu_s : float
        User + system CPU time of the process and the children it waited for [s].
    returncode : int
        Exit status.
    stdout, stderr : str
        What it printed.
    """

    wall_s: float
    cpu_s: float
    returncode: int
    stdout: str
    stderr: str


def _env(pythonpath: str | None, extra: dict[str, str] | None = None) -> dict[str, str]:
    env = dict(os.environ)
    if pythonpath is not None:
        env["PYTHONPATH"] = pythonpath
    env.update(extra or {})
    return env


def time_cold(argv: list[str], *, cwd: str | os.PathLike[str] | None = None,
              pythonpath: str | None = None, timeout_s: float | None = 3600.0,
              env: dict[str, str] | None = None) -> ColdTime:
    """Run ``python -m frictionnet ARGV`` in a fresh process and time it.

    Parameters
    ----------
    argv : list of str
        The command line after ``frictionnet``.
    cwd : path-like, optional
        Working folder of the child.
    pythonpath : str, optional
        ``PYTHONPATH`` of the child (default: this process's environment), e.g. to time
        another checkout.
    timeout_s : float, optional
        Kill the child after this long [s].
    env : dict, optional
        Variables set in the child's environment on top of this process's.

    Returns
    -------
    ColdTime
    """
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "frictionnet", *argv], cwd=cwd,
                          env=_env(pythonpath, env), stdin=subprocess.DEVNULL,
                          capture_output=True, text=True, timeout=timeout_s, check=False)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return ColdTime(wall, cpu, proc.returncode, proc.stdout, proc.stderr)


#: name -> (command line after ``frictionnet``, default repeats). ``{k}`` is the repeat
#: index (every run writes new files); the input files are made by `_make_inputs`.
COLD_COMMANDS: dict[str, tuple[tuple[str, ...], int]] = {
    "version": (("-V",), 3),
    "help": (("--help",), 3),
    "datasets": (("datasets", "path", "emps"), 3),
    "rig_show": (("rig", "show", "rig.toml"), 3),
    "export": (("export", "weights.npz", "--format", "c", "--out", "w{k}.h"), 3),
    "stability": (("stability",), 3),
    "prepare": (("prepare", "log40.csv", "--out", "patterns{k}.csv"), 3),
    "simulate": (("simulate", "--out", "sim{k}.csv"), 2),
    "simulate_first": (("simulate", "--out", "first{k}.csv"), 1),
    "identify": (("identify", "log40.csv", "--out", "twin{k}.toml"), 1),
    "compare": (("compare", "emps.csv", "--json", "compare{k}.json"), 1),
}

#: commands run on an empty numba cache (``NUMBA_CACHE_DIR`` a new folder for each run): the
#: first ``simulate`` after installing, which compiles the closed-loop kernel.
_EMPTY_CACHE = frozenset({"simulate_first"})

#: what each input is, for the docs: the 40 s log is the excitation trajectory on the
#: paper's rig (closed loop, sensor noise, seed 1); ``simulate`` runs the 8 s paper trajectory.
_SETUP: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("log40.csv", ("simulate", "--trajectory", "excitation", "--duration", "40", "--seed", "1",
                   "--out", "log40.csv", "--no-plot")),
    ("rig.toml", ("rig", "init", "--out", "rig.toml")),
)

_WEIGHTS = ("from frictionnet.estimators import NetworkEstimator; "
            "NetworkEstimator.table1().save('weights.npz')")


def _check(run: ColdTime, what: str) -> None:
    if run.returncode != 0:
        tail = (run.stderr.strip().splitlines() or [""])[-1]
        raise RuntimeError(f"bench cold: {what} exited {run.returncode}: {tail}")


def _make_inputs(d: Path, names: set[str], pythonpath: str | None) -> None:
    """The inputs the timed commands read (not timed)."""
    needs = {n for name in names for n in COLD_COMMANDS[name][0]}
    for file, argv in _SETUP:
        if file in needs:
            _check(time_cold(list(argv), cwd=d, pythonpath=pythonpath), " ".join(argv))
    if "weights.npz" in needs:
        proc = subprocess.run([sys.executable, "-c", _WEIGHTS], cwd=d, env=_env(pythonpath),
                              capture_output=True, text=True, check=False)
        _check(ColdTime(0.0, 0.0, proc.returncode, proc.stdout, proc.stderr), "weights")
    if "emps.csv" in needs:
        run = time_cold(["datasets", "path", "emps"], cwd=d, pythonpath=pythonpath)
        _check(run, "datasets path emps")
        argv = ["prepare", run.stdout.strip(), "--out", "emps.csv", "--mass", "95.1089",
                "--column", "t=t_s", "--column", "y=qm_m", "--column", "force=force_N",
                "--no-plot"]
        _check(time_cold(argv, cwd=d, pythonpath=pythonpath), "prepare EMPS")


def bench_cold(*, commands: tuple[str, ...] = (), repeats: int | None = None,
               pythonpath: str | None = None) -> dict[str, Any]:
    """Time each command of `COLD_COMMANDS` in fresh processes.

    Parameters
    ----------
    commands : tuple of str
        Names in `COLD_COMMANDS` (default all).
    repeats : int, optional
        Runs per command (default each command's own: 3 for the short ones, 1 for
        ``identify``, ``compare`` and ``simulate_first``); the fastest run is reported.
        ``simulate_first`` runs on an empty kernel cache (the first ``simulate`` after
        installing: the closed-loop kernel compiled).
    pythonpath : str, optional
        ``PYTHONPATH`` of the children (default: inherited).

    Returns
    -------
    dict
        ``cold_<name>_s`` (wall [s], fastest run) and ``cold_<name>_cpu_s`` (CPU of that run
        [s]) for every command that exited 0; ``cold_runs`` (every run: name, wall, CPU) and
        ``cold_failures`` (name -> the exit status and last stderr line of a failed command).
    """
    names = tuple(commands) or tuple(COLD_COMMANDS)
    unknown = [n for n in names if n not in COLD_COMMANDS]
    if unknown:
        raise ValueError(f"unknown cold command {unknown[0]!r}")
    out: dict[str, Any] = {}
    runs: list[dict[str, Any]] = []
    failures: dict[str, str] = {}
    with tempfile.TemporaryDirectory(prefix="frictionnet-bench-cold-") as tmp:
        d = Path(tmp)
        _make_inputs(d, set(names), pythonpath)
        for name in names:
            template, default_repeats = COLD_COMMANDS[name]
            best: ColdTime | None = None
            for k in range(max(1, repeats or default_repeats)):
                argv = [a.format(k=k) for a in template]
                extra = ({"NUMBA_CACHE_DIR": tempfile.mkdtemp(prefix="numba-", dir=d)}
                         if name in _EMPTY_CACHE else None)
                run = time_cold(argv, cwd=d, pythonpath=pythonpath, env=extra)
                runs.append({"command": name, "wall_s": run.wall_s, "cpu_s": run.cpu_s,
                             "returncode": run.returncode})
                if run.returncode != 0:
                    tail = (run.stderr.strip().splitlines() or [""])[-1]
                    failures[name] = f"exit {run.returncode}: {tail}"
                    _log.warning("bench cold: frictionnet %s: %s", " ".join(argv),
                                 failures[name])
                    best = None
                    break
                if best is None or run.wall_s < best.wall_s:
                    best = run
            if best is not None:
                out[f"cold_{name}_s"] = best.wall_s
                out[f"cold_{name}_cpu_s"] = best.cpu_s
    out["cold_runs"] = runs
    out["cold_failures"] = failures
    return out
