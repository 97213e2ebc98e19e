"""Content hashes: which logs must be recomputed, and the seeds derived from a log.

A log's *key* is the SHA-256 of everything its results depend on: the log file's bytes (and
its ``LOG.json`` sidecar's), the starting rig file's, the reference trajectory file's, the
column/unit mapping, the per-log settings and the software version. Its results are reused
when the key of the log's folder (``result.json``) equals the new one. Its *seed* (the
closed-loop replay noise, the networks' first restart, the evaluation noise) comes from the
log's bytes alone, so every engine — and every rerun — draws the same numbers.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .._io import sidecar_json
from .._version import __version__

__all__ = ["file_digest", "cache_key", "content_seed", "MAX_SEED"]

_CHUNK = 1 << 20
#: Seeds are in [0, MAX_SEED): a network's restarts add their index to it.
MAX_SEED = 2**31 - 1024


def file_digest(path: str | os.PathLike[str] | None) -> str | None:
    """SHA-256 (hex) of a file's bytes; None for None or a file that does not exist."""
    if path is None:
        return None
    p = Path(path)
    if not p.is_file():
        return None
    h = hashlib.sha256()
    with open(p, "rb") as fh:
        while chunk := fh.read(_CHUNK):
            h.update(chunk)
    return h.hexdigest()


def content_seed(log_digest: str) -> int:
    """A seed in [0, `MAX_SEED`) from a log's digest."""
    return int(log_digest[:16], 16) % MAX_SEED


def cache_key(job: Mapping[str, Any], settings: Mapping[str, Any]) -> tuple[str, str]:
    """The key of a log's results and its content digest.

    Parameters
    ----------
    job : mapping
        `LogEntry.to_job` (log, rig, columns, units).
    settings : mapping
        The per-log settings (`FleetSettings.task_dict`), trajectory file included.

    Returns
    -------
    (str, str)
        The key (SHA-256 hex) and the log's digest.
    """
    log_digest = file_digest(job["log"])
    if log_digest is None:
        raise FileNotFoundError(job["log"])
    traj = settings.get("trajectory")
    doc = {
        "software_version": __version__,
        "log": log_digest,
        "log_sidecar": file_digest(sidecar_json(job["log"])),
        "rig": file_digest(job.get("rig")),
        "columns": dict(sorted(dict(job.get("columns") or {}).items())),
        "units": dict(sorted(dict(job.get("units") or {}).items())),
        "settings": dict(settings),
        "trajectory_file": file_digest(traj) if traj not in (None, "paper") else None,
    }
    text = json.dumps(doc, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest(), log_digest
