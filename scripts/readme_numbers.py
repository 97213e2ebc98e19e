"""Measure the README's numbers and rewrite its marked regions from them.

Usage:
    .venv/bin/python scripts/readme_numbers.py --measure      # measure, then write
    .venv/bin/python scripts/readme_numbers.py --make-test    # time make test (after a commit)
    .venv/bin/python scripts/readme_numbers.py                           # write from the JSON
    .venv/bin/python scripts/readme_numbers.py --check                   # exit 1 on drift

``--measure`` runs, each command in a fresh process as a user would: ``frictionnet bench``
(cold and warm figures, host calibration, load), ``frictionnet demo`` (timed; its
``metrics.json``, held-out errors and report) and the README's "Bring your own rig" commands in
a fresh folder (timed one by one). ``--make-test`` times ``make test`` in a fresh clone of the
committed tree (run it once the measured JSON is committed: the clone's test checks it).
Everything goes to docs/readme_numbers.json (with the machine and the load), which is
committed. Without ``--measure`` the regions between ``<!-- numbers:NAME -->`` and
``<!-- /numbers:NAME -->`` in README.md are rewritten from that JSON; tests/test_readme.py
checks the README holds exactly what this script writes from the committed JSON.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
JSON = ROOT / "docs" / "readme_numbers.json"

REGION = re.compile(r"(<!-- numbers:(?P<name>[\w-]+) -->\n)(?P<body>.*?)"
                    r"(<!-- /numbers:(?P=name) -->)", flags=re.S)


# --------------------------------------------------------------------------- rendering
def _s(x: float) -> str:
    """Seconds, rounded as a person would read them."""
    if x < 10:
        return f"{x:.1f} s"
    if x < 120:
        return f"{x:.0f} s"
    return f"{x / 60:.1f} min"


def _g(x: float, digits: int = 3) -> str:
    if abs(x) >= 1e6:
        return f"{x / 1e6:.{digits - 1}g} M"
    return f"{x:.{digits}g}"


def _machine(m: dict[str, Any]) -> str:
    return (f"{m.get('processor', '?')}, {m.get('cpus', '?')} CPUs, Python {m.get('python', '?')}"
            f"; load average (1, 5, 15 min) {m.get('load_average_before')} before, "
            f"{m.get('load_average_after')} after")


def render_quickstart(data: dict[str, Any]) -> str:
    demo = data["demo"]
    mt = data.get("make_test")
    text = (f"`make demo` simulates a 40 s training log on the excitation trajectory (cascade "
            f"controller, LuGre friction, sensor noise), builds the training patterns, trains "
            f"the network (4 restarts, the one best on inner validation rows spread across "
            f"the training part kept; TensorBoard logs in `demo-output/run/`), exports the "
            f"weights (npz, json, C header, Table 1 layout) and evaluates CC, CCNN and the "
            f"oracle on the paper trajectory, with a robustness sweep into "
            f"`demo-output/report.md`. After the installation it took {_s(demo['wall_s'])} "
            f"(CPU {_s(demo['cpu_s'])}) on "
            f"{data['machine_name']}")
    first = data.get("bench", {}).get("cold_simulate_first_s")
    if first is not None:
        text += (f" (the first run after installing also compiles the rig's numba kernels "
                 f"once: the first `frictionnet simulate` took {_s(first)}, every later one "
                 f"{_s(data['bench']['cold_simulate_s'])})")
    if mt:
        text += (f"; `make test` took {_s(mt['wall_s'])} in a fresh clone, the installation "
                 f"included")
    return text + ".\n"


_DEMO_ROWS = (("RMS tracking error [mm]", "rms_error_m", 1e3, 3),
              ("max tracking error [mm]", "max_error_m", 1e3, 3),
              ("max steady-state error on a plateau [mm]", "max_steady_state_error_m", 1e3, 3),
              ("RMS command u [V]", "rms_command_v", 1.0, 3))


def render_demo(data: dict[str, Any]) -> str:
    m = data["demo"]["metrics"]
    kinds = ("cc", "ccnn", "oracle")
    lines = ["| metric | CC | CCNN | oracle |", "|---|---:|---:|---:|"]
    for label, key, scale, nd in _DEMO_ROWS:
        lines.append(f"| {label} | " + " | ".join(f"{m[k][key] * scale:.{nd}f}" for k in kinds)
                     + " |")
    cc = m["cc"]["rms_error_m"]
    ratios = [f"{m[k]['rms_error_m'] / cc:.3f}" for k in kinds]
    ratios[1] = f"**{ratios[1]}**"
    lines.append("| RMS error / CC RMS error | " + " | ".join(ratios) + " |")
    second = m.get("second_experiment")
    if second:
        lines.append("| second experiment λ = 30 1/s, ts = 0.5 ms: RMS [mm] | "
                     + " | ".join(f"{second[k]['rms_error_m'] * 1e3:.3f}" for k in kinds) + " |")
    d = data["demo"]
    lines.append("")
    lines.append(f"The network's friction error against the simulator's truth on the held-out "
                 f"last 20 % of the training log is {d['network_heldout_rms_true_N']:.1f} N RMS, "
                 f"the Stribeck + Coulomb + viscous least-squares baseline's "
                 f"{d['baseline_heldout_rms_true_N']:.1f} N (`make demo` on "
                 f"{data['machine_name']}, {d['date']}; "
                 f"`scripts/readme_numbers.py --measure` regenerates these numbers).")
    return "\n".join(lines) + "\n"


#: bench figure -> its description in the README's performance table
_LABELS = {
    "cold_version_s": "`frictionnet -V`",
    "cold_help_s": "`frictionnet --help`",
    "cold_datasets_s": "`frictionnet datasets path emps`",
    "cold_rig_show_s": "`frictionnet rig show RIG.toml`",
    "cold_export_s": "`frictionnet export W.npz --format c`",
    "cold_stability_s": "`frictionnet stability`",
    "cold_prepare_s": "`frictionnet prepare` of a 40 s log (40 k rows)",
    "cold_simulate_s": "`frictionnet simulate` of the 8 s paper run",
    "cold_simulate_first_s": "the same, first run after installing (kernel compiled)",
    "cold_identify_s": "`frictionnet identify` of a 40 s log, validation included",
    "cold_compare_s": "`frictionnet compare` on EMPS, default models",
    "sim_realtime_factor": "simulated s per wall s (8 s paper run, 1 ms, RK4 0.1 ms, "
                           "controller included)",
    "controller_step_us": "one CCNN control step in Python, median",
    "estimator_eval_us": "one NumPy network estimate",
    "train_paper_rule_s": "10000 paper iterations on 8000 patterns through Lightning",
    "train_ratio": "the same over a plain PyTorch loop of the same iterations",
    "prepare_work_to_read_ratio": "`prepare`'s own work on 1 M rows over `pandas.read_csv` "
                                  "of the same CSV",
    "prepare_parquet_rows_per_s": "`prepare LOG.parquet --out P.parquet`, 1 M rows",
    "prepare_rows_per_s": "the same with CSV in and out",
    "train_lm_s": "paper network by Levenberg–Marquardt on the demo's patterns",
    "identify_s": "`identify` on a 40 s log, in the process (no validation)",
    "compare_s": "`compare_models`, default models, 25 k simulated patterns, one core",
}

_UNIT = (("_per_s", "/s"), ("_us", " µs"), ("_s", " s"))


def _unit(name: str) -> str:
    return next((u for suffix, u in _UNIT if name.endswith(suffix)), "")


def _value(name: str, x: float) -> str:
    if name.endswith("_per_s"):
        return _g(x) + "/s"
    return _g(x) + _unit(name)


def render_performance(data: dict[str, Any]) -> str:
    b = data["bench"]
    t = b["targets"]
    lines = ["| figure | measured | target | as a ratio to this host | met |",
             "|---|---:|---:|---:|:-:|"]
    for name, label in _LABELS.items():
        if name not in b and name not in t:
            continue
        cold = name.startswith("cold_")
        if name in b:
            shown = _value(name, b[name])
            if cold:
                shown += f" (CPU {_g(b[name[:-2] + '_cpu_s'])} s)"
        else:
            shown = "failed"
        target = ratio = met = ""
        if name in t:
            tt = t[name]
            op = "≥" if tt["comparison"] == "ge" else "≤"
            target = f"{op} {_value(name, tt['target'])}"
            if tt["ratio_target"] is not None:
                sign = "×" if tt["comparison"] == "ge" else "/"
                ratio = f"{sign} `{tt['calibration']}` {op} {_g(tt['ratio_target'])}"
                if tt["ratio"] is not None:
                    ratio += f" (here {_g(tt['ratio'])})"
            met = "yes" if tt["met"] else "**no**"
        lines.append(f"| `{name}`: {label} | {shown} | {target} | {ratio} | {met} |")
    cal = ", ".join(f"`{k}` {b[k]:.3g} s" for k in ("calib_python_s", "calib_numpy_s",
                                                      "calib_torch_s", "calib_interpreter_s")
                    if k in b)
    ref = ", ".join(f"`{k}` {v:.3g} s" for k, v in data["reference_host"].items())
    lines += ["", f"Measured on {data['machine_name']} ({_machine(b['machine'])}), "
                  f"{data['bench_date']}. This host's calibration: {cal}; the targets are set "
                  f"on the reference host ({ref}). Cold figures are fresh "
                  f"`python -m frictionnet` processes, the fastest of a few runs."]
    return "\n".join(lines) + "\n"


def render_byor_times(data: dict[str, Any]) -> str:
    rows = data["byor"]
    lines = ["| step | wall | CPU |", "|---|---:|---:|"]
    for r in rows:
        argv = r["argv"]
        what = " ".join(argv[:2]) if argv[0] == "frictionnet" else " ".join(argv)
        lines.append(f"| `{what}` | {_s(r['wall_s'])} | {_s(r['cpu_s'])} |")
    total = sum(r["wall_s"] for r in rows)
    lines += ["", f"Each command in a fresh process on {data['machine_name']}, "
                  f"{data['byor_date']}: {_s(total)} in all."]
    return "\n".join(lines) + "\n"


RENDERERS = {"quickstart": render_quickstart, "demo": render_demo,
             "performance": render_performance, "byor-times": render_byor_times}


def rewrite(text: str, data: dict[str, Any]) -> str:
    """README text with every marked region rendered from ``data``."""
    def sub(m: re.Match[str]) -> str:
        name = m.group("name")
        if name not in RENDERERS:
            raise KeyError(f"README.md: unknown numbers region {name!r}")
        return m.group(1) + RENDERERS[name](data) + m.group(4)

    return REGION.sub(sub, text)


def regions(text: str) -> dict[str, str]:
    """Name -> body of every marked region of a README text."""
    return {m.group("name"): m.group("body") for m in REGION.finditer(text)}


# --------------------------------------------------------------------------- measuring
def _fresh(argv: list[str], cwd: Path, env: dict[str, str] | None = None) -> dict[str, Any]:
    """Run ``argv`` (``frictionnet ...`` becomes ``python -m frictionnet ...``) and time it."""
    import resource

    cmd = [sys.executable, "-m", "frictionnet", *argv[1:]] if argv[0] == "frictionnet" \
        else argv
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} exited {proc.returncode}:\n{proc.stderr[-2000:]}")
    return {"argv": argv, "wall_s": wall, "stdout": proc.stdout,
            "cpu_s": (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)}


def _today() -> str:
    return datetime.date.today().isoformat()


def measure_demo(work: Path) -> dict[str, Any]:
    run = _fresh(["frictionnet", "demo", "--out", "demo-output"], work)
    out = work / "demo-output"
    metrics = json.loads((out / "metrics.json").read_text())
    summary = json.loads((out / "run" / "train_summary.json").read_text())
    report = (out / "report.md").read_text()
    base = re.search(r"Stribeck baseline: ([0-9.]+) N RMS", report)
    return {"wall_s": run["wall_s"], "cpu_s": run["cpu_s"], "date": _today(),
            "stdout": run["stdout"],
            "metrics": {k: metrics[k] for k in ("cc", "ccnn", "oracle", "second_experiment")
                        if k in metrics},
            "network_heldout_rms_true_N": summary["holdout"]["rms_true_friction_N"],
            "baseline_heldout_rms_true_N": float(base.group(1)) if base else None}


def byor_commands(text: str) -> list[list[str]]:
    """The commands of the README's "Bring your own rig" shell block, in order."""
    section = text.split("## Bring your own rig\n", 1)[1].split("\n## ", 1)[0]
    block = re.search(r"```sh\n(.*?)```", section, flags=re.S).group(1)
    cmds = []
    for line in block.replace("\\\n", " ").splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            cmds.append(shlex.split(line))
    return cmds


