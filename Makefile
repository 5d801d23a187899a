# Everything runs inside .venv, made on first use from pyproject.toml.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup demo test lint check clean

setup: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[dev,mujoco]'
	touch $(STAMP)

## demo: fly the built-in default scenario ("tuned") and write its figures to runs/demo
demo: setup
	$(BIN)/quadcbf run tuned --out runs/demo --force --plot

## test: the whole test suite
test: setup
	$(BIN)/pytest

## lint: ruff and mypy, as CI runs them
lint: setup
	$(BIN)/ruff check src tests
	$(BIN)/mypy

check: lint test

clean:
	rm -rf $(VENV) runs .pytest_cache .mypy_cache .ruff_cache
