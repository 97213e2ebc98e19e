"""Shared by every command: option types checked by argparse (so a bad value is refused
before any work, naming the option), machine limits (cores, memory, run time), progress.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Callable

from .._io import human_seconds
from ..errors import InputError

__all__ = ["positive_int", "nonnegative_int", "integer", "seed", "positive_float",
           "nonnegative_float", "finite_float", "open_unit_interval", "momentum",
           "add_plot_options", "cpu_count",
           "available_memory_bytes", "check_devices", "check_simulation_size",
           "progress_enabled", "human_bytes", "wrote", "name_value_pairs"]

#: Largest seed (NumPy and Lightning's ``seed_everything`` take 32-bit seeds).
MAX_SEED = 2**32 - 1


def _number(text: str, kind: type) -> float | int:
    try:
        value = kind(text)
    except (TypeError, ValueError):
        noun = "an integer" if kind is int else "a number"
        raise argparse.ArgumentTypeError(f"expected {noun}, got {text!r}") from None
    return value


def _int_type(low: int, high: int | None = None, what: str = "") -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            try:        # "1e8" is a common way of writing an integer
                f = float(text)
            except ValueError:
                raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
            if not (math.isfinite(f) and f == int(f)):
                raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
            value = int(f)
        if value < low or (high is not None and value > high):
            rng = f"≥ {low}" if high is None else f"in [{low}, {high}]"
            raise argparse.ArgumentTypeError(f"must be an integer {rng}{what}, got {text}")
        return value
    parse.__name__ = "integer"
    return parse


def _float_type(ok: Callable[[float], bool], rule: str) -> Callable[[str], float]:
    def parse(text: str) -> float:
        value = float(_number(text, float))
        if not (math.isfinite(value) and ok(value)):
            raise argparse.ArgumentTypeError(f"must be {rule}, got {text}")
        return value
    parse.__name__ = "number"
    return parse


def integer(low: int, high: int | None = None) -> Callable[[str], int]:
    """The argparse ``type=`` of an integer in [low, high] (``1e3`` accepted as 1000)."""
    return _int_type(low, high)


#: argparse ``type=`` for counts (iterations, restarts, devices, decimation, sub-steps).
positive_int = _int_type(1)
#: argparse ``type=`` for integers that may be 0 (polynomial order, dropped samples).
nonnegative_int = _int_type(0)
#: argparse ``type=`` for seeds.
seed = _int_type(0, MAX_SEED)
#: argparse ``type=`` for physical sizes, gains, periods: finite and > 0.
positive_float = _float_type(lambda v: v > 0, "a finite number > 0")
#: argparse ``type=`` for tolerances and bounds: finite and ≥ 0.
nonnegative_float = _float_type(lambda v: v >= 0, "a finite number ≥ 0")
#: argparse ``type=`` for any finite number.
finite_float = _float_type(lambda v: True, "a finite number")
#: argparse ``type=`` for fractions strictly between 0 and 1.
open_unit_interval = _float_type(lambda v: 0 < v < 1, "a number in (0, 1)")
#: argparse ``type=`` for a momentum factor in [0, 1).
momentum = _float_type(lambda v: 0 <= v < 1, "a number in [0, 1)")


def add_plot_options(p: argparse.ArgumentParser, *, default: str) -> None:
    """``--plot PNG`` and ``--no-plot``, which exclude each other (both given: exit 2)."""
    g = p.add_mutually_exclusive_group()
    g.add_argument("--plot", metavar="PNG", default=None,
                   help=f"figure path (default: {default})")
    g.add_argument("--no-plot", action="store_true", help="do not write the figure")


# ----------------------------------------------------------------------------- machine
def name_value_pairs(values: list[str] | None, option: str) -> dict[str, str]:
    """``NAME=VALUE`` items of a repeatable option (``--column``, ``--unit``) as a dict."""
    out: dict[str, str] = {}
    for item in values or []:
        name, sep, value = item.partition("=")
        if not sep or not name.strip() or not value.strip():
            raise InputError(f"{option} {item!r}: expected NAME=VALUE")
        out[name.strip()] = value.strip()
    return out


def cpu_count() -> int:
    """CPU cores this process may use (its affinity mask, else ``os.cpu_count()``)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def available_memory_bytes() -> int | None:
    """Memory available for a new job [bytes]: ``MemAvailable`` of /proc/meminfo, else free
    physical pages from ``os.sysconf``; None if neither is known.
    """
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def human_bytes(n: float) -> str:
    """``"512 MiB"``, ``"3.2 GiB"``, ``"7.3e+03 TiB"``."""
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024:
            return f"{n:.3g} {unit}"
        n /= 1024
    return f"{n:.3g} TiB"


