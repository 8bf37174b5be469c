# Every target bootstraps .venv from a bare python3 if it is missing.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.uavobs-installed
# the demo needs the package alone; the other targets also the test and dask extras
DEMO_STAMP := $(VENV)/.uavobs-demo-installed

.PHONY: demo test bench reproduce lint typecheck clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test,dask]"
	touch $(STAMP) $(DEMO_STAMP)

$(DEMO_STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e .
	touch $(DEMO_STAMP)

demo: $(DEMO_STAMP)
	$(BIN)/uavobs simulate --model moo1 --algorithm ncmowoa --seed 0 --out out/demo
	$(BIN)/uavobs map --process-std 3,5,7 --out out/demo

test: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow"

bench: $(STAMP)
	$(BIN)/python benchmarks/run_all.py

reproduce: $(STAMP)
	$(BIN)/uavobs reproduce --seeds 10 --out out/reproduce
	$(BIN)/python -m pytest -q -m slow

lint: $(STAMP)
	$(BIN)/ruff check . && $(BIN)/ruff format --check .

# the settings are pyproject.toml's [tool.mypy]; mypy is no test requirement, so it is
# installed here on first use
typecheck: $(STAMP)
	$(BIN)/python -m pip install --quiet "mypy>=1.10"
	$(BIN)/python -m mypy

clean:
	rm -rf out/ .pytest_cache
