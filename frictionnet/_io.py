"""Private file helpers shared by every stage: no partial output, OS errors as input errors.

* `check_output_file` / `check_output_dir` / `check_input_file`: refuse, before any work,
  what cannot be written or read (naming the user's path and option). Every reader of a
  user's file (log, patterns, weights, rig file, reference, sidecar) goes through
  `check_input_file` (`read_json` does for the sidecars).
* `os_error_message`: an `OSError` as one line naming the user's path (never a temp file).
* JSON: `read_json` (refusing what cannot be metadata), `write_json` (atomic).
* Staged writes, re-exported from `frictionnet._staging`: `atomic_path` / `atomic_paths`
  (files renamed into place at the end; special files such as a FIFO, ``/dev/stdout`` or
  ``/dev/null`` are written directly), `staged_folder` (an output folder written as a hidden
  stage and renamed into place, under a lock) and `staged_outputs` (one command's outputs,
  files and folders, renamed into place together, or none).
* Temporary names are hidden and recognisable: ``.NAME.frictionnet-tmp-PID-XXXX``; those left
  by a killed run (its PID gone), and its lock files, are removed by the next run writing in
  that folder.
"""

from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import re
import shutil
import stat
import tempfile
from pathlib import Path
from typing import Any

from .errors import InputError

#: names `frictionnet._staging` defines, re-exported here
_STAGING = ("atomic_path", "atomic_paths", "staged_folder", "staged_outputs", "StagedFolder",
            "FolderLock", "shown_path", "unstaged", "writing_error")
__all__ = ["write_json", "read_json", "sidecar_json", "json_default", "json_finite",
           "check_output_file", "check_output_dir", "check_input_file", "os_error_message",
           "human_seconds", "is_special_file", "TMP_TAG", "LOG_FORMAT", "LOG_FORMAT_VERSION",
           *_STAGING]

#: Marker in every temporary file or folder name this package creates.
TMP_TAG = "frictionnet-tmp"
#: Suffix of the lock file beside a folder being written (``.NAME.frictionnet-lock``).
LOCK_TAG = "frictionnet-lock"
#: Format id and version of a log's metadata (``LOG.json``): written by the simulated rig
#: (`frictionnet.rig`), checked by the log readers (`frictionnet.rig`, `frictionnet.data`).
LOG_FORMAT = "frictionnet-log"
LOG_FORMAT_VERSION = 1
_NAME_KEEP = 60            # characters of the target's name kept in a temporary name
STAGE_ENV = "FRICTIONNET_STAGE_"   # + a hash of the folder: its stage, for DDP workers
_TMP_RE = re.compile(r"\.(?P<name>[^/]*?)\." + TMP_TAG + r"-(?P<pid>\d+)-[^/]*")


