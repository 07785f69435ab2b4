# Two entry points for a fresh machine with only Python >= 3.11:
#   make reproduce   -> creates .venv if missing, installs fosmc, compiles its kernels (fosmc warmup), runs the paper reproduction
#   make test        -> creates .venv if missing, installs fosmc[test,all] (every extra), compiles the kernels
#                       (fosmc warmup --all), runs the whole test suite on every core (pytest-xdist)
#                       (FOSMC_REQUIRE_EXTRAS=1: the Pinocchio/MuJoCo and C compiler checks may not skip)
#   make docs        -> the documentation site (Markdown pages + API reference) into build/site, after
#                       make docs-figures (the figures the pages show, written by fosmc itself into docs/img)
#   make docs-check  -> the built site opened page by page in headless Chromium (Debian's package, installed if
#                       missing): raw roles, unrendered math, broken links/images, over-wide tables, JS errors
#   make docs-assets -> KaTeX (the site's math renderer) from npm into docs/assets/katex, where it is kept in
#                       the repository so the site renders math offline and builds without network
PYTHON ?= python3
VENV ?= .venv
OUT ?= results/paper
BIN := $(VENV)/bin

.PHONY: reproduce test test-fast bench docs docs-figures docs-assets docs-check install install-test install-docs clean clean-cache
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

docs: install-docs docs-figures
	$(BIN)/mkdocs build --strict

# The figures of the narrative pages, from the commands a user runs (PNG output is byte-for-byte
# repeatable: a figure that changes is a change of the code under it). The Pareto figure of
# baselines.md comes from fosmc compare (an hour of tuning) and is not redrawn here.
DOCS_PAPER_FIGS := fig3 fig4 fig5 fig6a fig6b fig7 fig8
docs-figures: install
	rm -rf build/docs-figures
	$(BIN)/fosmc reproduce --out build/docs-figures/paper
	$(BIN)/fosmc run hardware --out build/docs-figures/hardware
	for f in $(DOCS_PAPER_FIGS); do cp build/docs-figures/paper/$$f.png docs/img/paper-$$f.png; done
	cp build/docs-figures/hardware/torque_1.png docs/img/hardware-torque.png
	cp build/docs-figures/hardware/state_estimate.png docs/img/hardware-state-estimate.png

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
