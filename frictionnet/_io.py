"""Private file helpers: atomic writes so that a failed command leaves no partial output."""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from .errors import InputError

__all__ = ["atomic_path", "fresh_output_folder", "write_json", "read_json", "sidecar_json",
           "check_output_file", "check_output_dir"]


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
        A temporary file in the same folder (same file system, so the rename is atomic).
        If the body raises, the temporary file is removed and ``path`` is untouched.
    """
    final = Path(path)
    final.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{final.name}.", suffix=".tmp" + final.suffix,
                               dir=final.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        if tmp_path.exists():  # mkstemp creates 0600; give the file the usual umask mode
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp_path, 0o666 & ~umask)
        os.replace(tmp_path, final)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        raise


@contextlib.contextmanager
def fresh_output_folder(path: str | os.PathLike[str], *, overwrite: bool = False,
                        option: str = "--out") -> Iterator[Path]:
    """Yield an empty output folder; if the body fails, leave ``path`` as it was.

    A folder that did not exist is removed again, an empty one is emptied again. A non-empty
    folder is refused unless ``overwrite``; then its contents are moved aside first and put
    back if the body fails, or deleted once it succeeds.

    Parameters
    ----------
    path : path-like
        The output folder.
    overwrite : bool
        Replace a non-empty folder.
    option : str
        The option that named the folder, for the error message.

    Yields
    ------
    Path
        The (empty) folder.
    """
    import shutil

    out = check_output_dir(path, option=option)
    existed = out.is_dir()
    full = existed and any(out.iterdir())
    if full and not overwrite:
        raise InputError(f"{out}: output folder exists and is not empty "
                         "(choose another --out or pass --overwrite)")
    backup = None
    if full:
        backup = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
        os.replace(out, backup / out.name)
    out.mkdir(parents=True, exist_ok=True)
    try:
        yield out
    except BaseException:
        shutil.rmtree(out, ignore_errors=True)
        if backup is not None:
            os.replace(backup / out.name, out)
            backup.rmdir()
        elif existed:
            out.mkdir(exist_ok=True)
        raise
    if backup is not None:
        shutil.rmtree(backup, ignore_errors=True)


def _json_default(obj: Any) -> Any:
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
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(data, indent=2, default=_json_default, allow_nan=False) + "\n")


def read_json(path: str | os.PathLike[str]) -> Any:
    """Read a JSON file; raise `InputError` naming the file if it is not valid JSON."""
    p = Path(path)
    try:
        return json.loads(p.read_text())
    except FileNotFoundError:
        raise InputError(f"{p}: file not found") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"{p}: invalid JSON at line {exc.lineno}: {exc.msg}") from None


def sidecar_json(path: str | os.PathLike[str]) -> Path:
    """Return the metadata path beside a data file: ``LOG.csv`` -> ``LOG.json``."""
    p = Path(path)
    return p.with_suffix(".json")


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve() or (a.exists() and b.exists() and a.samefile(b))
    except OSError:
        return False


def _check_parent(p: Path, option: str) -> None:
    """The first existing ancestor of ``p`` must be a writable folder."""
    parent = p.parent
    while not parent.exists():
        if parent.is_symlink() or parent == parent.parent:
            break
        parent = parent.parent
    if parent.exists() and not parent.is_dir():
        raise InputError(f"{p}: {option}: {parent} is a file, not a folder")
    if parent.is_dir() and not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(f"{p}: {option}: folder {parent} is not writable")


def check_output_file(path: str | os.PathLike[str], *, option: str,
                      inputs: tuple[str | os.PathLike[str] | None, ...] = ()) -> Path:
    """Check, before any work, that ``path`` can be written as an output file.

    Raises `InputError` (naming the path and ``option``) when ``path`` is an existing folder,
    its folder is a file or not writable, or it is one of the ``inputs`` (writing it would
    destroy an input). Returns ``path`` as a `Path`.
    """
    p = Path(path)
    for src in inputs:
        if src is not None and _same_file(p, Path(src)):
            raise InputError(f"{p}: {option}: the output would overwrite the input {src}")
    if p.is_dir():
        raise InputError(f"{p}: {option}: is a folder, expected a file path")
    _check_parent(p, option)
    return p


def check_output_dir(path: str | os.PathLike[str], *, option: str,
                     inputs: tuple[str | os.PathLike[str] | None, ...] = ()) -> Path:
    """Like `check_output_file` for an output folder: it must be a folder or not exist yet."""
    p = Path(path)
    for src in inputs:
        if src is not None and _same_file(p, Path(src)):
            raise InputError(f"{p}: {option}: the output would overwrite the input {src}")
    if p.exists() and not p.is_dir():
        raise InputError(f"{p}: {option}: is a file, expected a folder")
    if p.is_dir() and not os.access(p, os.W_OK | os.X_OK):
        raise InputError(f"{p}: {option}: folder is not writable")
    _check_parent(p, option)
    return p
