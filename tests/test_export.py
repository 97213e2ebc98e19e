"""Weight export: C header for any spec compiled and compared, comment-safe metadata, Table 1
and per-layer tables, CLI refusal of bad files.
"""

from __future__ import annotations

import json
import shutil
import subprocess

import numpy as np
import pytest
from test_estimator import BAD_KINDS, SPECS, _inputs, _random_estimator, _tampered

from frictionnet.cli import main
from frictionnet.estimators import (
    TABLE1,
    NetSpec,
    NetworkEstimator,
    export_weights,
    to_c_header,
    to_table,
)

GCC = shutil.which("gcc") or shutil.which("cc")
C_FLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"]


def _compile_and_run(tmp_path, est: NetworkEstimator, x: np.ndarray, *, paper_call: bool
                     ) -> np.ndarray:
    (tmp_path / "w.h").write_text(to_c_header(est))
    n = 2 if paper_call else est.spec.n_inputs
    rows = "\n".join("    {" + ", ".join(repr(float(v)) for v in row) + "}," for row in x)
    call = ("frictionnet_estimate(in[i][0], in[i][1])" if paper_call
            else "frictionnet_estimate_vector(in[i])")
    (tmp_path / "main.c").write_text(f"""#include <stdio.h>
#include "w.h"
static const double in[][{n}] = {{
{rows}
}};
int main(void) {{
    for (unsigned i = 0; i < sizeof in / sizeof in[0]; ++i)
        printf("%.17g\\n", {call});
    return 0;
}}
""")
    exe = tmp_path / "a.out"
    proc = subprocess.run([GCC, *C_FLAGS, "-o", str(exe), str(tmp_path / "main.c"), "-lm"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    return np.array([float(s) for s in out.split()])


@pytest.mark.skipif(GCC is None, reason="no C compiler")
@pytest.mark.parametrize("name", ["paper", "fv-8", "8-8", "velocity-6", "velocity-position-5"])
def test_c_header_compiles_and_agrees(tmp_path, name):
    spec = SPECS[name]
    est = _random_estimator(seed=4, spec=spec)
    x = _inputs(spec, 60, seed=2)
    ref = np.array([est.estimate_vector(list(row)) for row in x])
    out = _compile_and_run(tmp_path, est, x, paper_call=False)
    np.testing.assert_allclose(out, ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(out, est.estimate_array(
        **{k: x[:, i] for i, k in enumerate(spec.inputs)}), rtol=0, atol=1e-12)
    header = to_c_header(est)
    assert f"#define FRICTIONNET_N_INPUTS {spec.n_inputs}" in header
    assert ("frictionnet_estimate(double force_N" in header) == ("position" not in spec.inputs)


@pytest.mark.skipif(GCC is None, reason="no C compiler")
def test_c_header_paper_call(tmp_path):
    for spec_name in ("paper", "velocity-6"):
        est = _random_estimator(seed=5, spec=SPECS[spec_name])
        rng = np.random.default_rng(1)
        fv = np.column_stack([rng.uniform(-6000, 6000, 40), rng.uniform(-0.6, 0.6, 40)])
        out = _compile_and_run(tmp_path, est, fv, paper_call=True)
        ref = [est.estimate(float(f), float(v)) for f, v in fv]
        np.testing.assert_allclose(out, ref, rtol=0, atol=1e-12)


@pytest.mark.skipif(GCC is None, reason="no C compiler")
def test_metadata_cannot_break_the_comment(tmp_path):
    nasty = "a/*b*/c/*/d**/e//f??/\n*/ /* ??= \\\u00e9\u2028"
    est = NetworkEstimator.table1()
    est = NetworkEstimator(spec=est.spec, layers=est.layers, input_offset=est.input_offset,
                           input_scale=est.input_scale, output_offset=est.output_offset,
                           output_scale=est.output_scale, source="x*/y/*z",
                           metadata={"training_data": nasty, "stop_reason": "*/", "iterations": 3})
    header = to_c_header(est)
    comment = header.split("*/", 1)[0]          # the first closer ends the header comment
    assert "#ifndef" not in comment and "/*" not in comment[2:]
    assert header.count("/*") == header.count("*/")
    out = _compile_and_run(tmp_path, est, np.array([[1500.0, 0.12]]), paper_call=True)
    assert out[0] == pytest.approx(TABLE1.estimate(1500.0, 0.12), abs=1e-12)


def test_table_layout_shows_table1():
    text = to_table(TABLE1)
    lines = text.splitlines()
    assert lines[1].startswith("wh_1 = [") and lines[4].startswith("wh_4 = [")
    assert [float(x) for x in lines[1].split("[")[1].rstrip(" ]").split()] == [2.090, 0.6337,
                                                                                2.326]
    assert [float(x) for x in lines[5].split("[")[1].rstrip(" ]").split()] == [
        1.093, -0.872, -1.812, 1.099, 0.872]


def test_table_per_layer_for_other_specs():
    est = _random_estimator(spec=NetSpec(inputs=("velocity",), hidden=(3, 2)))
    text = to_table(est)
    assert "network velocity-3-2-1" in text
    lines = text.splitlines()
    rows = [ln for ln in lines if ln.strip().startswith(("w1_", "w2_", "wo_"))]
    assert [r.split("=")[0].strip() for r in rows] == ["w1_1", "w1_2", "w1_3", "w2_1", "w2_2",
                                                        "wo_1"]
    got = [float(v) for v in rows[3].split("[")[1].rstrip(" ]").split()]
    np.testing.assert_allclose(got, est.layers[1][0], atol=5e-5)     # 4 digits
    assert "x1n = (velocity_m_per_s" in text


@pytest.mark.parametrize("fmt", ["npz", "json"])
@pytest.mark.parametrize("name", ["paper", "8-8"])
def test_export_roundtrip_via_cli(tmp_path, fmt, name):
    src = _random_estimator(spec=SPECS[name]).save(tmp_path / "w.npz")
    out = tmp_path / f"copy.{fmt}"
    assert main(["export", str(src), "--format", fmt, "--out", str(out)]) == 0
    assert NetworkEstimator.load(out).flat_weights == NetworkEstimator.load(src).flat_weights


def test_export_prints_text(tmp_path, capsys):
    src = TABLE1.save(tmp_path / "t1.json")
    assert main(["export", str(src), "--format", "table"]) == 0
    assert "wh_3 = [" in capsys.readouterr().out
    assert main(["export", str(src), "--format", "json"]) == 0
    assert json.loads(capsys.readouterr().out)["layer1_weight"] == [[1.093, -0.872, -1.812,
                                                                      1.099, 0.872]]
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