#: Memory one training process needs at least (torch + Lightning + data) [bytes], measured
#: as 300-450 MB resident on the 2-core test machine; 300 MB is the optimistic bound.
TRAIN_PROCESS_BYTES = 300 * 2**20


def check_devices(devices: int, *, option: str = "--devices") -> None:
    """Refuse more training processes than cores, or than the available memory can hold."""
    cores = cpu_count()
    if devices > cores:
        raise InputError(f"{option} {devices}: this machine has {cores} CPU core"
                         f"{'s' if cores != 1 else ''} for this process; use at most {cores}")
    mem = available_memory_bytes()
    if mem is not None and devices * TRAIN_PROCESS_BYTES > mem:
        raise InputError(f"{option} {devices}: {devices} training processes need about "
                         f"{human_bytes(devices * TRAIN_PROCESS_BYTES)}, only "
                         f"{human_bytes(mem)} of memory is available")


#: Memory per logged sample of a simulation [bytes]: 15 float64 columns in the kernel's
#: arrays, the DataFrame and the CSV text, with head-room (a 40 000-sample run grows the
#: process by about 30 MB, i.e. 750 B per sample).
SIM_BYTES_PER_SAMPLE = 1000
#: Time of one RK4 sub-step of the compiled closed loop [s]: 190-350 ns measured on the
#: 2-core test machine (noisy, shared); 100 ns is the optimistic bound used to refuse.
SIM_SECONDS_PER_SUBSTEP = 100e-9
#: Finest RK4 sub-step accepted [s]: the default is 0.1 ms; 1000 times finer changes nothing
#: in the simulated rig (its fastest pole, the valve, is ~1 ms) and only costs time.
MIN_SUBSTEP_S = 1e-7
#: Longest simulation accepted [s of wall time]; longer runs are refused as unfinishable.
MAX_SIM_SECONDS = 24 * 3600.0
#: Simulations expected to take longer than this [s] announce their estimate.
ANNOUNCE_SECONDS = 10.0


def check_simulation_size(duration_s: float, ts_s: float, substeps: int | None, *,
                          runs: int = 1, options: tuple[str, str, str] = (
                              "--duration", "--ts", "--substeps")) -> tuple[int, float]:
    """Refuse a simulation the machine cannot hold or finish; return (samples, seconds).

    Parameters
    ----------
    duration_s, ts_s : float
        Simulated time and sample period [s].
    substeps : int or None
        RK4 sub-steps per period (None: the rig's default, sub-step ≤ 0.1 ms).
    runs : int
        Simulations of this size done one after another (time adds up, memory does not).
    options : tuple of str
        The options that set duration, period and sub-steps, for the message.

    Returns
    -------
    (int, float)
        Samples of one run and the estimated wall time of all runs [s] (optimistic).
    """
    o_dur, o_ts, o_sub = options
    samples = duration_s / ts_s + 1
    sub = substeps if substeps is not None else max(1, math.ceil(ts_s / 1e-4 - 1e-9))
    need = samples * SIM_BYTES_PER_SAMPLE
    mem = available_memory_bytes()
    if mem is not None and need > mem:
        raise InputError(f"{o_dur} {duration_s:g} / {o_ts} {ts_s:g}: {samples:.3g} samples need "
                         f"about {human_bytes(need)} of memory, only {human_bytes(mem)} is "
                         f"available; use a shorter {o_dur} or a larger {o_ts}")
    if substeps is not None and ts_s / sub < MIN_SUBSTEP_S:
        raise InputError(f"{o_sub} {sub}: the RK4 sub-step ts/{o_sub} = {ts_s / sub:.3g} s is "
                         f"below {MIN_SUBSTEP_S:g} s (the default is 1e-4 s); use fewer "
                         "sub-steps")
    seconds = runs * samples * sub * SIM_SECONDS_PER_SUBSTEP
    if seconds > MAX_SIM_SECONDS:
        raise InputError(f"{o_dur} {duration_s:g} / {o_ts} {ts_s:g} / {o_sub} {sub}: "
                         f"{samples:.3g} samples × {sub} sub-steps would run for at least "
                         f"{human_seconds(seconds)} (limit {human_seconds(MAX_SIM_SECONDS)})")
    return int(samples), seconds


def wrote(path: object) -> None:
    """Print ``wrote PATH`` on stdout, unless PATH is stdout itself or another special file
    (the message would land inside the output).
    """
    from pathlib import Path

    from .._io import is_special_file

    if not is_special_file(Path(str(path))):
        print(f"wrote {path}")


def progress_enabled(args: argparse.Namespace) -> bool:
    """Progress bars and estimates: ``--progress`` / ``--no-progress``, else only when
    stderr is a terminal and not ``--quiet``.
    """
    choice = getattr(args, "progress", None)
    if choice is not None:
        return bool(choice)
    return sys.stderr.isatty() and not getattr(args, "quiet", False)
