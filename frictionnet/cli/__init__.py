"""Command-line interface: ``frictionnet <command>``; one private module per command.

Exit status: 0 done; 2 bad input or usage, including what the operating system refuses
(an unwritable or too long path, a pipe where a file is needed) and what cannot fit the
machine (one-line message naming the file, row, column or option); 1 internal failure;
130 interrupted (Ctrl-C), 143 terminated (SIGTERM) — with nothing half-written either way.

Global options, accepted before or after the command: ``-q/--quiet``, ``-v/--verbose``,
``--progress/--no-progress`` (default: progress bars only when stderr is a terminal),
``-V/--version``. Results go to stdout; messages and progress to stderr.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import logging
import signal
import sys
import threading
from collections.abc import Iterator, Sequence
from typing import Any, NoReturn

from .._version import __version__
from ..errors import InputError

__all__ = ["main", "build_parser"]

# command name -> private module in this package that defines add_parser(sub) and run(args)
_COMMANDS = {
    "simulate": "_simulate",
    "prepare": "_prepare",
    "fit-baseline": "_fit_baseline",
    "compare": "_compare",
    "train": "_train",
    "export": "_export",
    "evaluate": "_evaluate",
    "stability": "_stability",
    "demo": "_demo",
    "bench": "_bench",
    "rig": "_rig",
    "identify": "_identify",
    "datasets": "_datasets",
    "fleet": "_fleet",
}


class _Parser(argparse.ArgumentParser):
    """Usage errors (bad option value, missing option): one line, exit 2 (docs/SPEC.md §8)."""

    def error(self, message: str) -> NoReturn:  # noqa: D102
        if message.startswith("argument "):    # "argument --kp: …" -> "--kp: …"
            message = message.removeprefix("argument ")
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _add_global_options(p: argparse.ArgumentParser, *, top: bool) -> None:
    """-q/-v/--progress on the main parser (defaults) and on every sub-command (no defaults,
    so an option given before the command is not reset by the sub-parser).
    """
    kw = {} if top else {"default": argparse.SUPPRESS}
    g = p.add_argument_group("global options")
    g.add_argument("-q", "--quiet", action="store_true",
                   help="only errors and results (no messages, no progress)",
                   **({"default": False} if top else kw))
    g.add_argument("-v", "--verbose", action="count",
                   help="more messages (-vv: debug, with library details)",
                   **({"default": 0} if top else kw))
    g.add_argument("--progress", action=argparse.BooleanOptionalAction,
                   help="progress bars and time estimates on stderr (default: only when "
                        "stderr is a terminal)", **({"default": None} if top else kw))


def _with_global_options(p: argparse.ArgumentParser, seen: set[int]) -> None:
    """The global options on ``p`` and on every sub-command below it (``rig show``,
    ``datasets list``), so that they are accepted anywhere on the line.
    """
    if id(p) in seen:
        return
    seen.add(id(p))
    _add_global_options(p, top=False)
    p.set_defaults(_prog=p.prog)      # the innermost sub-command's name, for the messages
    for action in p._actions:
        if isinstance(action, argparse._SubParsersAction):
            for child in action.choices.values():
                _with_global_options(child, seen)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every available sub-command.

    Building it imports the command modules only (no NumPy, torch or numba): each command
    imports what it needs when it runs.
    """
    parser = _Parser(
        prog="frictionnet",
        description="Learn hydraulic-actuator friction from logs and compensate it in closed loop.",
    )
    parser.add_argument("-V", "--version", action="version", version=f"frictionnet {__version__}")
    _add_global_options(parser, top=True)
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
        _with_global_options(p, set())
        p.set_defaults(_run=mod.run)
    return parser


