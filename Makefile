# Two entry points for a fresh machine with only Python >= 3.11:
#   make reproduce   -> creates .venv if missing, installs fosmc, compiles its kernels (fosmc warmup), runs the paper reproduction
#   make test        -> creates .venv if missing, installs fosmc[test,all] (every extra), compiles the kernels
#                       (fosmc warmup --all), runs the whole test suite on every core (pytest-xdist)
#                       (FOSMC_REQUIRE_EXTRAS=1: the Pinocchio/MuJoCo and C compiler checks may not skip)
#   make docs        -> the documentation site (Markdown pages + API reference) into build/site, after
#                       make docs-figures (the figures the pages show, written by fosmc itself into docs/img;
#                       each rerun only when the code under it changed)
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

# The figures of the narrative pages, from the commands a user runs, into docs/img. Each command
# reruns only when the code or configs under it changed since its last run (make compares the
# times of FIGURE_SOURCES with the stamp of the run), from an empty folder (the studies resume,
# and a resumed study would keep runs of the old code). PNG and GIF output is byte-for-byte
# repeatable: a committed figure that changes is a change of the code under it
# (make docs-figures-check says so). From nothing: about 8 minutes on 2 cores, most of it
# fosmc compare's tuning.
FIGURES := build/docs-figures
FIGURE_SOURCES := $(shell find src/fosmc examples -type f \( -name '*.py' -o -name '*.toml' -o -name '*.urdf' -o -name '*.xml' \) 2>/dev/null)
DOCS_PAPER_FIGS := fig3 fig4 fig5 fig6a fig6b fig7 fig8
DOCS_IMAGES := $(foreach f,$(DOCS_PAPER_FIGS),docs/img/paper-$(f).png) docs/img/hardware-errors.png docs/img/hardware-torque.png \
	docs/img/hardware-state-estimate.png docs/img/real-arm-map.png docs/img/pareto-hardware.png \
	docs/img/leaderboard.png docs/img/arm3.gif docs/img/scara-faults.png

$(FIGURES)/%/.done: $(FIGURE_SOURCES) | install
	rm -rf $(FIGURES)/$*
	$(MAKE) --no-print-directory figure-$*
	touch $@

.PHONY: figure-paper figure-hardware figure-claims figure-compare figure-arm3 figure-scara docs-figures-check
figure-paper:
	$(BIN)/fosmc reproduce --out $(FIGURES)/paper
figure-hardware:
	$(BIN)/fosmc run hardware --out $(FIGURES)/hardware
figure-claims:
	$(BIN)/fosmc claims hardware --out $(FIGURES)/claims
figure-compare:
	$(BIN)/fosmc compare --out $(FIGURES)/compare
figure-arm3:
	$(BIN)/fosmc run examples/arm3/config.toml --out $(FIGURES)/arm3 --no-plots
	$(BIN)/fosmc animate $(FIGURES)/arm3 --out $(FIGURES)/arm3/arm3.gif --fps 10
figure-scara:
	$(BIN)/python examples/scara-faults/run.py --out $(FIGURES)/scara --no-run-plots

docs-figures: $(foreach s,paper hardware claims compare arm3 scara,$(FIGURES)/$(s)/.done)
	for f in $(DOCS_PAPER_FIGS); do cp $(FIGURES)/paper/$$f.png docs/img/paper-$$f.png; done
	cp $(FIGURES)/hardware/errors.png docs/img/hardware-errors.png
	cp $(FIGURES)/hardware/torque_1.png docs/img/hardware-torque.png
	cp $(FIGURES)/hardware/state_estimate.png docs/img/hardware-state-estimate.png
	cp $(FIGURES)/claims/hardware/map.png docs/img/real-arm-map.png
	cp $(FIGURES)/compare/pareto-hardware.png docs/img/pareto-hardware.png
	cp $(FIGURES)/compare/leaderboard.png docs/img/leaderboard.png
	cp $(FIGURES)/arm3/arm3.gif docs/img/arm3.gif
	cp $(FIGURES)/scara/task_error.png docs/img/scara-faults.png

# The committed figures are the ones the current code draws (run after make docs-figures).
docs-figures-check: docs-figures
	git diff --exit-code --stat -- $(DOCS_IMAGES) && test -z "$$(git status --porcelain -- docs/img)" \
	  || { echo "docs/img differs from what the code draws: commit the figures make docs-figures wrote"; exit 1; }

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
