"""Staged writes: every output appears whole, in one step, or not at all.

* `atomic_paths` / `atomic_path`: files written under hidden temporary names beside their
  destinations and renamed into place at the end.
* `staged_folder`: an output folder written as a hidden stage folder beside it and renamed
  into place at the end, under a lock (a second run on the same folder is refused).
* `staged_outputs`: one unit for every file and folder written inside it through the two
  above: they are renamed into place together when it ends, or, if it fails or is
  interrupted, none is and the previous outputs stay byte for byte. Writes into a stage
  folder being written are the stage's (they are in place at once: the stage is private).
  Every command of the CLI runs inside one unit.

The renames of a commit run with SIGINT and SIGTERM blocked, so a signal cannot leave half of
them done. A killed process (SIGKILL) leaves hidden temporaries and at worst a lock file; the
next run writing in that folder removes those whose process is gone (`frictionnet._io`).
Import through `frictionnet._io`, which re-exports these names.
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
import signal
import tempfile
import threading
import zlib
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from ._io import (
    STAGE_ENV,
    check_output_dir,
    clean_stale,
    is_special_file,
    lock_path,
    os_error_message,
    tmp_prefix,
    umask_mode,
)
from .errors import InputError

__all__ = ["atomic_path", "atomic_paths", "staged_folder", "staged_outputs", "StagedFolder",
           "FolderLock", "shown_path", "unstaged", "writing_error"]

#: errno values that mean the disk (or a quota, or a file-size limit) is full
_FULL = {errno.ENOSPC, errno.EFBIG, errno.EDQUOT}


# ----------------------------------------------------------------------------- signals
@contextlib.contextmanager
def _signals_blocked() -> Iterator[None]:
    """SIGINT and SIGTERM held back (delivered at the end) while the body renames files."""
    if threading.current_thread() is not threading.main_thread() \
            or not hasattr(signal, "pthread_sigmask"):
        yield
        return
    held = {signal.SIGINT, signal.SIGTERM}
    old = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


# ----------------------------------------------------------------------------- errors
def writing_error(exc: BaseException, finals: Sequence[Path], tmps: Sequence[Path] = (), *,
                  unnamed: bool = True) -> InputError | None:
    """``exc`` raised while writing ``finals`` (through ``tmps``) as one line naming the
    user's file(s), or None if it is not a write failure of these files.

    An `OSError` on one of the temporaries names its destination; a full disk, quota or
    file-size limit names the file it hit (inside a stage folder: where that file will be)
    or, without a file name (as ``write()`` reports them), the one whose temporary was
    written last when that is clear, else every destination; with
    ``unnamed`` any `OSError` without a file name and errno counts as a write failure too.
    A library error that reports a full disk in its message (torch's "file write failed")
    names every destination.
    """
    names = [str(t) for t in tmps]
    hit = _last_written(tmps) if len(finals) == len(tmps) else None
    # write() names no file: the one written last is the one being written when it failed
    where = ", ".join(str(shown_path(f)) for f in (finals if hit is None else [finals[hit]]))
    if isinstance(exc, OSError):
        name = exc.filename
        if name is not None and str(name) in names:
            return InputError(os_error_message(exc, shown_path(finals[names.index(str(name))]),
                                               "cannot write"))
        if exc.errno in _FULL or (unnamed and exc.errno is None and name is None):
            return InputError(os_error_message(
                exc, where if name is None else shown_path(name), "cannot write"))
        return None
    text = str(exc)
    for reason in ("No space left on device", "File too large", "Disk quota exceeded",
                   "file write failed"):
        if reason in text:
            return InputError(f"{where}: cannot write: {reason}")
    return None


def _last_written(tmps: Sequence[Path]) -> int | None:
    """Index of the temporary written last (newest modification), None if unknown."""
    times = []
    for t in tmps:
        try:
            st = os.stat(t)
        except OSError:
            return None
        times.append((st.st_mtime_ns, st.st_size))
    if len(times) < 2:
        return None
    newest = max(times)
    return times.index(newest) if times.count(newest) == 1 and newest[1] > 0 else None


def _make_parents(folder: Path) -> list[Path]:
    """Create ``folder`` and its missing parents; return those created, innermost first."""
    created = []
    q = folder
    while not q.exists() and q != q.parent:
        created.append(q)
        q = q.parent
    folder.mkdir(parents=True, exist_ok=True)
    return created


def _remove_empty(folders: Sequence[Path]) -> None:
    for d in folders:      # innermost first, only while still empty
        with contextlib.suppress(OSError):
            d.rmdir()


# ----------------------------------------------------------------------------- commit
def _commit(files: Sequence[tuple[Path, Path]], folders: Sequence[tuple[Path, Path]]) -> None:
    """Rename every (temporary, destination) file and (stage, destination) folder into
    place, all or none: with more than one, the previous destinations are moved aside
    first and put back if a rename fails.
    """
    backups: list[tuple[Path, Path, Path | None]] = []   # (final, its backup, holder folder)
    done: list[Path] = []
    several = len(files) + len(folders) > 1
    with _signals_blocked():
        try:
            for tmp, final in files:
                if final.is_dir():
                    raise InputError(f"{final}: is a folder, expected a file path")
                if tmp.exists():
                    os.chmod(tmp, umask_mode(0o666))  # mkstemp creates 0600
            for stage, _ in folders:
                os.chmod(stage, umask_mode(0o777))     # mkdtemp creates 0700
            if several:
                for _, final in files:
                    if final.exists():
                        fd, bak = tempfile.mkstemp(prefix=tmp_prefix(final, "bak-"),
                                                   dir=final.parent)
                        os.close(fd)
                        os.replace(final, bak)
                        backups.append((final, Path(bak), None))
            for _, out in folders:
                if out.exists():
                    holder = Path(tempfile.mkdtemp(prefix=tmp_prefix(out, "old-"),
                                                   dir=out.parent))
                    os.replace(out, holder / out.name)
                    backups.append((out, holder / out.name, holder))
            for tmp, final in files:
                os.replace(tmp, final)
                done.append(final)
            for stage, out in folders:
                os.replace(stage, out)
                done.append(out)
        except BaseException as exc:
            _undo(done, backups)
            if isinstance(exc, OSError):
                raise InputError(os_error_message(exc, None, "cannot write")) from None
            raise
    for _, bak, holder in backups:
        if holder is None:
            with contextlib.suppress(OSError):
                bak.unlink()
        else:
            shutil.rmtree(holder, ignore_errors=True)


def _undo(done: list[Path], backups: list[tuple[Path, Path, Path | None]]) -> None:
    for final in done:
        if final.is_dir() and not final.is_symlink():
            shutil.rmtree(final, ignore_errors=True)
        else:
            with contextlib.suppress(OSError):
                final.unlink()
    for final, bak, holder in backups:
        with contextlib.suppress(OSError):
            os.replace(bak, final)
        if holder is not None:
            with contextlib.suppress(OSError):
                holder.rmdir()


# ----------------------------------------------------------------------------- the unit
class _Unit:
    """The pending outputs of one `staged_outputs` block; ``committed`` once in place."""

    def __init__(self) -> None:
        self.files: dict[Path, Path] = {}                 # destination -> temporary
        self.folders: dict[Path, tuple[Path, Any]] = {}   # destination -> (stage, lock)
        self.created: list[Path] = []                     # folders made for the outputs
        self.committed = False

    def add_file(self, tmp: Path, final: Path) -> None:
        key = final.absolute()
        old = self.files.pop(key, None)
        if old is not None:               # written twice: the last version wins
            with contextlib.suppress(OSError):
                old.unlink()
        self.files[key] = tmp

    def add_folder(self, stage: Path, out: Path, lock: Any) -> None:
        self.folders[out.absolute()] = (stage, lock)

    def destinations(self) -> list[Path]:
        """Every output waiting to be renamed into place, and the folders being staged."""
        return [*self.files, *self.folders, *(s.final for s in _ACTIVE)]

    def _release(self) -> None:
        for _, lock in self.folders.values():
            if lock is not None:
                lock.release()

    def commit(self) -> None:
        # a signal arriving meanwhile is delivered when this block ends: after the renames
        # and the clean-up, with ``committed`` already set
        with _signals_blocked():
            try:
                _commit([(t, f) for f, t in self.files.items()],
                        [(s, f) for f, (s, _) in self.folders.items()])
            except BaseException:
                self.discard()
                raise
            self.committed = True
            self._release()

    def discard(self) -> None:
        with _signals_blocked():
            for tmp in self.files.values():
                with contextlib.suppress(OSError):
                    tmp.unlink()
            for stage, _ in self.folders.values():
                shutil.rmtree(stage, ignore_errors=True)
            self._release()
            _remove_empty(sorted(self.created, key=lambda p: len(p.parts), reverse=True))


_LOCAL = threading.local()     # .unit: the `staged_outputs` block of this thread


def _unit() -> _Unit | None:
    return getattr(_LOCAL, "unit", None)


@contextlib.contextmanager
def staged_outputs() -> Iterator[_Unit]:
    """Every output written inside appears at the end, all together, or none does.

    Files written through `atomic_paths` / `atomic_path` (`frictionnet._io.write_json`, the
    figures, logs, patterns, weights and reports of the library) and folders written
    through `staged_folder` stay under their hidden temporary names until the block ends;
    then they are renamed into place together (signals held back meanwhile). If the body
    raises (an error, Ctrl-C, SIGTERM), nothing is renamed, the temporaries are removed,
    folders created for the outputs are removed again, and every previous output stays as
    it was. A block inside another one joins it. Special files (a FIFO, ``/dev/stdout``)
    cannot be staged: they are written in place as the body runs.

    A file written inside the block is not at its destination before the block ends: a
    step that reads back an earlier step's output writes into a `staged_folder` (whose
    files are in place within its stage at once) or keeps the data in memory.

    Yields
    ------
    object
        Its ``committed`` attribute is True once the outputs are in place (a signal that
        arrives during the renames is delivered after them, when it is already True).
    """
    unit = _unit()
    if unit is not None:
        yield unit
        return
    unit = _Unit()
    _LOCAL.unit = unit
    try:
        yield unit
    except BaseException:
        _LOCAL.unit = None
        unit.discard()
        raise
    _LOCAL.unit = None
    unit.commit()


@contextlib.contextmanager
def unstaged() -> Iterator[None]:
    """Work whose files go straight to their destinations, outside the surrounding
    `staged_outputs` block: a command's scratch work in its own temporary folder (the
    bench's inputs and runs), which later steps read back at once.
    """
    unit = _unit()
    _LOCAL.unit = None
    try:
        yield
    finally:
        _LOCAL.unit = unit


# ----------------------------------------------------------------------------- atomic files
@contextlib.contextmanager
def atomic_paths(*paths: str | os.PathLike[str]) -> Iterator[list[Path]]:
    """Yield one temporary path per destination; move them all into place on success.

    Parameters
    ----------
    *paths : path-like
        Final destinations (their folders are created if needed).

    Yields
    ------
    list of Path
        Temporary files beside the destinations (same file system, so each rename is
        atomic). If the body raises, they are removed and the destinations (and folders)
        are as before; if one rename fails, the destinations already replaced are put
        back. Inside `staged_outputs` the renames wait for the end of that block. A
        special file (FIFO, device such as ``/dev/stdout``) is yielded as itself and
        written in place. An `OSError` on a destination (or a full disk) becomes
        `InputError` naming that destination.
    """
    finals = [Path(p) for p in paths]
    special = [is_special_file(f) for f in finals]
    tmps: list[Path] = []
    created: list[Path] = []
    unit = _unit()
    handed = False
    try:
        for final, direct in zip(finals, special, strict=True):
            if direct:
                tmps.append(final)
                continue
            clean_stale(final)
            try:
                created += _make_parents(final.parent)
                fd, tmp = tempfile.mkstemp(prefix=tmp_prefix(final),
                                           suffix=final.suffix[:16], dir=final.parent)
            except OSError as exc:
                raise InputError(os_error_message(exc, shown_path(final), "cannot write")
                                 ) from None
            os.close(fd)
            tmps.append(Path(tmp))
        try:
            yield list(tmps)
        except (OSError, RuntimeError) as exc:
            err = writing_error(exc, [f for f, d in zip(finals, special, strict=True)
                                      if not d] or finals, tmps)
            if err is None:
                raise
            raise err from None
        pairs = [(t, f) for t, f, d in zip(tmps, finals, special, strict=True) if not d]
        if unit is not None and not any(_in_stage(f) for f in finals):
            for tmp, final in pairs:
                unit.add_file(tmp, final)
            unit.created += created
            handed = True
        else:
            _commit(pairs, [])
    except BaseException:
        _remove_after(tmps, special)
        _remove_empty(created)
        handed = True
        raise
    finally:
        if not handed:
            _remove_after(tmps, special)


def _remove_after(tmps: list[Path], special: list[bool]) -> None:
    for tmp, direct in zip(tmps, special, strict=False):
        if not direct:
            with contextlib.suppress(OSError):
                tmp.unlink()


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; move it into place only on success.

    Parameters
    ----------
    path : path-like
        Final destination. Its parent folder is created if needed.

    Yields
    ------
    Path
        A temporary file in the same folder (see `atomic_paths`). If the body raises, the
        temporary file is removed and ``path`` is untouched.
    """
    with atomic_paths(path) as (tmp,):
        yield tmp


