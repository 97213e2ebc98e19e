"""Check that ``frictionnet prepare`` writes byte-identical patterns and PATTERNS.json with two
checkouts (this one and ``--old``), on logs made here and on any given ones.

Each case runs ``python -m frictionnet prepare`` once per checkout, in its own folder holding
links to the same inputs (so the recorded paths agree), and compares the patterns file and
its JSON byte for byte; the figures are only listed (they may differ cosmetically)::

    python scripts/compare_prepare_outputs.py --old /path/to/other/checkout [--big]
"""

from __future__ import annotations

import argparse
import filecmp
import os
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]

#: (name, inputs made with the CLI, prepare's arguments)
_MAKE = (
    ("log40.csv", ["simulate", "--trajectory", "excitation", "--duration", "40", "--seed",
                   "1", "--out", "log40.csv", "--no-plot"]),
    ("log120.csv", ["simulate", "--trajectory", "excitation", "--duration", "120", "--seed",
                    "2", "--out", "log120.csv", "--no-plot"]),
    ("sim8.csv", ["simulate", "--seed", "3", "--out", "sim8.csv", "--no-plot"]),
)

_CASES: tuple[tuple[str, list[str]], ...] = (
    ("bench-40s", ["log40.csv", "--out", "p.csv"]),
    ("40s-parquet-in-out", ["log40.parquet", "--out", "p.parquet"]),
    ("40s-parquet-in-csv-out", ["log40.parquet", "--out", "p.csv", "--no-plot"]),
    ("40s-estimate-mass", ["log40.csv", "--out", "p.csv", "--estimate-mass", "--no-plot"]),
    ("40s-savgol", ["log40.csv", "--out", "p.csv", "--method", "savgol", "--no-plot"]),
    ("40s-decimate", ["log40.csv", "--out", "p.csv", "--decimate", "4", "--no-plot"]),
    ("120s", ["log120.csv", "--out", "p.csv"]),
    ("paper-8s", ["sim8.csv", "--out", "p.csv"]),
    ("emps", ["EMPS", "--out", "p.csv", "--mass", "95.1089", "--column", "t=t_s",
              "--column", "y=qm_m", "--column", "force=force_N"]),
)


def _run(argv: list[str], cwd: Path, pythonpath: str) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, PYTHONPATH=pythonpath)
    return subprocess.run([sys.executable, "-m", "frictionnet", *argv], cwd=cwd, env=env,
                          capture_output=True, text=True, check=False)


def _make_inputs(d: Path, big: bool) -> None:
    import pandas as pd

    for _, argv in _MAKE:
        r = _run(argv, d, str(HERE))
        if r.returncode:
            raise SystemExit(f"{' '.join(argv)}: {r.stderr.strip()}")
    pd.read_csv(d / "log40.csv").to_parquet(d / "log40.parquet", index=False)
    r = _run(["datasets", "path", "emps"], d, str(HERE))
    os.symlink(r.stdout.strip(), d / "EMPS.csv")
    if big:   # the bench's Parquet workload: 1 M rows of every simulated-rig column
        sys.path.insert(0, str(HERE))
        from frictionnet.bench._prepare import _synthetic_log

        _synthetic_log(d / "big.csv", 1_000_000)
        pd.read_csv(d / "big.csv").to_parquet(d / "big.parquet", index=False)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old", required=True, help="the other checkout (its PYTHONPATH)")
    ap.add_argument("--big", action="store_true",
                    help="also the bench's 1 M-row Parquet log (CSV and Parquet out)")
    args = ap.parse_args()
    cases = list(_CASES)
    if args.big:
        cases += [("big-parquet", ["big.parquet", "--out", "p.parquet", "--mass", "20.66",
                                   "--area", "7.6576e-4", "--no-plot"]),
                  ("big-csv", ["big.csv", "--out", "p.csv", "--mass", "20.66",
                               "--area", "7.6576e-4", "--no-plot"])]
    failed = 0
    with tempfile.TemporaryDirectory(prefix="frictionnet-compare-") as tmp:
        root = Path(tmp)
        inputs = root / "inputs"
        inputs.mkdir()
        _make_inputs(inputs, args.big)
        for name, argv in cases:
            argv = [a.replace("EMPS", "EMPS.csv") if a == "EMPS" else a for a in argv]
            outs = {}
            for who, path in (("old", args.old), ("new", str(HERE))):
                d = root / name / who
                d.mkdir(parents=True)
                for f in inputs.iterdir():
                    os.symlink(f, d / f.name)
                r = _run(["prepare", *argv], d, path)
                if r.returncode:
                    print(f"{name}: {who} exited {r.returncode}: {r.stderr.strip()}")
                    failed += 1
                outs[who] = d
            out = Path(argv[argv.index("--out") + 1])
            same = []
            for f in (out, out.with_suffix(".json")):
                a, b = outs["old"] / f, outs["new"] / f
                same.append(a.exists() and b.exists() and filecmp.cmp(a, b, shallow=False))
            ok = all(same)
            failed += not ok
            print(f"{name:24s} {'identical' if ok else 'DIFFERENT'} "
                  f"({out.name}: {same[0]}, {out.with_suffix('.json').name}: {same[1]})")
    print("all identical" if not failed else f"{failed} case(s) differ or failed")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
