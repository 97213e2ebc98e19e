"""``frictionnet datasets``: the real records bundled with the package."""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ["add_parser", "run"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register the ``datasets`` sub-command."""
    from ..datasets import DATASETS

    p = subparsers.add_parser(
        "datasets", help="bundled real data: list them or print a file's path",
        description="Real records shipped with frictionnet (also in a wheel install). "
                    "`frictionnet datasets path emps` prints the EMPS log's path, e.g. for "
                    "`frictionnet prepare \"$(frictionnet datasets path emps)\" ...`.")
    sub = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    sub.add_parser("list", help="name and description of every dataset")
    path = sub.add_parser("path", help="print the path of a dataset's file")
    path.add_argument("name", choices=sorted(DATASETS), help="the dataset")
    return p


def run(args: argparse.Namespace) -> int:
    """Execute ``datasets``."""
    from ..datasets import DATASETS, dataset_path

    if args.action == "list":
        for name, (_, text) in DATASETS.items():
            print(f"{name}: {text}")
        return 0
    print(dataset_path(args.name))
    return 0
