# Every target sets up .venv first (idempotent), so a fresh clone needs nothing else.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup demo test bench lint schema clean

setup: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev,robots,hpp,bench]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/python -m taskc.demo specs/panda_pick_place.yaml --out out/demo

test: $(STAMP) lint
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/python -m pytest -q -m slow
	$(BIN)/python benchmarks/run_all.py

lint: $(STAMP)
	$(BIN)/ruff check taskc tests benchmarks

schema: $(STAMP)
	$(BIN)/taskc schema

clean:
	rm -rf out .pytest_cache
