"""Fixtures shared by the robustness test modules (tests/test_robust_*.py)."""

from __future__ import annotations

from pathlib import Path

import pytest
from _robust import copy_inputs, make_inputs


@pytest.fixture(scope="module")
def inputs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder of valid inputs (log, patterns, weights) made once per module."""
    return make_inputs(tmp_path_factory.mktemp("inputs"))


@pytest.fixture()
def d(tmp_path: Path, inputs: Path) -> Path:
    """A fresh copy of `inputs` for one test (tests may write into it)."""
    return copy_inputs(inputs, tmp_path)