def __getattr__(name: str) -> Any:
    if name in _STAGING:       # imported on first use: _staging builds on this module
        from . import _staging

        return getattr(_staging, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# ----------------------------------------------------------------------------- temp names
def tmp_prefix(final: Path, kind: str = "") -> str:
    """Hidden, recognisable and short enough for any file system: ``.NAME.TAG-PID-``."""
    return f".{final.name[:_NAME_KEEP]}.{TMP_TAG}-{os.getpid()}-{kind}"


def lock_path(folder: Path) -> Path:
    """The lock file of an output folder: ``.NAME.frictionnet-lock`` beside it."""
    return folder.parent / f".{folder.name[:_NAME_KEEP]}.{LOCK_TAG}"


def _remove_stale_lock(path: Path) -> None:
    """Remove a lock file nobody holds (its run was killed); a held one stays."""
    import fcntl

    try:
        fd = os.open(path, os.O_RDWR)
    except OSError:
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:            # held: a live run
        os.close(fd)
        return
    try:                       # a holder checks that the file it locked is still there
        if os.path.samestat(os.fstat(fd), os.stat(path)):
            path.unlink()
    except OSError:
        pass
    finally:
        os.close(fd)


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


def clean_stale(final: Path) -> None:
    """Remove the temporaries that runs which were killed (their PID is gone) left in the
    folder of ``final``: theirs for any target (a killed run's figure, say, even when this
    run writes no figure), never a live process's.
    """
    parent = final.parent
    if not parent.is_dir():
        return
    try:
        entries = list(parent.iterdir())
    except OSError:
        return
    for q in entries:
        if q.name.startswith(".") and q.name.endswith("." + LOCK_TAG):
            _remove_stale_lock(q)
            continue
        if TMP_TAG not in q.name:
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


def umask_mode(mode: int) -> int:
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


def json_finite(v: Any) -> Any:
    """``v`` with every non-finite float (NaN, ±inf) replaced by None, recursively (JSON)."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: json_finite(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [json_finite(x) for x in v]
    return v


def write_json(path: str | os.PathLike[str], data: Any) -> None:
    """Write ``data`` as indented JSON, atomically."""
    from ._staging import atomic_path

    text = json.dumps(data, indent=2, default=json_default, allow_nan=False) + "\n"
    with atomic_path(path) as tmp:
        tmp.write_text(text)


#: Largest JSON file read as metadata [bytes]; settings files are a few kB.
MAX_JSON_BYTES = 64 * 1024 * 1024


def read_json(path: str | os.PathLike[str]) -> Any:
    """Read a JSON file; raise `InputError` naming the file if it cannot be used.

    Refused: missing or unreadable file, a pipe or device (`check_input_file`), not UTF-8,
    invalid JSON, a file over `MAX_JSON_BYTES`, nesting too deep for the parser.
    """
    p = check_input_file(path, what="JSON file")
    try:
        with open(p, "rb") as fh:
            raw = fh.read(MAX_JSON_BYTES + 1)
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
        fd, probe = tempfile.mkstemp(prefix=tmp_prefix(p, "probe-"), dir=parent)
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


def _inside(child: Path, folder: Path) -> bool:
    try:
        return child.resolve().is_relative_to(folder.resolve())
    except (OSError, RuntimeError):
        return False


def check_output_dir(path: str | os.PathLike[str], *, option: str,
                     inputs: tuple[str | os.PathLike[str] | None, ...] = (),
                     overwrite: bool | None = None) -> Path:
    """Like `check_output_file` for an output folder: it must be a folder or not exist yet.

    The folder is replaced as a whole at the end of the run, so an existing one is refused
    when it is (or holds) the current folder; with ``overwrite`` given, a non-empty one is
    refused unless ``overwrite`` is True, and then if it holds one of the ``inputs``
    (replacing it would delete them).
    """
    p = _output_path(path, option, inputs)
    if p.exists() and not p.is_dir():
        raise InputError(f"{p}: {option}: is a file, expected a folder")
    if is_special_file(p):
        raise InputError(f"{p}: {option}: cannot write a run folder under {p.parent}")
    if p.is_dir():
        if _inside(Path.cwd(), p):
            raise InputError(f"{p}: {option}: is the current folder (or holds it), which the "
                             "run would replace as a whole; name a new folder, e.g. "
                             f"{option} run")
        if not os.access(p, os.W_OK | os.X_OK):
            raise InputError(f"{p}: {option}: folder is not writable")
        if overwrite is not None and any(p.iterdir()):
            if not overwrite:
                raise InputError(f"{p}: {option}: folder exists and is not empty (choose "
                                 "another folder or pass --overwrite)")
            for src in inputs:
                if src is not None and _inside(Path(src), p):
                    raise InputError(f"{p}: {option} --overwrite would delete the input "
                                     f"{src}, which is inside it; choose another folder")
    _check_parent(p, option)
    return p


def check_input_file(path: str | os.PathLike[str], *, option: str = "",
                     what: str = "file") -> Path:
    """Check that ``path`` is a regular file that can be read (more than once).

    Every reader of a user's file calls it first: a pipe or device (``/dev/stdin``, a FIFO,
    process substitution) is refused — the readers look at a file twice (header, then
    data), and opening a FIFO nobody writes to would hang. Raises `InputError` naming the
    path (and ``option``, and ``what`` the file should be: ``"rig file"``).
    """
    p = Path(path)
    pre = f"{option}: " if option else ""
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise InputError(f"{p}: {pre}{what} not found") from None
    except OSError as exc:
        raise InputError(os_error_message(exc, p, f"{pre}cannot read".rstrip(": "))) from None
    if stat.S_ISDIR(st.st_mode):
        raise InputError(f"{p}: {pre}is a folder (directory), expected a {what}")
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"{p}: {pre}is a pipe or device, not a regular {what}; save it to a "
                         "file first")
    if not os.access(p, os.R_OK):
        raise InputError(f"{p}: {pre}not readable (permission denied)")
    return p
