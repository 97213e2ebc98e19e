"""Bounded readers for estimator files: an ``.npz`` is never trusted, a JSON file is capped.

Reading a file from outside costs memory and time bounded by what a real estimator needs,
whatever the file claims; errors are `InputError` with one line naming the file and the key.
NumPy and the standard library only.
"""

from __future__ import annotations

import json
import math
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from .._io import check_input_file
from ..errors import InputError

__all__ = ["NpzReader", "read_json_capped", "MAX_MEMBERS", "MAX_MEMBER_BYTES",
           "MAX_JSON_BYTES", "MAX_STRING_CHARS"]

#: Most entries an estimator ``.npz`` may hold.
MAX_MEMBERS = 64
#: Largest uncompressed ``.npy`` member accepted [bytes] (a 4 × 256-wide network is 2.1 MB).
MAX_MEMBER_BYTES = 8 * 2**20
#: Largest ``.json`` estimator file read [bytes].
MAX_JSON_BYTES = 8 * 2**20
#: Longest string member (``metadata``, ``spec``) in characters.
MAX_STRING_CHARS = 2**20


def read_json_capped(p: Path, *, what: str = "weights file") -> Any:
    """Parse a JSON file of at most `MAX_JSON_BYTES` (InputError naming ``p`` otherwise)."""
    p = check_input_file(p, what=what)
    try:
        with open(p, "rb") as fh:
            data = fh.read(MAX_JSON_BYTES + 1)
    except OSError as exc:
        raise InputError(f"{p}: cannot read ({exc.strerror or exc})") from None
    if len(data) > MAX_JSON_BYTES:
        raise InputError(f"{p}: JSON {what} larger than {MAX_JSON_BYTES // 2**20} MiB "
                         "(store large networks as .npz)")
    try:
        return json.loads(data.decode("utf-8-sig"))
    except UnicodeDecodeError as exc:
        raise InputError(f"{p}: not a valid JSON {what} (not UTF-8: {exc.reason})") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"{p}: not a valid JSON {what} ({exc.msg} at line {exc.lineno} "
                         f"column {exc.colno})") from None
    except RecursionError:
        raise InputError(f"{p}: not a valid JSON {what} (nested too deeply)") from None
    except ValueError as exc:  # e.g. an integer literal with thousands of digits
        raise InputError(f"{p}: not a valid JSON {what} ({exc})") from None


class NpzReader:
    """Read named arrays from an untrusted ``.npz`` with every size checked first.

    Use as a context manager: ``with NpzReader(path) as npz: npz.read("x", shape=(2,))``.
    Only the members the caller asks for are opened (other entries, however large their
    compressed content, are never decompressed); the archive may hold at most `MAX_MEMBERS`
    entries, each of at most `MAX_MEMBER_BYTES` uncompressed (zip directory); a member's
    ``.npy`` header (shape, dtype) is checked against the expected shape and dtype kinds
    *before* any of its data is read, and then exactly ``prod(shape) × itemsize`` bytes are
    read (object dtypes are refused from the header, so ``allow_pickle`` never arises).
    """

    def __init__(self, path: Path) -> None:
        path = check_input_file(path, what="weights file")
        self.path = path
        try:
            self._zip = zipfile.ZipFile(path)
        except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, EOFError,
                ValueError) as exc:
            raise InputError(f"{path}: not a valid .npz weights file ({exc})") from None
        infos = self._zip.infolist()
        if len(infos) > MAX_MEMBERS:
            self._zip.close()
            raise InputError(f"{path}: not a weights file ({len(infos)} archive entries, "
                             f"at most {MAX_MEMBERS} expected)")
        self._members = {i.filename[:-4]: i for i in infos if i.filename.endswith(".npy")}

    def __enter__(self) -> NpzReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self._zip.close()

    def __contains__(self, key: str) -> bool:
        return key in self._members

    def _fail(self, key: str, message: str) -> InputError:
        return InputError(f"{self.path}: key '{key}': {message}")

    def read(self, key: str, *, kinds: str, shape: tuple[int, ...] | None = None,
             max_itemsize: int = 8) -> np.ndarray:
        """The array ``key``, after checking its header: dtype kind in ``kinds``, item size
        ≤ ``max_itemsize`` bytes, and (if given) exactly ``shape``.

        Raises
        ------
        InputError
            Missing key, oversized member, bad header, wrong dtype or shape, truncated data.
        """
        info = self._members.get(key)
        if info is None:
            raise InputError(f"{self.path}: missing key '{key}'")
        if info.file_size > MAX_MEMBER_BYTES:
            raise self._fail(key, f"{info.file_size} bytes uncompressed, more than a weights "
                                  f"file holds ({MAX_MEMBER_BYTES // 2**20} MiB)")
        fmt = np.lib.format
        try:
            with self._zip.open(info) as fh:
                version = fmt.read_magic(fh)
                if version == (1, 0):
                    hshape, fortran, dtype = fmt.read_array_header_1_0(fh)
                elif version == (2, 0):
                    hshape, fortran, dtype = fmt.read_array_header_2_0(fh)
                else:
                    raise self._fail(key, f"unsupported .npy format version {version}")
                if dtype.hasobject or dtype.kind == "O":
                    raise self._fail(key, "object array refused (loading it would need "
                                          "pickle)")
                if dtype.kind not in kinds or dtype.fields is not None \
                        or dtype.subdtype is not None:
                    want = "a JSON string" if kinds == "U" else "a numeric array"
                    raise self._fail(key, f"expected {want}, got dtype {dtype}")
                if dtype.itemsize > max_itemsize:
                    raise self._fail(key, f"dtype {dtype} too wide (at most {max_itemsize} "
                                          "bytes per item)")
                if shape is not None and tuple(hshape) != tuple(shape):
                    raise self._fail(key, f"expected shape {tuple(shape)}, got "
                                          f"{tuple(hshape)}")
                count = math.prod(hshape)
                nbytes = count * dtype.itemsize
                if nbytes > MAX_MEMBER_BYTES:
                    raise self._fail(key, f"shape {tuple(hshape)} too large for a weights "
                                          "file")
                data = fh.read(nbytes)
        except InputError:
            raise
        except (zipfile.BadZipFile, OSError, EOFError, ValueError, KeyError,
                NotImplementedError, RuntimeError) as exc:  # bad header, CRC, compression
            raise InputError(f"{self.path}: not a valid .npz weights file (key '{key}': "
                             f"{exc})") from None
        if len(data) != nbytes:
            raise InputError(f"{self.path}: not a valid .npz weights file (key '{key}': "
                             f"truncated, {len(data)} of {nbytes} bytes)")
        arr = np.frombuffer(data, dtype=dtype, count=count)
        return arr.reshape(hshape, order="F" if fortran else "C")

    def read_string(self, key: str) -> str:
        """A 0-d unicode member (e.g. JSON text) of at most `MAX_STRING_CHARS` characters."""
        arr = self.read(key, kinds="U", max_itemsize=4 * MAX_STRING_CHARS)
        if arr.shape != ():
            raise self._fail(key, f"expected a 0-d JSON string, got dtype {arr.dtype} "
                                  f"shape {arr.shape}")
        return str(arr[()])

    def read_json(self, key: str) -> Any:
        """`read_string` parsed as JSON."""
        text = self.read_string(key)
        try:
            return json.loads(text)
        except json.JSONDecodeError as exc:
            raise self._fail(key, f"invalid JSON ({exc.msg})") from None
        except (RecursionError, ValueError):
            raise self._fail(key, "invalid JSON (nested too deeply or too large a "
                                  "number)") from None
