# make test / make demo bootstrap .venv on first use (and again whenever pyproject.toml changes).
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: test test-all test-fast demo lint bench clean clean-cache

$(STAMP): pyproject.toml setup.py
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

# The unit tests on two workers (they are CPU-bound and independent), then the tests that start real
# processes one at a time (two of them at once would starve each other's 500 Hz loops on 2 cores).
# Both share one temporary folder, where the example models are learned once (tests/conftest.py).
test: lint
	@shared=$$(mktemp -d); trap 'rm -rf "$$shared"' EXIT; \
	  WARY_TEST_SHARED=$$shared $(PY) -m pytest -q -n 2 -m "not integration" --durations=10 && \
	  WARY_TEST_SHARED=$$shared $(PY) -m pytest -q -m integration --durations=15

# make test and the tests marked slow (tests/conftest.py)
test-all:
	WARY_SLOW_TESTS=1 $(MAKE) test

# everything but tests/integration (the tests that start real processes)
test-fast: lint
	$(PY) -m pytest -q -n 2 -m "not integration"

demo: $(STAMP)
	$(VENV)/bin/wary demo

# import-linter reads the package from disk; the installed layout (wary.controller = controller/, ...)
# is rebuilt from symlinks under .venv so that it sees wary.controller, wary.obstacle_classes, wary.sim.
LINT_ROOT := $(VENV)/lint-root
lint: $(STAMP)
	$(VENV)/bin/ruff check .
	mkdir -p $(LINT_ROOT)/wary
	ln -sfn $(CURDIR)/wary/__init__.py $(LINT_ROOT)/wary/__init__.py
	for p in controller obstacle_classes sim; do ln -sfn $(CURDIR)/$$p $(LINT_ROOT)/wary/$$p; done
	cd $(LINT_ROOT) && $(CURDIR)/$(VENV)/bin/lint-imports --no-cache $(CURDIR)/pyproject.toml

$(VENV)/.bench-installed: $(STAMP)
	$(PY) -m pip install --quiet -e '.[test,bench]'
	touch $@

bench: $(VENV)/.bench-installed
	$(PY) bench/mpc.py
	$(PY) bench/ioc.py
	$(PY) bench/lasa.py
	$(PY) bench/collision.py
	$(PY) bench/sim.py
	$(PY) bench/sim_catchup.py
	$(PY) bench/loop.py
	$(PY) bench/lag.py

clean:
	rm -rf $(VENV) .pytest_cache

# numba's disk cache is keyed on each function's own file: clear it after editing kernels it inlines.
clean-cache:
	find controller obstacle_classes sim -name '*.nb[ic]' -delete
