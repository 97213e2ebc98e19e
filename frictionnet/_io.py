"""Private file helpers shared by every stage: no partial output, OS errors as input errors.

* `atomic_path` / `atomic_paths`: write beside the destination and rename into place at the
  end (all files or none); special files (a FIFO, ``/dev/stdout``, ``/dev/null``) are written
  directly, never replaced by a rename.
* `staged_folder`: an output folder written beside its destination and renamed into place at
  the end, under a lock, so an interrupted or killed run leaves the previous folder intact
  (or nothing), and two runs to the same folder do not mix.
* `check_output_file` / `check_output_dir` / `check_input_file`: refuse, before any work,
  what cannot be written or read (naming the user's path and option).
* Temporary names are hidden and recognisable: ``.NAME.frictionnet-tmp-PID-XXXX``; stale
  ones left by a killed run (its PID gone) are removed by the next run on the same target.
* `os_error_message`: an `OSError` as one line naming the user's path (never a temp file).
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import shutil
import stat
import tempfile
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from .errors import InputError

__all__ = ["atomic_path", "atomic_paths", "staged_folder", "write_json",
           "read_json", "sidecar_json", "json_default", "check_output_file",
           "check_output_dir", "check_input_file", "os_error_message", "human_seconds",
           "shown_path", "is_special_file", "StagedFolder", "TMP_TAG", "LOG_FORMAT",
           "LOG_FORMAT_VERSION"]

#: Marker in every temporary file or folder name this package creates.
TMP_TAG = "frictionnet-tmp"
#: Format id and version of a log's metadata (``LOG.json``): written by the simulated rig
#: (`frictionnet.rig`), checked by the log readers (`frictionnet.rig`, `frictionnet.data`).
LOG_FORMAT = "frictionnet-log"
LOG_FORMAT_VERSION = 1
_NAME_KEEP = 60            # characters of the target's name kept in a temporary name
_STAGE_ENV = "FRICTIONNET_STAGE_"   # + a hash of the folder: its stage, for DDP workers
_TMP_RE = re.compile(r"\.(?P<name>[^/]*?)\." + TMP_TAG + r"-(?P<pid>\d+)-[^/]*")


# ----------------------------------------------------------------------------- temp names
def _tmp_prefix(final: Path, kind: str = "") -> str:
    """Hidden, recognisable and short enough for any file system: ``.NAME.TAG-PID-``."""
    return f".{final.name[:_NAME_KEEP]}.{TMP_TAG}-{os.getpid()}-{kind}"


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:     # someone else's live process
        return True
    return True


def _clean_stale(final: Path) -> None:
    """Remove temporaries of ``final`` left by runs that were killed (their PID is gone)."""
    parent = final.parent
    if not parent.is_dir():
        return
    start = f".{final.name[:_NAME_KEEP]}.{TMP_TAG}-"
    try:
        entries = list(parent.iterdir())
    except OSError:
        return
    for q in entries:
        if not q.name.startswith(start):
            continue
        m = _TMP_RE.fullmatch(q.name)
        if m is None or _pid_alive(int(m["pid"])):
            continue
        with contextlib.suppress(OSError):
            if q.is_dir() and not q.is_symlink():
                shutil.rmtree(q)
            else:
                q.unlink()


def _user_path(name: str) -> str:
    """A path as the user knows it: temporary names mapped back to their target."""
    def repl(m: re.Match[str]) -> str:
        return m["name"]
    return _TMP_RE.sub(repl, name)


def os_error_message(exc: OSError, path: str | os.PathLike[str] | None = None,
                     action: str = "") -> str:
    """One line for an `OSError`: the user's path (not a temporary file) and the reason.

    Parameters
    ----------
    exc : OSError
        The error.
    path : path-like, optional
        The path the user gave (default: the error's own file name, temp names mapped back).
    action : str
        What was being done, e.g. ``"cannot write"``.
    """
    where = str(path) if path is not None else _user_path(str(exc.filename or ""))
    reason = exc.strerror or str(exc)
    if exc.errno == errno.ENAMETOOLONG:
        reason = "file name too long for the file system"
    what = f"{action}: " if action else ""
    return f"{where}: {what}{reason}" if where else f"{what}{reason}"


def _umask_mode(mode: int) -> int:
    umask = os.umask(0)
    os.umask(umask)
    return mode & ~umask


def is_special_file(p: Path) -> bool:
    """True for a path that must be written in place: a FIFO, a device, anything under
    ``/proc``, or a link such as ``/dev/stdout`` or ``/dev/fd/1`` (even when it leads to a
    regular file: that file is the shell's redirection, renaming onto it would lose it).
    """
    text = str(p.absolute())
    if text.startswith("/proc/"):
        return True
    try:
        st = os.stat(p)
    except OSError:
        return False
    if not (stat.S_ISREG(st.st_mode) or stat.S_ISDIR(st.st_mode)):
        return True
    return text.startswith("/dev/") and p.is_symlink()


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
        atomic). If the body raises, they are removed and the destinations are untouched;
        if one rename fails, the destinations already replaced are put back. A special file
        (FIFO, device such as ``/dev/stdout``) is yielded as itself and written in place.
        An `OSError` on a destination becomes `InputError` naming that destination.
    """
    finals = [Path(p) for p in paths]
    tmps: list[Path] = []
    special = [is_special_file(f) for f in finals]
    try:
        for final, direct in zip(finals, special, strict=True):
            if direct:
                tmps.append(final)
                continue
            _clean_stale(final)
            try:
                final.parent.mkdir(parents=True, exist_ok=True)
                fd, tmp = tempfile.mkstemp(prefix=_tmp_prefix(final),
                                           suffix=final.suffix[:16], dir=final.parent)
            except OSError as exc:
                raise InputError(os_error_message(exc, final, "cannot write")) from None
            os.close(fd)
            tmps.append(Path(tmp))
        try:
            yield list(tmps)
        except OSError as exc:
            if exc.filename is None or str(exc.filename) not in {str(t) for t in tmps}:
                raise
            final = finals[[str(t) for t in tmps].index(str(exc.filename))]
            raise InputError(os_error_message(exc, final, "cannot write")) from None
        _commit([(t, f) for t, f, d in zip(tmps, finals, special, strict=True) if not d])
    finally:
        for tmp, direct in zip(tmps, special, strict=True):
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


def _commit(pairs: list[tuple[Path, Path]]) -> None:
    """Move every temporary file onto its destination, all or none."""
    backups: list[tuple[Path, Path]] = []
    done: list[Path] = []
    try:
        for tmp, final in pairs:
            if final.is_dir():
                raise InputError(f"{final}: is a folder, expected a file path")
            if tmp.exists():
                os.chmod(tmp, _umask_mode(0o666))  # mkstemp creates 0600
            if len(pairs) > 1 and final.exists():
                fd, bak = tempfile.mkstemp(prefix=_tmp_prefix(final, "bak-"), dir=final.parent)
                os.close(fd)
                os.replace(final, bak)
                backups.append((final, Path(bak)))
        for tmp, final in pairs:
            os.replace(tmp, final)
            done.append(final)
    except OSError as exc:
        _undo(done, backups)
        raise InputError(os_error_message(exc, None, "cannot write")) from None
    except BaseException:
        _undo(done, backups)
        raise
    for _, bak in backups:
        with contextlib.suppress(OSError):
            bak.unlink()


def _undo(done: list[Path], backups: list[tuple[Path, Path]]) -> None:
    for final in done:
        with contextlib.suppress(OSError):
            final.unlink()
    for final, bak in backups:
        with contextlib.suppress(OSError):
            os.replace(bak, final)


# ----------------------------------------------------------------------------- staged folders
class _Lock:
    """An exclusive ``fcntl`` lock on ``.NAME.frictionnet-lock`` beside a folder."""

    def __init__(self, folder: Path, option: str) -> None:
        import fcntl

        self.path = folder.parent / f".{folder.name[:_NAME_KEEP]}.frictionnet-lock"
        try:
            self.fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise InputError(os_error_message(exc, folder, f"{option}: cannot write")) from None
        try:
            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            other = os.read(self.fd, 32).decode(errors="replace").strip() or "?"
            os.close(self.fd)
            raise InputError(f"{folder}: {option}: another frictionnet run (pid {other}) is "
                             "writing this folder; wait for it or choose another folder"
                             ) from None
        os.ftruncate(self.fd, 0)
        os.write(self.fd, str(os.getpid()).encode())

    def release(self) -> None:
        import fcntl

        with contextlib.suppress(OSError):
            self.path.unlink()
        fcntl.flock(self.fd, fcntl.LOCK_UN)
        os.close(self.fd)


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
    second run on the same ``path`` while one is running is refused (`InputError`).

    Parameters
    ----------
    path : path-like
        The output folder.
    overwrite : bool
        Replace a non-empty folder.
    option : str
        The option that named the folder, for error messages.
    inputs : tuple of path-like
        Input files the folder must not be.

    Yields
    ------
    StagedFolder
        ``.stage`` is the (empty) folder to write into; ``.shown(p)`` maps a path in it to
        where it will be.
    """
    out = check_output_dir(path, option=option, inputs=inputs)
    key = _STAGE_ENV + f"{zlib.crc32(os.fsencode(out.absolute())):08x}"
    inherited = os.environ.get(key)
    if inherited and os.environ.get("LOCAL_RANK", "0") != "0":
        # a data-parallel worker that Lightning started: write into the parent's stage
        yield StagedFolder(Path(inherited), out)
        return
    parent = out.parent
    created = []
    q = parent
    while not q.exists() and q != q.parent:
        created.append(q)
        q = q.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(os_error_message(exc, out, f"{option}: cannot create")) from None
    lock = None
    stage = None
    try:
        lock = _Lock(out, option)
        _clean_stale(out)
        if out.is_dir() and any(out.iterdir()) and not overwrite:
            raise InputError(f"{out}: {option}: folder exists and is not empty "
                             "(choose another folder or pass --overwrite)")
        try:
            stage = Path(tempfile.mkdtemp(prefix=_tmp_prefix(out, "stage-"), dir=parent))
        except OSError as exc:
            raise InputError(os_error_message(exc, out, f"{option}: cannot write")) from None
        os.environ[key] = str(stage.absolute())
        staged = StagedFolder(stage, out)
        _ACTIVE.append(staged)
        try:
            yield staged
        finally:
            os.environ.pop(key, None)
            _ACTIVE.remove(staged)
        os.chmod(stage, _umask_mode(0o777))
        if out.exists():
            old = Path(tempfile.mkdtemp(prefix=_tmp_prefix(out, "old-"), dir=parent))
            os.replace(out, old / out.name)
            os.replace(stage, out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(stage, out)
        stage = None
    except BaseException:
        if stage is not None:
            shutil.rmtree(stage, ignore_errors=True)
        if lock is not None:
            lock.release()
            lock = None
        for d in created:      # innermost first, only while still empty
            with contextlib.suppress(OSError):
                d.rmdir()
        raise
    finally:
        if lock is not None:
            lock.release()


def human_seconds(s: float) -> str:
    """A duration for messages: ``"42 s"``, ``"3.5 min"``, ``"2.1 h"``, ``"12 days"``."""
    if s < 120:
        return f"{s:.0f} s"
    if s < 7200:
        return f"{s / 60:.1f} min"
    if s < 172800:
        return f"{s / 3600:.1f} h"
    return f"{s / 86400:.3g} days"


# ----------------------------------------------------------------------------- JSON
def json_default(obj: Any) -> Any:
    """`json.dumps` ``default`` for NumPy scalars and arrays and paths."""
    import numpy as np

    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def write_json(path: str | os.PathLike[str], data: Any) -> None:
    """Write ``data`` as indented JSON, atomically."""
    text = json.dumps(data, indent=2, default=json_default, allow_nan=False) + "\n"
    with atomic_path(path) as tmp:
        tmp.write_text(text)


#: Largest JSON file read as metadata [bytes]; settings files are a few kB.
MAX_JSON_BYTES = 64 * 1024 * 1024


def read_json(path: str | os.PathLike[str]) -> Any:
    """Read a JSON file; raise `InputError` naming the file if it cannot be used.

    Refused: missing or unreadable file, not UTF-8, invalid JSON, a file over
    `MAX_JSON_BYTES`, nesting too deep for the parser.
    """
    p = Path(path)
    try:
        with open(p, "rb") as fh:
            raw = fh.read(MAX_JSON_BYTES + 1)
    except FileNotFoundError:
        raise InputError(f"{p}: file not found") from None
    except IsADirectoryError:
        raise InputError(f"{p}: is a folder, expected a JSON file") from None
    except OSError as exc:
        raise InputError(os_error_message(exc, p, "cannot read")) from None
    if len(raw) > MAX_JSON_BYTES:
        raise InputError(f"{p}: JSON file larger than {MAX_JSON_BYTES // 2**20} MiB")
    try:
        return json.loads(raw.decode("utf-8-sig"))
    except UnicodeDecodeError:
        raise InputError(f"{p}: not a UTF-8 JSON file") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"{p}: invalid JSON at line {exc.lineno}: {exc.msg}") from None
    except RecursionError:
        raise InputError(f"{p}: JSON nested too deeply to be metadata") from None


def sidecar_json(path: str | os.PathLike[str]) -> Path:
    """Return the metadata path beside a data file: ``LOG.csv`` -> ``LOG.json``."""
    p = Path(path)
    return p.with_suffix(".json")


# ----------------------------------------------------------------------------- checks
def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve() or (a.exists() and b.exists() and a.samefile(b))
    except OSError:
        return False


def _name_max(folder: Path) -> int:
    try:
        return os.pathconf(folder, "PC_NAME_MAX")
    except (OSError, ValueError):
        return 255


def _check_parent(p: Path, option: str) -> None:
    """The first existing ancestor of ``p`` must be a folder we can create files in."""
    parent = p.parent
    while not parent.exists():
        if parent.is_symlink() or parent == parent.parent:
            break
        parent = parent.parent
    if parent.exists() and not parent.is_dir():
        raise InputError(f"{p}: {option}: {parent} is a file, not a folder")
    if not parent.is_dir():
        return
    limit = _name_max(parent)
    for part in p.relative_to(parent).parts if p.is_relative_to(parent) else (p.name,):
        if len(os.fsencode(part)) > limit:
            raise InputError(f"{p}: {option}: file name too long for the file system "
                             f"({len(os.fsencode(part))} bytes, at most {limit})")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(f"{p}: {option}: folder {parent} is not writable")
    try:       # a real probe: access() says yes to root on /proc or a read-only mount
        fd, probe = tempfile.mkstemp(prefix=_tmp_prefix(p, "probe-"), dir=parent)
    except OSError as exc:
        raise InputError(os_error_message(exc, p, f"{option}: cannot write in {parent}")
                         ) from None
    os.close(fd)
    os.unlink(probe)


def _output_path(path: str | os.PathLike[str], option: str,
                 inputs: tuple[str | os.PathLike[str] | None, ...]) -> Path:
    """``path`` as a `Path`: not empty and not one of ``inputs`` (InputError otherwise)."""
    p = Path(path)
    if str(p) == "":
        raise InputError(f"{option}: empty path")
    for src in inputs:
        if src is not None and _same_file(p, Path(src)):
            raise InputError(f"{p}: {option}: the output would overwrite the input {src}")
    return p


def check_output_file(path: str | os.PathLike[str], *, option: str,
                      inputs: tuple[str | os.PathLike[str] | None, ...] = ()) -> Path:
    """Check, before any work, that ``path`` can be written as an output file.

    Raises `InputError` (naming the path and ``option``) when ``path`` is an existing folder,
    its folder is a file or cannot be written, its name is too long, or it is one of the
    ``inputs`` (writing it would destroy an input). A special file (FIFO, ``/dev/stdout``)
    is accepted: it is written in place. Returns ``path`` as a `Path`.
    """
    p = _output_path(path, option, inputs)
    if p.is_dir():
        raise InputError(f"{p}: {option}: is a folder, expected a file path")
    if is_special_file(p):
        if not p.exists():
            raise InputError(f"{p}: {option}: cannot create a file under {p.parent}")
        if not os.access(p, os.W_OK):
            raise InputError(f"{p}: {option}: not writable")
        return p
    _check_parent(p, option)
    return p


def check_output_dir(path: str | os.PathLike[str], *, option: str,
                     inputs: tuple[str | os.PathLike[str] | None, ...] = ()) -> Path:
    """Like `check_output_file` for an output folder: it must be a folder or not exist yet."""
    p = _output_path(path, option, inputs)
    if p.exists() and not p.is_dir():
        raise InputError(f"{p}: {option}: is a file, expected a folder")
    if is_special_file(p):
        raise InputError(f"{p}: {option}: cannot write a run folder under {p.parent}")
    if p.is_dir() and not os.access(p, os.W_OK | os.X_OK):
        raise InputError(f"{p}: {option}: folder is not writable")
    _check_parent(p, option)
    return p


def check_input_file(path: str | os.PathLike[str], *, option: str = "") -> Path:
    """Check that ``path`` is a regular file that can be read (more than once).

    A pipe or device (``/dev/stdin``, a FIFO, process substitution) is refused: the readers
    look at a file twice (header, then data). Raises `InputError` naming the path.
    """
    p = Path(path)
    what = f"{option}: " if option else ""
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise InputError(f"{p}: {what}file not found") from None
    except OSError as exc:
        raise InputError(os_error_message(exc, p, f"{what}cannot read".rstrip(": "))) from None
    if stat.S_ISDIR(st.st_mode):
        raise InputError(f"{p}: {what}is a folder (directory), expected a file")
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"{p}: {what}is a pipe or device, not a regular file; save it to a "
                         "file first")
    if not os.access(p, os.R_OK):
        raise InputError(f"{p}: {what}not readable (permission denied)")
    return p
