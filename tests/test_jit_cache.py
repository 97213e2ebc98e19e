"""The numba kernels are compiled once per installation: a fresh process loads them from the
disk cache (numba's compile events say whether anything compiled), also from a read-only
package, and a change to a source a kernel inlines recompiles it."""

from __future__ import annotations

import json
import os
import shutil
import stat
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

import frictionnet

ROOT = Path(frictionnet.__file__).resolve().parents[1]

#: every compiled path of the package, on small inputs; prints the frictionnet functions
#: numba compiled in this process (a cache hit is not a compilation)
_WORKER = textwrap.dedent("""
    import json, sys
    import numpy as np
    from numba.core import event
    with event.install_recorder("numba:compile") as rec:
        from frictionnet.identification import IdentifySettings, identify
        from frictionnet.params import ValveParams
        from frictionnet.rig import (paper_rig, replay_open_loop, simulate,
                                     spool_mean_opening)
        from frictionnet.trajectory import paper_trajectory
        rig = paper_rig()
        traj = paper_trajectory()
        simulate(rig, traj, duration_s=0.2)                       # closed-loop kernel
        class Loop:                                               # the Python loop
            def __init__(self, c): self.c = c
            def reset(self): self.c.reset()
            def step(self, *a): return self.c.step(*a)
        simulate(rig, traj, controller=Loop(rig.controller(traj)), duration_s=0.05)
        replay_open_loop(cylinder=rig.cylinder, friction=rig.friction,
                         x0=np.zeros((1, 5)), starts=np.array([0]), ue_V=np.zeros(20),
                         n_steps=10, ts_s=1e-3)                   # open-loop replay
        spool_mean_opening(np.ones(20), ValveParams(spool_order=1,
                           spool_bandwidth_rad_per_s=500.0), 1e-3)
        from frictionnet.identification._mechanics import lugre_states
        lugre_states(np.ones(10), 1e-3, 250.0, 350.0, 0.01, 1e6)
    names = sorted({f"{e.data['dispatcher'].py_func.__module__}."
                    f"{e.data['dispatcher'].py_func.__qualname__}"
                    for _, e in rec.buffer if e.is_start
                    and e.data["dispatcher"].py_func.__module__.startswith("frictionnet")})
    print(json.dumps(names))
""")


def _run(code: str, env: dict[str, str], cwd: Path | None = None) -> list[str]:
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=cwd, capture_output=True,
                         text=True, timeout=1800)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_CACHE")}
    env.update(extra)
    return env


def test_a_fresh_process_does_not_compile():
    """The second of two fresh processes compiles nothing (the first compiles only when the
    installation's cache is still empty)."""
    env = _env(PYTHONPATH=str(ROOT))
    if _run(_WORKER, env):
        assert _run(_WORKER, env) == []


