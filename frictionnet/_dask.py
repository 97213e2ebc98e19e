"""The Dask engine shared by `frictionnet.fleet` and the Monte Carlo evaluation: where many
independent, small tasks run.

* ``scheduler=None`` (default): an embedded ``distributed.LocalCluster`` — worker processes
  with one thread each (as many as this process may use cores, or ``workers``), started by a
  fork server where the OS has one, dashboards off, everything bound to 127.0.0.1; a task
  whose worker dies is re-run once on another worker
  (``distributed.scheduler.allowed-failures = 1``), a second death is a failure.
* ``scheduler="tcp://HOST:PORT"`` (or ``HOST:PORT``): a ``distributed.Client`` on a running
  cluster (``dask scheduler`` / ``dask worker``); the workers must import the same
  frictionnet version and see the same file system. Its own ``allowed-failures`` applies.
* ``scheduler="synchronous"``: every task in this process, one after another (debugging,
  profiling, a machine without spare cores).

Only small, picklable things travel: a task gets paths and settings and returns a small
dict. Results come back as they finish (`Engine.run`). Dask is imported only here, and only
when an engine is opened.
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
import signal
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from .errors import InputError

__all__ = ["SYNCHRONOUS", "Engine", "TaskOutcome", "check_scheduler", "default_workers",
           "ignore_sigint"]

#: ``--scheduler`` value that runs every task in this process.
SYNCHRONOUS = "synchronous"
#: Times a task is re-run after its worker died under it (embedded cluster).
RETRIES_AFTER_WORKER_DEATH = 1
#: Seconds to wait for an external scheduler and for its first worker.
CONNECT_TIMEOUT_S = 30.0
_ADDRESS = re.compile(r"(?:(?P<proto>tcp|tls)://)?(?P<host>\[[0-9a-fA-F:]+\]|[A-Za-z0-9._-]+)"
                      r":(?P<port>\d{1,5})")
_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TaskOutcome:
    """One finished task: its index in the submitted jobs, its value or the exception."""

    index: int
    value: Any = None
    error: BaseException | None = None


def default_workers() -> int:
    """Worker processes of an embedded cluster: the cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def check_scheduler(value: str | None, *, option: str = "--scheduler") -> str | None:
    """``value`` checked: None, ``"synchronous"`` or a scheduler address ``[tcp://]HOST:PORT``.

    Raises
    ------
    InputError
        Anything else (naming ``option``).
    """
    if value is None or value == SYNCHRONOUS:
        return value
    m = _ADDRESS.fullmatch(value.strip())
    if m is None or not 0 < int(m["port"]) < 65536:
        raise InputError(f"{option} {value!r}: expected {SYNCHRONOUS!r} or a scheduler "
                         "address HOST:PORT (e.g. tcp://127.0.0.1:8786, from `dask scheduler`)")
    return value.strip() if m["proto"] else f"tcp://{value.strip()}"


def ignore_sigint() -> None:
    """Make this (worker) process ignore Ctrl-C: the client process handles it and shuts
    the workers down, instead of every worker printing its own traceback.
    """
    with contextlib.suppress(ValueError):      # not the main thread: nothing to do
        signal.signal(signal.SIGINT, signal.SIG_IGN)


