# The two commands a newcomer types: `make run` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
COMPILED := $(VENV)/.compiled
KERNELS := stack/compiled.py stack/planning/collision.py stack/planning/tree.py \
	stack/planning/postprocess.py stack/perception/occupancy.py stack/perception/edges.py

.PHONY: run test lint bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[test,cluster]"
	touch $(STAMP)

# The kernels again whenever their source changes (a stale build is never used: see
# stack/compiled.py).
$(COMPILED): $(STAMP) $(KERNELS)
	$(BIN)/python -m arena.precompile
	touch $(COMPILED)

run: $(COMPILED)
	$(BIN)/arena run four_robots

test: $(COMPILED)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy
	$(BIN)/python -m pytest -q

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

bench: $(COMPILED)
	$(BIN)/python -m pip install --quiet -e ".[test,cluster,bench]"
	for b in bench/bench_*.py; do $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) runs .pytest_cache stack/_aot_kernels.*