def test_a_changed_dependency_recompiles(tmp_path):
    """numba alone would load the stale cache of ``twice`` after ``helper`` changed (its
    cache is keyed on its own file): the digest of the dependencies drops it."""
    pkg = tmp_path / "mods"
    pkg.mkdir()
    (pkg / "dep.py").write_text("import numba\n\n@numba.njit\ndef helper(x):\n"
                                "    return x + 1.0\n")
    (pkg / "kern.py").write_text(textwrap.dedent(f"""
        from numba import types
        from frictionnet.rig._jit import CachedKernel
        from dep import helper

        def twice(x):
            return 2.0 * helper(x)

        kernel = CachedKernel(twice, types.float64(types.float64), name="kern.twice",
                              dependencies=({str(pkg / 'dep.py')!r}, {str(pkg / 'kern.py')!r}))
    """))
    code = textwrap.dedent("""
        import json
        from numba.core import event
        with event.install_recorder("numba:compile") as rec:
            import kern
            value = kern.kernel()(1.0)
        print(json.dumps([value, sum(1 for _, e in rec.buffer if e.is_start)]))
    """)
    env = _env(PYTHONPATH=os.pathsep.join([str(pkg), str(ROOT)]),
               NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    assert _run(code, env) == [4.0, 2]        # compiled: twice and helper
    assert _run(code, env) == [4.0, 0]        # loaded from the cache
    (pkg / "dep.py").write_text("import numba\n\n@numba.njit\ndef helper(x):\n"
                                "    return x + 2.0\n")
    assert _run(code, env) == [6.0, 2]        # the change seen: compiled again
    assert _run(code, env) == [6.0, 0]
    assert (tmp_path / "cache").is_dir()


def test_two_processes_on_an_empty_cache_compile_once(tmp_path):
    """Two processes that need the same kernel at the same moment: one compiles it, the other
    waits for the compile lock and loads what the first cached."""
    pkg = tmp_path / "mods"
    pkg.mkdir()
    (pkg / "kern.py").write_text(textwrap.dedent(f"""
        import numba
        from numba import types
        from frictionnet.rig._jit import CachedKernel

        @numba.njit
        def helper(x):
            return x + 1.0

        def twice(x):
            return 2.0 * helper(x)

        kernel = CachedKernel(twice, types.float64(types.float64), name="kern.twice",
                              dependencies=({str(pkg / 'kern.py')!r},))
    """))
    code = textwrap.dedent("""
        import json, sys, time
        from pathlib import Path
        from numba.core import event
        import kern
        Path(sys.argv[1] + ".ready").touch()
        while not Path(sys.argv[2]).exists():      # both start compiling together
            time.sleep(0.001)
        with event.install_recorder("numba:compile") as rec:
            value = kern.kernel()(1.0)
        print(json.dumps([value, sum(1 for _, e in rec.buffer if e.is_start)]))
    """)
    env = _env(PYTHONPATH=os.pathsep.join([str(pkg), str(ROOT)]),
               NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    go = tmp_path / "go"
    procs = [subprocess.Popen([sys.executable, "-c", code, str(tmp_path / f"p{i}"), str(go)],
                              env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for i in range(2)]
    try:
        deadline = time.monotonic() + 300
        while not all((tmp_path / f"p{i}.ready").exists() for i in range(2)):
            assert time.monotonic() < deadline and all(p.poll() is None for p in procs), \
                [p.communicate()[1][-2000:] for p in procs if p.poll() is not None]
            time.sleep(0.01)
        go.touch()
        results = []
        for p in procs:
            out, err = p.communicate(timeout=300)
            assert p.returncode == 0, err[-3000:]
            results.append(json.loads(out.strip().splitlines()[-1]))
    finally:
        for p in procs:
            p.kill()
    assert sorted(results) == [[4.0, 0], [4.0, 2]]     # twice and helper compiled once


@pytest.mark.slow
def test_the_cache_survives_a_read_only_package(tmp_path):
    """An installation whose package folder cannot be written (site-packages owned by root):
    numba falls back to the user-wide cache folder; the second process compiles nothing."""
    site = tmp_path / "site"
    shutil.copytree(ROOT / "frictionnet", site / "frictionnet",
                    ignore=shutil.ignore_patterns("__pycache__"))
    if os.geteuid() == 0:  # root writes anywhere: a file where __pycache__ would go
        for d in [site / "frictionnet", *(p for p in (site / "frictionnet").rglob("*")
                                          if p.is_dir())]:
            (d / "__pycache__").write_text("")
    for p in [site, *site.rglob("*")]:
        p.chmod(p.stat().st_mode & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))
    try:
        env = _env(PYTHONPATH=str(site), XDG_CACHE_HOME=str(tmp_path / "xdg"))
        first = _run(_WORKER, env, cwd=tmp_path)
        assert "frictionnet.rig._kernel._closed_loop" in first
        assert "frictionnet.rig._replay._replay" in first
        cached = list((tmp_path / "xdg" / "numba").rglob("*.nbi"))
        assert len(cached) >= 5, cached
        assert list((tmp_path / "xdg" / "numba").rglob("_replay.replay.deps"))
        assert _run(_WORKER, env, cwd=tmp_path) == []
    finally:
        for p in [site, *site.rglob("*")]:
            p.chmod(p.stat().st_mode | stat.S_IWUSR)


@pytest.mark.slow
def test_an_empty_cache_compiles_each_function_of_the_kernel_once(tmp_path):
    """The closed-loop kernel compiles each plant function for one set of argument types
    (a second specialisation, e.g. for a literal argument, would compile the plant twice),
    and its integration loop once per friction model (built-in LuGre, Stribeck, any other)."""
    code = textwrap.dedent("""
        import collections, json
        from numba.core import event
        with event.install_recorder("numba:compile") as rec:
            from frictionnet.rig._kernel import kernel
            kernel()
        counts = collections.Counter(
            e.data["dispatcher"].py_func.__qualname__ for _, e in rec.buffer if e.is_start
            and e.data["dispatcher"].py_func.__module__.startswith("frictionnet"))
        print(json.dumps(counts))
    """)
    env = _env(PYTHONPATH=str(ROOT), NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, timeout=1800)
    assert out.returncode == 0, out.stderr[-3000:]
    counts = json.loads(out.stdout.strip().splitlines()[-1])
    assert {"_closed_loop", "_plant_period", "_advance", "_substeps_lugre",
            "_substeps_stribeck", "_substeps_any", "_truth"} <= set(counts), counts
    # (an overload's implementation, e.g. the friction call, is one function per friction type)
    named = {k: v for k, v in counts.items() if "<locals>" not in k}
    assert max(named.values()) == 1, sorted(named.items())