def measure_byor(work: Path) -> list[dict[str, Any]]:
    shutil.copytree(ROOT / "docs" / "examples", work / "docs" / "examples")
    rows = []
    for argv in byor_commands(README.read_text(encoding="utf-8")):
        r = _fresh(argv, work)
        rows.append({"argv": argv, "wall_s": r["wall_s"], "cpu_s": r["cpu_s"]})
        print(f"  {_s(r['wall_s']):>8}  {' '.join(argv)}", file=sys.stderr)
    return rows


def measure_bench(work: Path) -> dict[str, Any]:
    _fresh(["frictionnet", "bench", "--json", str(work / "bench.json")], work)
    return json.loads((work / "bench.json").read_text())


def measure_make_test(work: Path) -> dict[str, Any]:
    clone = work / "clone"
    subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    load = os.getloadavg()
    t0 = time.perf_counter()
    proc = subprocess.run(["make", "test"], cwd=clone, env=env, check=False,
                          capture_output=True, text=True)
    summary = [line for line in proc.stdout.splitlines() if " in " in line and (
        "passed" in line or "failed" in line)]
    return {"wall_s": time.perf_counter() - t0, "load_average_before": list(load),
            "load_average_after": list(os.getloadavg()), "date": _today(),
            "returncode": proc.returncode, "summary": summary[-1].strip("= ") if summary else ""}


