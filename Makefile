PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test bench lint report clean engine

# the venv, the dependencies and the render engine (C++17), built once; tools/install.py
# checks for a compiler first and prints the build's progress
$(STAMP): pyproject.toml CMakeLists.txt
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --disable-pip-version-check --upgrade pip
	$(PY) tools/install.py $(BIN)/python --extras test
	touch $(STAMP)

# after an edit under src/sharecast/engine/csrc: recompile the changed translation units
engine: $(STAMP)
	$(PY) tools/install.py $(BIN)/python --engine-only

demo: $(STAMP)
	$(BIN)/sharecast demo --out demo-output

test: $(STAMP)
	$(BIN)/ruff check src tests benchmarks tools
	$(BIN)/ruff format --check src tests benchmarks tools
	$(BIN)/mypy
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/python -m pip install -q -e '.[test,bench]'
	$(BIN)/python benchmarks/run_all.py

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks tools
	$(BIN)/ruff format --check src tests benchmarks tools
	$(BIN)/mypy

report: $(STAMP)
	$(BIN)/python -m pip install -q -e '.[test,bench]'
	$(BIN)/sharecast evaluate --out report

clean:
	rm -rf $(VENV) demo-output report build *.egg-info
