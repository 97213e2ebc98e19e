"""The README's Python blocks run as written (docs: API comments must match what calls do).

Each ```python block of README.md runs in a fresh namespace in its own temporary folder. The
real-time block loads ``run/weights.npz``, which the README's shell steps just above it
(``frictionnet train ... --out run``) produce; here the built-in Table 1 network stands in.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCKS = re.findall(r"^```python\n(.*?)^```", README.read_text(encoding="utf-8"),
                    flags=re.S | re.M)


def test_readme_has_python_blocks():
    assert len(BLOCKS) >= 2


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_readme_python_block_runs(index, tmp_path, monkeypatch):
    from frictionnet.estimators import NetworkEstimator

    code = BLOCKS[index]
    monkeypatch.chdir(tmp_path)
    if '"run/weights.npz"' in code and "train_network" not in code:
        (tmp_path / "run").mkdir()
        NetworkEstimator.table1().save(tmp_path / "run" / "weights.npz")
    namespace: dict = {"__name__": "__readme__"}
    exec(compile(code, f"README.md python block {index + 1}", "exec"), namespace)
    if "train_network" in code:
        result, comparison = namespace["result"], namespace["comparison"]
        assert result.weights_path == Path("run") / "weights.npz" or \
            Path(result.weights_path).resolve() == (tmp_path / "run" / "weights.npz").resolve()
        assert (tmp_path / "train.csv").is_file() and (tmp_path / "train.json").is_file()
        assert (tmp_path / "patterns.csv").is_file() and (tmp_path / "patterns.json").is_file()
        assert not (tmp_path / "patterns.png").exists()  # the figure only with plot_path
        assert result.config.optimizer.name == "lm" and result.config.validation.restarts == 2
        # the in-memory block: both models fitted, R² on the held-out block
        held = namespace["held"]
        for name in ("stribeck", "net"):
            model = namespace[name]
            assert 0.5 < model.score(held, held["friction"]) <= 1.0, name
        # the compensation works: CCNN well below CC on the paper trajectory
        assert comparison.ratio("ccnn", "cc") < 0.3
