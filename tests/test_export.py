"""Weight export: C header compiled and compared, Table 1 layout, CLI refusal of bad files."""

from __future__ import annotations

import json
import shutil
import subprocess

import numpy as np
import pytest
from test_estimator import BAD_KINDS, _random_estimator, _tampered

from frictionnet.cli import main
from frictionnet.estimator import TABLE1, NetworkEstimator
from frictionnet.export import export_weights, to_c_header, to_table


def _cc() -> str | None:
    return shutil.which("cc") or shutil.which("gcc")


@pytest.mark.skipif(_cc() is None, reason="no C compiler")
def test_c_header_compiles_and_agrees(tmp_path):
    est = _random_estimator(seed=4)
    (tmp_path / "w.h").write_text(to_c_header(est))
    rng = np.random.default_rng(2)
    f, v = rng.uniform(-6000, 6000, 50), rng.uniform(-0.6, 0.6, 50)
    pairs = "\n".join(f"    {{{float(a)!r}, {float(b)!r}}}," for a, b in zip(f, v, strict=True))
    (tmp_path / "main.c").write_text(f"""#include <stdio.h>
#include "w.h"
static const double in[][2] = {{
{pairs}
}};
int main(void) {{
    for (unsigned i = 0; i < sizeof in / sizeof in[0]; ++i)
        printf("%.17g\\n", frictionnet_estimate(in[i][0], in[i][1]));
    return 0;
}}
""")
    exe = tmp_path / "a.out"
    subprocess.run([_cc(), "-std=c99", "-O2", "-Wall", "-Werror", "-o", str(exe),
                    str(tmp_path / "main.c"), "-lm"], check=True, capture_output=True)
    out = np.array([float(s) for s in subprocess.run([str(exe)], capture_output=True,
                                                     text=True, check=True).stdout.split()])
    np.testing.assert_allclose(out, est.estimate_array(f, v), rtol=0, atol=1e-9)


def test_table_layout_shows_table1():
    text = to_table(TABLE1)
    lines = text.splitlines()
    assert lines[1].startswith("wh_1 = [") and lines[4].startswith("wh_4 = [")
    assert [float(x) for x in lines[1].split("[")[1].rstrip(" ]").split()] == [2.090, 0.6337,
                                                                                2.326]
    assert [float(x) for x in lines[5].split("[")[1].rstrip(" ]").split()] == [
        1.093, -0.872, -1.812, 1.099, 0.872]


@pytest.mark.parametrize("fmt", ["npz", "json"])
def test_export_roundtrip_via_cli(tmp_path, fmt):
    src = _random_estimator().save(tmp_path / "w.npz")
    out = tmp_path / f"copy.{fmt}"
    assert main(["export", str(src), "--format", fmt, "--out", str(out)]) == 0
    assert NetworkEstimator.load(out).flat_weights == NetworkEstimator.load(src).flat_weights


def test_export_prints_text(tmp_path, capsys):
    src = TABLE1.save(tmp_path / "t1.json")
    assert main(["export", str(src), "--format", "table"]) == 0
    assert "wh_3 = [" in capsys.readouterr().out
    assert main(["export", str(src), "--format", "json"]) == 0
    assert json.loads(capsys.readouterr().out)["output"] == [1.093, -0.872, -1.812, 1.099, 0.872]
    assert main(["export", str(src), "--format", "c"]) == 0
    assert "static inline double frictionnet_estimate(" in capsys.readouterr().out


@pytest.mark.parametrize("kind", BAD_KINDS)
@pytest.mark.parametrize("fmt", ["npz", "c"])
def test_export_refuses_tampered_file(tmp_path, capsys, kind, fmt):
    path, fragment = _tampered(kind, tmp_path)
    out = tmp_path / "out" / f"x.{'npz' if fmt == 'npz' else 'h'}"
    assert main(["export", str(path), "--format", fmt, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("frictionnet export: error: ") and fragment in err
    assert len(err.splitlines()) == 1
    assert not out.exists() and (not out.parent.exists() or not any(out.parent.iterdir()))


def test_export_npz_needs_out(tmp_path):
    from frictionnet.errors import InputError

    with pytest.raises(InputError, match="--out"):
        export_weights(TABLE1, "npz")
