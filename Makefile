# frictionnet — build the environment from nothing, then run.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-dev
OUT    ?= demo-output

.PHONY: demo test test-slow lint bench clean venv

$(VENV)/bin/python:
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --upgrade pip setuptools wheel

$(VENV)/.installed: pyproject.toml | $(VENV)/bin/python
	$(PY) -m pip install -e .
	touch $@

$(STAMP): pyproject.toml | $(VENV)/bin/python
	$(PY) -m pip install -e '.[dev]'
	touch $(VENV)/.installed $@

venv: $(STAMP)

demo: $(VENV)/.installed
	$(VENV)/bin/frictionnet demo --out $(OUT) --overwrite

# the default tier (ruff, then pytest in parallel: pyproject.toml's addopts)
test: $(STAMP)
	$(VENV)/bin/ruff check frictionnet tests scripts
	$(PY) -m pytest

# the tests marked slow (CI runs them after `make test`)
test-slow: $(STAMP)
	$(PY) -m pytest -m slow

lint: $(STAMP)
	$(VENV)/bin/ruff check frictionnet tests scripts

bench: $(VENV)/.installed
	$(VENV)/bin/frictionnet bench --json bench.json

clean:
	rm -rf $(VENV) demo-output .pytest_cache build *.egg-info
