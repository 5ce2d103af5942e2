# aerotri — two commands do the whole set-up on a fresh Debian 12 machine: `make demo` and
# `make test`. They install the Debian packages (QGIS 3.22, GDAL, OpenCV: scripts/install-system.sh)
# and a venv from Debian's python3 (the only one that imports qgis) with the rest from PyPI.
#
# `make lint`, `make test-core` and `make package` need no apt step: lint and test-core use venvs
# made from the first python3 on PATH with everything from PyPI (.venv-tools, .venv-core), and
# package only copies files.
SHELL := /bin/bash
VENV := .venv
PY := $(VENV)/bin/python
SYSPY := /usr/bin/python3
BOOTPY ?= python3
export QT_QPA_PLATFORM ?= offscreen
export PYTHONDONTWRITEBYTECODE := 1
BUILD := build
PLUGIN_DIR := $(BUILD)/aerotri
SAMPLE := resources/sample/project.toml
# the core's tests need no Qt and no QGIS: keep those pytest plugins out of them
NOQT := -p no:pytest_qgis -p no:pytest-qt

.PHONY: setup system demo test test-core test-full-core test-latest test-plugin lint package bench sample sample-scans \
	desktop-session clean

# --- the full set-up (apt + the QGIS venv) -------------------------------------------------
setup: $(VENV)/.ready

system:
	./scripts/install-system.sh

$(VENV)/.ready: requirements-dev.txt scripts/install-system.sh pyproject.toml
	./scripts/install-system.sh
	[ -x $(PY) ] || $(SYSPY) -m venv --system-site-packages $(VENV)
	$(PY) -m pip install -q --disable-pip-version-check -r requirements-dev.txt
	$(PY) -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation -e .
	touch $@

demo: setup
	$(VENV)/bin/aerotri run $(SAMPLE) --out out
	@echo "outputs in out/: $$(ls out | tr '\n' ' ')"

test: setup package
	$(PY) -m pytest -q $(NOQT) tests/core tests/session
	$(MAKE) --no-print-directory test-plugin
	$(MAKE) --no-print-directory test-latest

test-full-core: setup
	$(PY) -m pytest -q $(NOQT) tests/core tests/session

test-plugin: setup package
	xvfb-run -a -s "-screen 0 1600x1000x24" $(PY) -m pytest -q -p no:cacheprovider tests/plugin

# --- no apt step -----------------------------------------------------------------------------
# the core from PyPI only: `pip install .` into a plain venv (tests needing GDAL or QGIS skip)
CORE := .venv-core
$(CORE)/.ready: requirements-core-test.txt pyproject.toml
	[ -x $(CORE)/bin/python ] || $(BOOTPY) -m venv $(CORE)
	$(CORE)/bin/python -m pip install -q --disable-pip-version-check -r requirements-core-test.txt
	$(CORE)/bin/python -m pip install -q --disable-pip-version-check -e .
	touch $@

test-core: $(CORE)/.ready
	$(CORE)/bin/python -m pytest -q tests/core

# the core (the source tree) against current numpy/scipy/pyproj from PyPI
LATEST := .venv-latest
$(LATEST)/.ready: requirements-latest.txt
	[ -x $(LATEST)/bin/python ] || $(BOOTPY) -m venv $(LATEST)
	$(LATEST)/bin/python -m pip install -q --disable-pip-version-check --upgrade -r requirements-latest.txt
	touch $@

test-latest: $(LATEST)/.ready
	$(LATEST)/bin/python -c "import numpy, scipy, pyproj; print('current PyPI: numpy', numpy.__version__, \
	  'scipy', scipy.__version__, 'pyproj', pyproj.__version__)"
	$(LATEST)/bin/python -m pytest -q -p no:cacheprovider -m "not slow" tests/core

TOOLS := .venv-tools
$(TOOLS)/.ready: requirements-lint.txt
	[ -x $(TOOLS)/bin/python ] || $(BOOTPY) -m venv $(TOOLS)
	$(TOOLS)/bin/python -m pip install -q --disable-pip-version-check -r requirements-lint.txt
	touch $@

lint: $(TOOLS)/.ready
	$(TOOLS)/bin/ruff check aerotri_core plugin tests scripts bench
	$(TOOLS)/bin/python scripts/check_layers.py
	$(TOOLS)/bin/mypy

package:
	rm -rf $(PLUGIN_DIR) $(BUILD)/aerotri.zip
	mkdir -p $(PLUGIN_DIR)
	cp metadata.txt LICENSE $(PLUGIN_DIR)/
	cp -r plugin/. $(PLUGIN_DIR)/
	cp -r aerotri_core $(PLUGIN_DIR)/aerotri_core
	cp -r resources $(PLUGIN_DIR)/resources
	find $(PLUGIN_DIR) \( -name __pycache__ -o -name '*.pyc' -o -name '.git*' \) -prune -exec rm -rf {} +
	cd $(BUILD) && $(BOOTPY) -c "import shutil; shutil.make_archive('aerotri', 'zip', '.', 'aerotri')"
	@echo "plugin in $(PLUGIN_DIR) and $(BUILD)/aerotri.zip"

# make bench BENCH_ARGS=--big: also the 10 000-photo block (many minutes); BENCH_ARGS=--quick: a smoke run
bench: setup
	$(PY) -m bench.run $(BENCH_ARGS)

sample: setup
	$(VENV)/bin/aerotri simulate --out resources/sample --preset sample

# resources/sample_scans: a scans-first project (scans, certificate, flight index, survey, DEM; no table)
sample-scans: setup
	PYTHONPATH=. $(PY) scripts/make_scans_sample.py

# the whole operator's session in the real desktop, driven by X events (Xvfb, openbox, xdotool: apt);
# screenshots and session.md in DESKTOP_OUT. Minutes long: not part of `make test`.
DESKTOP_OUT ?= /tmp/desktop/session
desktop-session: package
	$(SYSPY) tests/desktop/session.py --out $(DESKTOP_OUT)

clean:
	rm -rf $(BUILD) out .pytest_cache *.egg-info
