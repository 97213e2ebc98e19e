"""``--scheduler`` / ``--workers``: where ``fleet`` and ``evaluate --monte-carlo`` run their
tasks (`frictionnet._dask.Engine`); shared by both commands. Dask is not imported here.
"""

from __future__ import annotations

import argparse

from . import _common as c

__all__ = ["add_engine_options", "scheduler_value"]


def scheduler_value(text: str) -> str:
    """The ``type=`` of ``--scheduler``: ``synchronous`` or ``[tcp://]HOST:PORT``."""
    from .._dask import check_scheduler
    from ..errors import InputError

    try:
        return str(check_scheduler(text, option=""))
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc).lstrip(" ")) from None


def add_engine_options(p: argparse.ArgumentParser) -> None:
    """Add ``--scheduler`` and ``--workers`` to a sub-command's parser."""
    g = p.add_argument_group("engine (Dask distributed)")
    g.add_argument("--scheduler", type=scheduler_value, default=None,
                   metavar="ADDRESS|synchronous",
                   help="run the tasks on an existing Dask cluster (the address `dask "
                        "scheduler` prints, e.g. tcp://127.0.0.1:8786; its workers need this "
                        "frictionnet version and the same file system), or 'synchronous' "
                        "(one after another in this process); default: an embedded "
                        "LocalCluster on 127.0.0.1, one process per core, one thread each")
    g.add_argument("--workers", type=c.positive_int, default=None, metavar="N",
                   help="worker processes of the embedded cluster (default: the cores "
                        "this process may use)")
