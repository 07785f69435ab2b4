# Two entry points for a fresh machine with only Python >= 3.11:
#   make reproduce   -> creates .venv if missing, installs fosmc, compiles its kernels (fosmc warmup), runs the paper reproduction
#   make test        -> creates .venv if missing, installs fosmc[test,all] (every extra), compiles the kernels
#                       (fosmc warmup --all), runs the whole test suite on every core (pytest-xdist)
#                       (FOSMC_REQUIRE_EXTRAS=1: the Pinocchio/MuJoCo and C compiler checks may not skip)
#   make docs        -> the documentation site (Markdown pages + API reference) into build/site
#   make docs-check  -> the built site opened page by page in headless Chromium (Debian's package, installed if
#                       missing): raw roles, unrendered math, broken links/images, over-wide tables, JS errors
#   make docs-assets -> KaTeX (the site's math renderer) from npm into docs/assets/katex, where it is kept in
#                       the repository so the site renders math offline and builds without network
PYTHON ?= python3
VENV ?= .venv
OUT ?= results/paper
BIN := $(VENV)/bin

.PHONY: reproduce test test-fast bench docs docs-assets docs-check install install-test install-docs clean clean-cache
KATEX_VERSION := 0.19.1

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

docs-check: install-docs
	@command -v chromium >/dev/null || command -v chromium-browser >/dev/null || { \
	  echo "make docs-check: installing Debian's chromium package (the headless browser the check drives)"; \
	  apt-get install -y chromium || { apt-get update && apt-get install -y chromium; } || \
	  { echo "make docs-check needs Chromium: apt-get install chromium (Debian), or CHROMIUM=/path/to/it"; exit 1; }; }
	$(BIN)/mkdocs build --strict
	$(BIN)/python tools/docs_check.py --self-test
	$(BIN)/python tools/docs_check.py build/site

docs-assets:
	rm -rf build/katex && mkdir -p build/katex
	cd build/katex && npm pack --silent katex@$(KATEX_VERSION) >/dev/null && tar xzf katex-$(KATEX_VERSION).tgz
	rm -rf docs/assets/katex && mkdir -p docs/assets/katex/contrib docs/assets/katex/fonts
	cp build/katex/package/dist/katex.min.js build/katex/package/dist/katex.min.css build/katex/package/LICENSE docs/assets/katex/
	cp build/katex/package/dist/contrib/auto-render.min.js docs/assets/katex/contrib/
	cp build/katex/package/dist/fonts/*.woff2 docs/assets/katex/fonts/
	echo "KaTeX $(KATEX_VERSION) from npm (make docs-assets); MIT licence in LICENSE. Only the woff2 fonts are kept." > docs/assets/katex/VERSION

clean-cache:
	find src -name '*.nbi' -delete -o -name '*.nbc' -delete

clean:
	rm -rf $(VENV) results build src/*.egg-info benchmarks/out
