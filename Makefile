# rmgeco: every target sets up what it needs (a .venv with pinned installs).
# constraints.txt pins every transitive version; pyproject.toml holds the supported ranges.
# --no-compile: Python compiles a module when it is first imported, not every module of every
# dependency at install (the install took 75 s with, 33 s without, here on 2026-12-24); what
# it compiles is written once under the venv (PYTHONPYCACHEPREFIX below).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
EXTRAS_STAMP := $(VENV)/.extras
export XLA_FLAGS ?= --xla_force_host_platform_device_count=2
# Python writes the bytecode of what it imports, once, where every later process reads it
# (a process importing jax, torch and the rest compiles about 15 s of source without it), even
# where the environment says PYTHONDONTWRITEBYTECODE; it goes under the venv, not the sources.
export PYTHONDONTWRITEBYTECODE :=
export PYTHONPYCACHEPREFIX := $(CURDIR)/$(VENV)/pycache

.PHONY: install extras demo test test-minutes lint bench clean

install: $(STAMP)

# Every optional extra on top (.ci/run installs them): the cross-checks against PyG, SB3 and
# umap run instead of being skipped. torch is the CPU build, pinned in constraints.txt.
extras: $(EXTRAS_STAMP)

$(EXTRAS_STAMP): $(STAMP)
	$(BIN)/pip install --quiet --no-compile -c constraints.txt -e ".[dev,sb3-pyg,umap]"
	touch $(EXTRAS_STAMP)

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet --no-compile -c constraints.txt -e ".[dev]"
	touch $(STAMP)

# The paper's Fig. 3 in its quick form (minutes), then its plots.
demo: $(STAMP)
	$(BIN)/rmgeco reproduce fig3 --quick --out runs/fig3-quick --resume
	$(BIN)/rmgeco plot runs/fig3-quick
	@echo "pictures: runs/fig3-quick/plots/ (curves.png, metrics.png); table: runs/fig3-quick/summary.md"

# Tests share one XLA compilation cache, apart from the user's (tests/conftest.py); loadgroup
# keeps the tests that use the reference study (xdist_group "tiny_study": the Ray ones and the
# killed local study) on one worker, so they share it and one local Ray cluster. Line
# coverage of the package is reported at the end, with the slowest tests.
test: $(STAMP)
	RMGECO_XLA_CACHE=$(CURDIR)/.pytest_cache/xla $(BIN)/pytest -q -n 2 --dist loadgroup \
		-m "not minutes" --cov=rmgeco --cov-report=term:skip-covered --durations=15

# The learning runs of minutes that make test leaves out (the SB3 example learning Office t1).
test-minutes: $(EXTRAS_STAMP)
	$(BIN)/pytest -q -m minutes

lint: $(STAMP)
	$(BIN)/ruff check rmgeco tests benchmarks examples
	$(BIN)/ruff format --check rmgeco tests benchmarks examples
	$(BIN)/mypy rmgeco
	$(BIN)/lint-imports

bench: $(STAMP)
	$(BIN)/rmgeco bench env
	$(BIN)/rmgeco bench train

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
