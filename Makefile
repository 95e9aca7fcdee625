# rmgeco: every target sets up what it needs (a .venv with pinned installs).
# constraints.txt pins every transitive version; pyproject.toml holds the supported ranges.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export XLA_FLAGS ?= --xla_force_host_platform_device_count=2

.PHONY: install demo test lint bench clean

install: $(STAMP)

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -c constraints.txt -e ".[dev]"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/rmgeco demo

test: $(STAMP)
	$(BIN)/pytest -q -n 2

lint: $(STAMP)
	$(BIN)/ruff check rmgeco tests benchmarks
	$(BIN)/ruff format --check rmgeco tests benchmarks
	$(BIN)/mypy rmgeco

bench: $(STAMP)
	$(BIN)/rmgeco bench env

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