class _MessageFormatter(logging.Formatter):
    """``message`` for INFO, ``warning: message`` above, ``stage: message`` at DEBUG (the
    logger's name without ``frictionnet.`` and private modules: ``network``, ``pipeline``).
    """

    def format(self, record: logging.LogRecord) -> str:  # noqa: D102
        text = super().format(record)
        if record.levelno >= logging.WARNING:
            return f"{record.levelname.lower()}: {text}"
        if record.levelno < logging.INFO:
            parts = record.name.removeprefix("frictionnet.").split(".")
            return f"{'.'.join(p for p in parts if not p.startswith('_')) or 'frictionnet'}: " \
                   f"{text}"
        return text


@contextlib.contextmanager
def _logging(quiet: bool, verbose: int) -> Iterator[None]:
    """Library messages (``frictionnet`` logger) on stderr for the time of one command.

    Default: INFO (progress of long steps, warnings). ``-v``: DEBUG, each stage's summary
    (data, settings, fitted values, timings). ``-vv``: also the ``frictionnet.trace``
    loggers (per-iteration details) and Lightning's own messages. ``-q``: errors only. A
    data-parallel worker process (LOCAL_RANK > 0) prints errors only: rank 0 speaks.
    """
    import os

    worker = os.environ.get("LOCAL_RANK", "0") not in ("", "0")
    level = logging.ERROR if quiet or worker else logging.DEBUG if verbose else logging.INFO
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(_MessageFormatter("%(message)s"))
    ours = logging.getLogger("frictionnet")
    trace = logging.getLogger("frictionnet.trace")
    others = [logging.getLogger(n) for n in ("lightning.pytorch", "lightning.fabric")]
    saved = (ours.level, ours.propagate, trace.level, [lg.level for lg in others])
    ours.addHandler(handler)
    ours.setLevel(level)
    ours.propagate = False
    trace.setLevel(logging.DEBUG if verbose >= 2 and level == logging.DEBUG else logging.INFO)
    for lg in others:        # Lightning's start-up chatter only with -vv
        lg.setLevel(logging.INFO if verbose >= 2 else logging.WARNING)
    try:
        yield
    finally:
        ours.removeHandler(handler)
        ours.setLevel(saved[0])
        ours.propagate = saved[1]
        trace.setLevel(saved[2])
        for lg, lv in zip(others, saved[3], strict=True):
            lg.setLevel(lv)


_signals: list[int] = []   # SIGINT / SIGTERM seen during this command (a library may turn
                           # the KeyboardInterrupt into its own error: the flag stays)


def _on_signal(signum: int, frame: object) -> None:
    """SIGINT and SIGTERM: KeyboardInterrupt (clean-up, no partial output), remembered."""
    _signals.append(signum)
    raise KeyboardInterrupt


def _unraisable(hook: Any) -> Any:
    """A ``sys.unraisablehook`` that drops the KeyboardInterrupt of `_on_signal` raised
    inside a finalizer (Python can only print it there; the signal is remembered and the
    command stops at its end) and passes anything else to ``hook``.
    """
    def unraisable(info: Any) -> None:
        if isinstance(info.exc_value, KeyboardInterrupt) and _signals:
            return
        hook(info)
    return unraisable


