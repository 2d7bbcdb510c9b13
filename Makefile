# Two commands for a fresh machine: `make run` (the studio on its default scene) and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: run test lint bench setup chromium

$(BIN)/.installed: pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $@

setup: $(BIN)/.installed

chromium:
	@bash scripts/ensure-chromium.sh

run: setup
	$(BIN)/aerial-pnp studio

# lint and types first (about 40 s on a fresh clone): pyflakes, pycodestyle at 100 columns, import
# order; mypy strict on the planning library, the defaults on the studio
lint: setup
	$(BIN)/ruff check planner_core studio tests scripts scripts/fuzz
	$(BIN)/mypy --strict -p planner_core
	$(BIN)/mypy -p studio

test: setup chromium lint
	$(BIN)/python -m pytest -q

bench: setup
	$(BIN)/aerial-pnp bench
