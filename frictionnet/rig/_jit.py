"""The rig's numba kernels, compiled once per installation: each is compiled for one explicit
signature with numba's on-disk cache (``cache=True``), beside the package or, when that is
not writable, in numba's user-wide cache folder (``NUMBA_CACHE_DIR``, else
``~/.cache/numba``).

numba invalidates a cached function only when *its own* source file changes, not the files
of the functions it inlines; `CachedKernel` therefore keeps a digest of every source file the
kernel depends on next to the cache and drops a stale cache before compiling. Processes that
start on an empty cache take turns (a file lock beside the cache): the first compiles, the
others load what it wrote.
"""

from __future__ import annotations

import contextlib
import hashlib
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

__all__ = ["CachedKernel"]

_ROOT = Path(__file__).resolve().parents[1]


class CachedKernel:
    """A Python function compiled by numba for one signature, cached on disk.

    Parameters
    ----------
    py_func : callable
        The function (plain Python; numba-compilable).
    signature : numba signature
        Its one signature (a first-class function type for a friction right-hand side, see
        `frictionnet.rig._friction.FRICTION_RHS_TYPE`, so that any model shares the code).
    dependencies : tuple of str
        Source files (relative to the package root) whose code the kernel compiles.
    name : str
        Name of the digest stamp in the cache folder.
    """

    def __init__(self, py_func: Callable[..., Any], signature: Any, *,
                 dependencies: tuple[str, ...], name: str) -> None:
        self._py_func = py_func
        self._signature = signature
        self._dependencies = dependencies
        self._name = name
        self._lock = threading.Lock()
        self._dispatcher: Any = None

    def digest(self) -> str:
        """SHA-256 of numba's version and the dependencies' sources."""
        import numba

        h = hashlib.sha256(numba.__version__.encode())
        for rel in self._dependencies:
            h.update((_ROOT / rel).read_bytes())
        return h.hexdigest()

    def __call__(self) -> Any:
        """The compiled dispatcher (compiled, or loaded from the disk cache, on first use)."""
        if self._dispatcher is not None:
            return self._dispatcher
        with self._lock:
            if self._dispatcher is None:
                self._dispatcher = self._compile()
            return self._dispatcher

    def _compile(self) -> Any:
        import numba

        disp = numba.njit(cache=True)(self._py_func)
        cache = getattr(disp, "_cache", None)
        cache_dir = getattr(cache, "cache_path", None)  # numba's chosen cache folder
        folder = Path(cache_dir or ".")
        with _folder_lock(folder / f"{self._name}.lock"):
            # one process compiles, the others wait here and then load what it cached
            stamp = folder / f"{self._name}.deps"
            digest = self.digest()
            try:
                stale = stamp.read_text() != digest
            except OSError:
                stale = True
            if stale and cache is not None:
                cache.flush()  # drop every cached overload of the kernel
            disp.compile(self._signature)
            disp.disable_compile()
            if stale and cache_dir:
                try:
                    stamp.write_text(digest)
                except OSError:  # read-only cache folder: recompile next time, still correct
                    pass
        return disp


@contextlib.contextmanager
def _folder_lock(path: Path) -> Iterator[None]:
    """An exclusive lock between processes on ``path`` (``fcntl.flock``) while compiling:
    two processes that start on an empty cache compile a kernel once, not twice (and neither
    drops the other's fresh cache as stale). Without ``fcntl`` or a writable cache folder,
    no lock (each process compiles, as numba alone would).
    """
    try:
        import fcntl
    except ImportError:          # not POSIX
        yield
        return
    try:
        fh = open(path, "a+b")  # noqa: SIM115 - held open for the lock's lifetime
    except OSError:
        yield
        return
    try:
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
        except OSError:          # a file system without locks
            pass
        yield
    finally:
        fh.close()               # releases the lock
