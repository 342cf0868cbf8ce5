PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
# make demo installs mldem alone (no torch: the demo and NetDEM inference never import it)
DEMO_STAMP := $(VENV)/.installed-demo

.PHONY: demo test lint format bench clean

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/pip install -q -e '.[test,train]'
	touch $(STAMP)

$(DEMO_STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/pip install -q -e .
	touch $(DEMO_STAMP)

demo: $(DEMO_STAMP)
	NUMBA_CACHE_DIR=$(CURDIR)/.numba_cache $(BIN)/mldem demo --out results/demo
	NUMBA_CACHE_DIR=$(CURDIR)/.numba_cache $(BIN)/mldem paper --quick

test: $(STAMP)
	NUMBA_CACHE_DIR=$(CURDIR)/.numba_cache $(BIN)/python -m pytest

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks scripts
	$(BIN)/ruff format --check src tests benchmarks scripts
	$(BIN)/lint-imports

format: $(STAMP)
	$(BIN)/ruff format src tests benchmarks scripts
	$(BIN)/ruff check --fix src tests benchmarks scripts

bench: $(STAMP)
	$(BIN)/python benchmarks/contacts.py

clean:
	rm -rf $(VENV) .numba_cache build *.egg-info