def measure(*, machine_name: str) -> dict[str, Any]:
    sys.path.insert(0, str(ROOT))
    from frictionnet.bench import REFERENCE_HOST

    data: dict[str, Any] = {"machine_name": machine_name,
                            "reference_host": dict(REFERENCE_HOST)}
    with tempfile.TemporaryDirectory(prefix="readme-numbers-") as tmp:
        work = Path(tmp)
        print("bench ...", file=sys.stderr)
        data["bench"] = measure_bench(work)
        data["bench_date"] = _today()
        print("demo ...", file=sys.stderr)
        (work / "demo").mkdir()
        data["demo"] = measure_demo(work / "demo")
        print("bring your own rig ...", file=sys.stderr)
        (work / "byor").mkdir()
        data["byor"] = measure_byor(work / "byor")
        data["byor_date"] = _today()
    return data


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--measure", action="store_true", help="measure, write the JSON, then "
                                                           "rewrite the README")
    ap.add_argument("--make-test", action="store_true", help="time `make test` in a fresh "
                                                             "clone of the committed tree")
    ap.add_argument("--machine", default="the project's 2-core test VM",
                    help="how the README names the machine measured on")
    ap.add_argument("--json", type=Path, default=JSON, help="the numbers (default %(default)s)")
    ap.add_argument("--check", action="store_true", help="exit 1 if the README differs from "
                                                         "what the JSON gives")
    args = ap.parse_args(argv)
    if args.measure:
        old = json.loads(args.json.read_text()) if args.json.is_file() else {}
        data = measure(machine_name=args.machine)
        if "make_test" in old:
            data["make_test"] = old["make_test"]
        args.json.write_text(json.dumps(data, indent=1, ensure_ascii=False) + "\n")
    if args.make_test:      # a fresh clone of the committed tree (its JSON included)
        data = json.loads(args.json.read_text())
        with tempfile.TemporaryDirectory(prefix="readme-numbers-") as tmp:
            print("make test in a fresh clone ...", file=sys.stderr)
            data["make_test"] = measure_make_test(Path(tmp))
        args.json.write_text(json.dumps(data, indent=1, ensure_ascii=False) + "\n")
    data = json.loads(args.json.read_text())
    text = README.read_text(encoding="utf-8")
    new = rewrite(text, data)
    if args.check:
        if new != text:
            print("README.md: the numbers regions differ from scripts/readme_numbers.py's "
                  "output (run it)", file=sys.stderr)
            return 1
        return 0
    if new != text:
        README.write_text(new, encoding="utf-8")
        print("README.md: numbers rewritten", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