class Engine:
    """Run independent tasks on Dask distributed (or in this process); a context manager.

    Parameters
    ----------
    scheduler : str, optional
        None (an embedded ``LocalCluster``), ``"synchronous"`` or a scheduler address.
    workers : int, optional
        Worker processes of the embedded cluster (default: the cores this process may
        use); not allowed with an address (the cluster has its own).
    option : str
        The option that named ``scheduler``, for error messages.

    Examples
    --------
    >>> with Engine("synchronous") as engine:
    ...     done = sorted(o.value for o in engine.run(abs, [-2, 1]))
    >>> done
    [1, 2]
    """

    def __init__(self, scheduler: str | None = None, workers: int | None = None, *,
                 option: str = "--scheduler") -> None:
        self.scheduler = check_scheduler(scheduler, option=option)
        if workers is not None and (not isinstance(workers, int) or workers < 1):
            raise InputError(f"--workers: must be an integer ≥ 1, got {workers!r}")
        if workers is not None and self.scheduler not in (None,):
            raise InputError(f"--workers applies to the embedded cluster, not to "
                             f"{option} {self.scheduler} (start that cluster's workers "
                             "with `dask worker`)")
        self.option = option
        self.requested_workers = workers
        self.client: Any = None
        self.cluster: Any = None
        self._stack = contextlib.ExitStack()

    # ------------------------------------------------------------------ life cycle
    @property
    def kind(self) -> str:
        """``"synchronous"``, ``"local"`` (embedded cluster) or ``"external"``."""
        if self.scheduler == SYNCHRONOUS:
            return "synchronous"
        return "local" if self.scheduler is None else "external"

    @property
    def n_workers(self) -> int:
        """Workers that run tasks now (1 for the synchronous engine)."""
        if self.client is None:
            return 1
        return max(1, len(self.client.scheduler_info(n_workers=-1)["workers"]))

    def describe(self) -> str:
        """One line: what runs the tasks."""
        if self.kind == "synchronous":
            return "this process, one task after another (synchronous)"
        n = self.n_workers
        where = "embedded LocalCluster on 127.0.0.1" if self.kind == "local" \
            else f"scheduler {self.scheduler}"
        return f"{where}, {n} worker{'s' if n != 1 else ''}"

    def __enter__(self) -> Engine:
        try:
            if self.kind == "local":
                self._start_local()
            elif self.kind == "external":
                self._connect()
        except BaseException:
            self._stack.close()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Shut the embedded cluster down (or disconnect); idempotent."""
        self._stack.close()
        self.client = self.cluster = None

    def _start_local(self) -> None:
        import dask
        from distributed import Client, LocalCluster

        n = self.requested_workers or default_workers()
        with dask.config.set({
                "distributed.scheduler.allowed-failures": RETRIES_AFTER_WORKER_DEATH,
                # one task per worker thread at a time: a worker's death then counts only
                # against the task it was running, not against one queued behind it
                "distributed.scheduler.worker-saturation": 1.0,
                # long pure-Python tasks hold the GIL: no "event loop unresponsive" noise
                "distributed.admin.tick.limit": "1h",
                "distributed.worker.multiprocessing-method": _start_method()}):
            self.cluster = self._stack.enter_context(LocalCluster(
                n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                scheduler_port=0, dashboard_address=None, worker_dashboard_address=None,
                # the scheduler's small HTTP server (health routes) on a free local port
                scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                silence_logs=logging.ERROR))
            self.client = self._stack.enter_context(Client(self.cluster))
        self.client.run(ignore_sigint)

    def _connect(self) -> None:
        from distributed import Client

        from ._version import __version__

        try:
            self.client = self._stack.enter_context(
                Client(self.scheduler, timeout=CONNECT_TIMEOUT_S))
        except (OSError, TimeoutError) as exc:
            raise InputError(f"{self.option} {self.scheduler}: cannot connect to a Dask "
                             f"scheduler there ({' '.join(str(exc).split())[:160]})") from None
        try:
            self.client.wait_for_workers(1, timeout=CONNECT_TIMEOUT_S)
        except TimeoutError:
            raise InputError(f"{self.option} {self.scheduler}: no worker connected within "
                             f"{CONNECT_TIMEOUT_S:g} s (start some with `dask worker "
                             f"{self.scheduler}`)") from None
        versions = self.client.run(_frictionnet_version)
        other = {w: v for w, v in versions.items() if v != __version__}
        if other:
            worker, version = next(iter(other.items()))
            raise InputError(f"{self.option} {self.scheduler}: worker {worker} runs "
                             f"frictionnet {version}, this process {__version__}; install "
                             "the same version on every worker")

    def check_visible(self, folder: str | os.PathLike[str], *, option: str) -> None:
        """Refuse a cluster whose workers cannot see ``folder`` (no shared file system)."""
        if self.client is None:
            return
        path = os.path.abspath(os.fspath(folder))
        seen = self.client.run(os.path.isdir, path)
        blind = [w for w, ok in seen.items() if not ok]
        if blind:
            raise InputError(f"{path}: {option}: not visible from worker {blind[0]} of "
                             f"{self.scheduler} (the workers need the same file system)")

    # ------------------------------------------------------------------ running
    def run(self, fn: Callable[[Any], Any], jobs: Sequence[Any], *,
            keys: Sequence[str] | None = None) -> Iterator[TaskOutcome]:
        """Run ``fn(job)`` for every job; yield each `TaskOutcome` as it finishes.

        ``fn`` must be importable by the workers (a module-level function of the package).
        An exception in a task (or a worker lost twice under it) is that task's outcome,
        never raised here. On `KeyboardInterrupt` (or any exception in the caller while it
        iterates) the unfinished tasks are cancelled.

        Parameters
        ----------
        fn : callable
            The task.
        jobs : sequence
            One argument per task (small and picklable: paths, settings).
        keys : sequence of str, optional
            Dask task keys (unique names shown on a dashboard); default generated.
        """
        if self.kind == "synchronous":
            yield from self._run_here(fn, jobs)
            return
        from distributed import as_completed

        if self.client is None:
            raise RuntimeError("Engine.run outside its `with` block")
        if not jobs:
            return
        kw = {"key": list(keys)} if keys is not None else {}
        futures = self.client.map(fn, list(jobs), pure=False, retries=0, **kw)
        index = {f.key: i for i, f in enumerate(futures)}
        try:
            # results come back in batches, not one round trip per task
            for fut, value in as_completed(futures, with_results=True, raise_errors=False):
                i = index[fut.key]
                if fut.status == "error":    # the task's own error, or KilledWorker
                    yield TaskOutcome(i, error=fut.exception())
                else:
                    yield TaskOutcome(i, value=value)
                fut.release()
        finally:
            with contextlib.suppress(Exception):
                self.client.cancel([f for f in futures if not f.done()])

    @staticmethod
    def _run_here(fn: Callable[[Any], Any], jobs: Sequence[Any]) -> Iterator[TaskOutcome]:
        for i, job in enumerate(jobs):
            try:
                value = fn(job)
            except Exception as exc:
                yield TaskOutcome(i, error=exc)
            else:
                yield TaskOutcome(i, value=value)


def _start_method() -> str:
    """How the embedded cluster starts its worker processes: ``forkserver`` where the OS has
    it (workers forked from a clean server that has imported Dask, NumPy and pandas once; a
    worker's exit skips the interpreter's tear-down of torch and Lightning, which costs about
    1.5 s per worker with ``spawn``), else ``spawn``.
    """
    import multiprocessing

    return "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() \
        else "spawn"


def _frictionnet_version() -> str:
    from ._version import __version__

    return __version__