# ----------------------------------------------------------------------------- staged folders
class FolderLock:
    """An exclusive ``fcntl`` lock on ``.NAME.frictionnet-lock`` beside a folder."""

    def __init__(self, folder: Path, option: str) -> None:
        import fcntl

        self.path = lock_path(folder)
        for _ in range(100):
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                raise InputError(os_error_message(exc, folder, f"{option}: cannot write")
                                 ) from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                other = os.read(fd, 32).decode(errors="replace").strip() or "?"
                os.close(fd)
                raise InputError(f"{folder}: {option}: another frictionnet run (pid {other}) "
                                 "is writing this folder; wait for it or choose another "
                                 "folder") from None
            # the file may have been removed between open and flock (its holder released
            # it, or a run removed it as stale): lock the one that is there now
            try:
                same = os.path.samestat(os.fstat(fd), os.stat(self.path))
            except OSError:
                same = False
            if same:
                break
            os.close(fd)
        self.fd = fd
        os.ftruncate(self.fd, 0)
        os.write(self.fd, str(os.getpid()).encode())

    def release(self) -> None:
        import fcntl

        if self.fd < 0:
            return
        with contextlib.suppress(OSError):
            self.path.unlink()
        fcntl.flock(self.fd, fcntl.LOCK_UN)
        os.close(self.fd)
        self.fd = -1


