# Two entry points for a fresh machine with only Python >= 3.11:
#   make reproduce   -> creates .venv if missing, installs fosmc, compiles its kernels (fosmc warmup), runs the paper reproduction
#   make test        -> creates .venv if missing, installs fosmc[test,all] (every extra), compiles the kernels
#                       (fosmc warmup --all), runs the whole test suite on every core (pytest-xdist)
#                       (FOSMC_REQUIRE_EXTRAS=1: the Pinocchio/MuJoCo and C compiler checks may not skip)
#   make docs        -> the documentation site (Markdown pages + API reference) into build/site
PYTHON ?= python3
VENV ?= .venv
OUT ?= results/paper
BIN := $(VENV)/bin

.PHONY: reproduce test test-fast bench docs install install-test install-docs clean clean-cache

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip

install: $(BIN)/python
	$(BIN)/python -m pip install -e .

install-test: $(BIN)/python
	$(BIN)/python -m pip install -e '.[test,all]'

install-docs: $(BIN)/python
	$(BIN)/python -m pip install -e '.[docs]'

reproduce: install
	$(BIN)/fosmc warmup
	$(BIN)/fosmc reproduce --out $(OUT)

test: install-test
	$(BIN)/fosmc warmup --all
	FOSMC_REQUIRE_EXTRAS=1 $(BIN)/python -m pytest -n auto --dist worksteal

test-fast: install-test
	$(BIN)/python -m pytest -n auto --dist worksteal -m "not slow"

bench: install
	$(BIN)/python benchmarks/run_all.py

docs: install-docs
	$(BIN)/mkdocs build --strict

clean-cache:
	find src -name '*.nbi' -delete -o -name '*.nbc' -delete

clean:
	rm -rf $(VENV) results build src/*.egg-info benchmarks/out
