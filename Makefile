# legdet: every target makes its own virtual environment on first use.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp
OUT ?= out/reproduce

.PHONY: install test lint typecheck unit test-pythons reproduce bench model clean

$(STAMP): pyproject.toml
	$(PYTHON) -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11) and "legdet needs Python 3.11")'
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[all,dev]'
	$(BIN)/python -m pip install --quiet --no-deps $$($(BIN)/python -c 'import tomllib; print(" ".join(tomllib.load(open("pyproject.toml", "rb"))["tool"]["legdet"]["no-deps"]))')
	touch $(STAMP)

install: $(STAMP)

lint: $(STAMP)
	$(BIN)/ruff check src tests
	$(BIN)/ruff format --check src tests

typecheck: $(STAMP)
	$(BIN)/mypy

unit: $(STAMP)
	$(BIN)/pytest -q

# The runtime's tests on Python 3.10, 3.12 and 3.13 too (ROS 2 Humble, Jazzy), each in its own
# small venv (.venv-pyX.Y, made once per pyproject.toml): .ci/test-pythons says how.
test-pythons:
	.ci/test-pythons

test: lint typecheck unit test-pythons

reproduce: $(STAMP)
	$(BIN)/legdet reproduce --out $(OUT)

model: $(STAMP)
	$(BIN)/legdet default-model --out src/legdet/models/default.legdet.onnx
	$(BIN)/legdet default-model --simulator --out src/legdet/models/simulator.legdet.onnx

bench: $(STAMP)
	$(BIN)/legdet bench core --json
	$(BIN)/legdet bench sim --json
	$(BIN)/legdet bench detect --json
	$(BIN)/legdet bench autolabel --json
	$(BIN)/legdet bench startup --json

clean:
	rm -rf $(VENV) .venv-py3.* out .mypy_cache .ruff_cache .pytest_cache
