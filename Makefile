# arreg — two commands on a fresh machine:  make demo  |  make test
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: install demo test test-fast bench reliability lock egl screenshots clean help

help:
	@echo "make demo         run the main job on the simulated lab"
	@echo "make test         run the whole test suite"
	@echo "make test-fast    the quick subset for the edit-test loop (tests not marked slow)"
	@echo "make install      create .venv and install the pinned dependencies"
	@echo "make bench        run benchmarks/ and print ratios"
	@echo "make reliability  run the long reliability campaigns (10^6 fuzz cases, 100 kills)"
	@echo "make screenshots RUN=runs/demo  the run's report in headless Chromium, 900 and 1280 px wide"

$(STAMP): requirements.lock pyproject.toml setup.py
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info[:2] == (3, 11) else "arreg needs Python 3.11, found " + sys.version.split()[0])'
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet -r requirements.lock
	$(BIN)/pip install --quiet --no-deps --no-build-isolation -e .
	@touch $@

install: $(STAMP) egl

# Offscreen rendering needs Mesa's EGL; the board-print tests rasterise PDFs with poppler's
# pdftoppm. Install them when we can (root), else say what to run.
SYSTEM_PACKAGES := libegl1 libgl1-mesa-dri poppler-utils
egl:
	@if ! ldconfig -p | grep -q 'libEGL.so.1' || ! ls /usr/lib/*/dri/swrast_dri.so >/dev/null 2>&1 \
	    || ! command -v pdftoppm >/dev/null; then \
	  if [ "$$(id -u)" = 0 ]; then \
	    echo "installing $(SYSTEM_PACKAGES)"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(SYSTEM_PACKAGES) >/dev/null; \
	  else \
	    echo "system packages are missing: run  sudo apt-get install -y $(SYSTEM_PACKAGES)" >&2; exit 1; \
	  fi; \
	fi

demo: install
	OPENBLAS_NUM_THREADS=1 $(BIN)/arreg demo

# One BLAS thread (demo and tests): on 2 cores, threaded OpenBLAS turns small solves into waits
# (figures in benchmarks/RESULTS.md); the demo already runs its own process pool.
test: install
	OPENBLAS_NUM_THREADS=1 $(BIN)/python -m pytest

# Everything not marked slow (long campaigns, pty sessions, whole demos): the edit-test loop.
test-fast: install
	OPENBLAS_NUM_THREADS=1 $(BIN)/python -m pytest -m "not slow"

# The long reliability campaigns (README, Reliability): the same tests as make test, at full
# size; figures land in runs/reliability/figures.json and the README's reliability section.
reliability: install
	OPENBLAS_NUM_THREADS=1 ARREG_CAMPAIGN=full ARREG_FIGURES_DIR=runs/reliability $(BIN)/python -m pytest -m reliability --timeout 7200

# The report as a browser lays it out: RUN/screenshots/report-900.png and report-1280.png, whole
# pages, to look at for cut-off tables and unreadable plots. Needs Debian's chromium (installed
# when we are root, like egl's packages); not part of make test or CI (it takes a minute).
screenshots: $(STAMP)
	@test -n "$(RUN)" || { echo "usage: make screenshots RUN=runs/demo" >&2; exit 2; }
	@if ! command -v chromium >/dev/null; then \
	  if [ "$$(id -u)" = 0 ]; then \
	    echo "installing chromium"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; \
	  else \
	    echo "chromium is missing: run  sudo apt-get install -y chromium" >&2; exit 1; \
	  fi; \
	fi
	$(BIN)/python -m arreg.app.report.screenshots $(RUN)

bench: install
	$(BIN)/python -m benchmarks.run

lock:
	$(BIN)/pip freeze --all --exclude-editable | grep -v '^pip==' | sed '1i # Exact versions CI tested (pip freeze of .venv). Regenerate with: make lock' > requirements.lock

clean:
	rm -rf $(VENV) .pytest_cache