@contextlib.contextmanager
def _signal_handlers() -> Iterator[None]:
    """`_on_signal` for SIGINT and SIGTERM (not where the signal was ignored at start)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        if signal.getsignal(sig) is not signal.SIG_IGN:
            old[sig] = signal.signal(sig, _on_signal)
    hook = sys.unraisablehook
    sys.unraisablehook = _unraisable(hook)
    try:
        yield
    finally:
        sys.unraisablehook = hook
        for sig, handler in old.items():
            with contextlib.suppress(KeyboardInterrupt):   # a signal pending right now
                signal.signal(sig, handler)


_background: list[BaseException] = []   # write failures of library threads (TensorBoard's)


@contextlib.contextmanager
def _thread_errors() -> Iterator[None]:
    """A background thread that fails to write (a full disk or a file-size limit) is
    recorded, not printed as a traceback: the command then fails with one line.
    """
    from .._io import writing_error

    hook = threading.excepthook

    def excepthook(args: Any) -> None:
        if args.exc_value is not None and writing_error(args.exc_value, [], unnamed=False):
            _background.append(args.exc_value)
            return
        hook(args)

    _background.clear()
    threading.excepthook = excepthook
    try:
        yield
    finally:
        threading.excepthook = hook


def _forget_unhandled_interrupt() -> None:
    """CPython ends a process with SIGINT (exit -2, no status of ours) when a
    KeyboardInterrupt went through C code that ran Python (an extension's ``PyRun_*``),
    even one handled afterwards: clear that flag, the exit status is `main`'s.
    """
    with contextlib.suppress(Exception):
        import ctypes

        ctypes.c_int.in_dll(ctypes.pythonapi, "_Py_UnhandledKeyboardInterrupt").value = 0


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _interrupt_status() -> int:
    """Exit status of a run stopped by a signal: 143 after SIGTERM, else 130."""
    return 128 + signal.SIGTERM if _signals and _signals[-1] == signal.SIGTERM else 130


def _stopped(prog: str, outputs: object) -> int:
    """The one line and exit status of a run stopped by a signal: 143 for SIGTERM, else 130."""
    _forget_unhandled_interrupt()
    done = getattr(outputs, "committed", False)
    what = "its outputs were already complete and in place" if done else "no output written"
    status = _interrupt_status()
    how = "interrupted" if status == 130 else "terminated (SIGTERM)"
    print(f"{prog}: {how}; {what}", file=sys.stderr)
    return status


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``frictionnet`` console script; returns the exit status.

    Every command runs inside one `frictionnet._io.staged_outputs` block: its outputs
    appear together at the end, or none does (docs/SPEC.md §8).
    """
    _signals.clear()
    prog = "frictionnet"
    outputs = None
    try:
        with _signal_handlers():
            argv = list(sys.argv[1:] if argv is None else argv)
            if argv[:1] in (["-V"], ["--version"]) and len(argv) == 1:
                print(f"frictionnet {__version__}")
                return 0
            parser = build_parser()
            try:
                args = parser.parse_args(argv)
            except SystemExit as exc:  # a usage error is returned (2); --help exits 0
                if exc.code in (0, None):
                    raise
                return exc.code if isinstance(exc.code, int) else 2
            prog = getattr(args, "_prog", f"frictionnet {args.command}")
            from .._io import staged_outputs

            with _logging(args.quiet, args.verbose), _thread_errors(), \
                    staged_outputs() as outputs:
                result = args._run(args)
                # a signal whose KeyboardInterrupt a finalizer swallowed (a command that
                # handled the interrupt itself returns 130 / 143, keeping what it kept)
                if _signals and result not in (130, 143):
                    raise KeyboardInterrupt
                if _background:     # an output a library thread could not write
                    from .._io import writing_error

                    raise writing_error(_background[0], outputs.destinations(),
                                        unnamed=False) or _background[0]
            return int(result or 0)
    except InputError as exc:
        print(f"{prog}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `frictionnet ... | head`: the reader has gone, say nothing
        import os

        with contextlib.suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 128 + signal.SIGPIPE
    except OSError as exc:  # what the OS refuses is the user's to fix (SPEC §8)
        from .._io import os_error_message

        print(f"{prog}: error: {_one_line(os_error_message(exc))}", file=sys.stderr)
        return 2
    except RecursionError:
        print(f"{prog}: error: an input is nested too deeply to be read", file=sys.stderr)
        return 2
    except MemoryError:
        print(f"{prog}: error: out of memory; use smaller inputs or options", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return _stopped(prog, outputs)
    except BaseException as exc:
        # a library that caught the interrupt and raised its own error or exit instead
        if _signals and not (isinstance(exc, SystemExit) and exc.code in (0, None)):
            return _stopped(prog, outputs)
        raise


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