class StagedFolder:
    """Where a staged run writes (`stage`) and where its outputs end up (`final`)."""

    def __init__(self, stage: Path, final: Path) -> None:
        self.stage = stage
        self.final = final

    def __fspath__(self) -> str:
        return str(self.stage)

    def shown(self, path: str | os.PathLike[str] | None) -> Path | None:
        """The final location of ``path`` (a path inside the stage folder, or inside the
        stage of an enclosing staged folder).
        """
        if path is None:
            return None
        p = Path(path)
        return shown_path(self._map(p) or p)

    def _map(self, p: Path) -> Path | None:
        for base in (self.stage, self.stage.absolute(), self.stage.resolve()):
            with contextlib.suppress(ValueError):
                return self.final / p.relative_to(base)
        return None


_ACTIVE: list[StagedFolder] = []      # staged folders being written, innermost last


def _in_stage(p: Path) -> bool:
    """True if ``p`` is inside the stage of a staged folder being written."""
    return any(staged._map(p) is not None or staged._map(p.absolute()) is not None
               for staged in _ACTIVE)


def shown_path(path: Any) -> Any:
    """Where ``path`` will be once every staged folder being written is in place.

    Library code that records a path in its outputs (a source file in metadata) records
    ``shown_path(p)``, so no output mentions a hidden stage folder. None stays None.
    """
    if path is None:
        return None
    p = Path(path)
    for staged in reversed(_ACTIVE):
        mapped = staged._map(p)
        if mapped is not None:
            p = mapped
    return p


