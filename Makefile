# Two commands for a fresh machine: `make run` (the studio on its default scene) and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: run test bench setup chromium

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

test: setup chromium
	$(BIN)/python -m pytest -q

bench: setup
	$(BIN)/aerial-pnp bench
