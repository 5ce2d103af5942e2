# aerotri — one command each: `make demo`, `make test`. Both set up what they need on a fresh
# Debian 12 machine (Debian packages for QGIS 3.22, a venv from Debian's python3).
SHELL := /bin/bash
VENV := .venv
PY := $(VENV)/bin/python
SYSPY := /usr/bin/python3
export PROJ_DATA ?= /usr/share/proj
export QT_QPA_PLATFORM ?= offscreen
export PYTHONDONTWRITEBYTECODE := 1
BUILD := build
PLUGIN_DIR := $(BUILD)/aerotri
SAMPLE := resources/sample/project.toml
# the core's tests need no Qt and no QGIS: keep those pytest plugins out of them
CORE_PYTEST := $(PY) -m pytest -q -p no:pytest_qgis -p no:pytest-qt tests/core

.PHONY: setup demo test test-core test-latest test-plugin lint package bench sample clean

setup: $(VENV)/.ready

$(VENV)/.ready: requirements-dev.txt scripts/install-system.sh
	./scripts/install-system.sh
	[ -x $(PY) ] || $(SYSPY) -m venv --system-site-packages $(VENV)
	$(PY) -m pip install -q --disable-pip-version-check -r requirements-dev.txt
	touch $@

demo: setup
	$(PY) -m aerotri_core run $(SAMPLE) --out out
	@echo "outputs in out/: $$(ls out | tr '\n' ' ')"

test: setup package
	$(CORE_PYTEST)
	$(MAKE) --no-print-directory test-plugin
	$(MAKE) --no-print-directory test-latest

test-core: setup
	$(CORE_PYTEST)

# the core must also work with current numpy/scipy/pyproj from PyPI
LATEST := .venv-latest
$(LATEST)/.ready: requirements-latest.txt
	[ -x $(LATEST)/bin/python ] || $(SYSPY) -m venv $(LATEST)
	$(LATEST)/bin/python -m pip install -q --disable-pip-version-check --upgrade -r requirements-latest.txt
	touch $@

test-latest: setup $(LATEST)/.ready
	$(LATEST)/bin/python -c "import numpy, scipy, pyproj; print('current PyPI: numpy', numpy.__version__, \
	  'scipy', scipy.__version__, 'pyproj', pyproj.__version__)"
	$(LATEST)/bin/python -m pytest -q -p no:cacheprovider tests/core

test-plugin: setup package
	xvfb-run -a -s "-screen 0 1600x1000x24" $(PY) -m pytest -q -p no:cacheprovider tests/plugin

lint: setup
	$(PY) -m ruff check aerotri_core plugin tests

package: setup
	rm -rf $(PLUGIN_DIR) $(BUILD)/aerotri.zip
	mkdir -p $(PLUGIN_DIR)
	cp metadata.txt $(PLUGIN_DIR)/
	cp -r plugin/. $(PLUGIN_DIR)/
	cp -r aerotri_core $(PLUGIN_DIR)/aerotri_core
	cp -r resources $(PLUGIN_DIR)/resources
	find $(PLUGIN_DIR) -name __pycache__ -prune -exec rm -rf {} +
	cd $(BUILD) && $(SYSPY) -c "import shutil; shutil.make_archive('aerotri', 'zip', '.', 'aerotri')"
	@echo "plugin in $(PLUGIN_DIR) and $(BUILD)/aerotri.zip"

# make bench BENCH_ARGS=--big: also the 10 000-photo block (many minutes); BENCH_ARGS=--quick: a smoke run
bench: setup
	$(PY) -m bench.run $(BENCH_ARGS)

sample: setup
	$(PY) -m aerotri_core simulate --out resources/sample --preset sample

clean:
	rm -rf $(BUILD) out .pytest_cache