@contextlib.contextmanager
def staged_folder(path: str | os.PathLike[str], *, overwrite: bool = False,
                  option: str = "--out",
                  inputs: tuple[str | os.PathLike[str] | None, ...] = ()
                  ) -> Iterator[StagedFolder]:
    """Yield a fresh stage folder beside ``path``; rename it to ``path`` once the body succeeds.

    A non-empty ``path`` is refused unless ``overwrite`` (it is then replaced as a whole at
    the very end). If the body fails, is interrupted or the process is killed, ``path`` is
    left as it was (a killed run's stage folder is removed by the next run on ``path``). A
    second run on the same ``path`` while one is running is refused (`InputError`). Inside
    `staged_outputs` the rename (and the lock's release) waits for the end of that block.

    Parameters
    ----------
    path : path-like
        The output folder.
    overwrite : bool
        Replace a non-empty folder.
    option : str
        The option that named the folder, for error messages.
    inputs : tuple of path-like
        Input files the folder must neither be nor (with ``overwrite``) contain.

    Yields
    ------
    StagedFolder
        ``.stage`` is the (empty) folder to write into; ``.shown(p)`` maps a path in it to
        where it will be.
    """
    out = check_output_dir(path, option=option, inputs=inputs, overwrite=overwrite)
    key = STAGE_ENV + f"{zlib.crc32(os.fsencode(out.absolute())):08x}"
    inherited = os.environ.get(key)
    if inherited and os.environ.get("LOCAL_RANK", "0") != "0":
        # a data-parallel worker that Lightning started: write into the parent's stage
        staged = StagedFolder(Path(inherited), out)
        _ACTIVE.append(staged)
        try:
            yield staged
        finally:
            _ACTIVE.remove(staged)
        return
    parent = out.parent
    unit = _unit()
    try:
        created = _make_parents(parent)
    except OSError as exc:
        raise InputError(os_error_message(exc, out, f"{option}: cannot create")) from None
    lock = None
    stage = None
    try:
        lock = FolderLock(out, option)
        clean_stale(out)
        if out.is_dir() and any(out.iterdir()) and not overwrite:
            raise InputError(f"{out}: {option}: folder exists and is not empty "
                             "(choose another folder or pass --overwrite)")
        try:
            stage = Path(tempfile.mkdtemp(prefix=tmp_prefix(out, "stage-"), dir=parent))
        except OSError as exc:
            raise InputError(os_error_message(exc, out, f"{option}: cannot write")) from None
        os.environ[key] = str(stage.absolute())
        staged = StagedFolder(stage, out)
        _ACTIVE.append(staged)
        try:
            yield staged
        except (OSError, RuntimeError) as exc:
            err = writing_error(exc, [out], unnamed=False)
            if err is None:
                raise
            raise err from None
        finally:
            os.environ.pop(key, None)
            _ACTIVE.remove(staged)
        if unit is not None and not _in_stage(out):
            unit.add_folder(stage, out, lock)
            unit.created += created
            lock = stage = None
        else:
            _commit([], [(stage, out)])
            stage = None
    except BaseException:
        if stage is not None:
            shutil.rmtree(stage, ignore_errors=True)
        if lock is not None:
            lock.release()
            lock = None
        _remove_empty(created)
        raise
    finally:
        if lock is not None:
            lock.release()
