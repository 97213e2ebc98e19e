"""Command-line interface: ``frictionnet <command>``; one private module per command.

Exit status: 0 done; 2 bad input or usage (one-line message naming the file, row or column);
1 internal failure.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from typing import NoReturn

from .._version import __version__
from ..errors import InputError

__all__ = ["main", "build_parser"]

# command name -> private module in this package that defines add_parser(sub) and run(args)
_COMMANDS = {
    "simulate": "_simulate",
    "prepare": "_prepare",
    "fit-baseline": "_fit_baseline",
    "train": "_train",
    "export": "_export",
    "evaluate": "_evaluate",
    "stability": "_stability",
    "demo": "_demo",
    "bench": "_bench",
    "rig": "_rig",
    "identify": "_identify",
    "datasets": "_datasets",
}


class _Parser(argparse.ArgumentParser):
    """Usage errors (bad option value, missing option) as one line, exit status 2 (SPEC §8)."""

    def error(self, message: str) -> NoReturn:  # noqa: D102
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every available sub-command."""
    parser = _Parser(
        prog="frictionnet",
        description="Learn hydraulic-actuator friction from logs and compensate it in closed loop.",
    )
    parser.add_argument("--version", action="version", version=f"frictionnet {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True,
                                parser_class=_Parser)
    for module in _COMMANDS.values():
        try:
            mod = importlib.import_module(f".{module}", __name__)
        except ModuleNotFoundError as exc:  # a command not built yet
            if exc.name and exc.name.endswith(module):
                continue
            raise
        p = mod.add_parser(sub)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``frictionnet`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        result = args._run(args)
    except InputError as exc:
        print(f"frictionnet {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"frictionnet {args.command}: interrupted", file=sys.stderr)
        return 130
    return int(result or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
