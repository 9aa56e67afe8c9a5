# Set-up and the main jobs. `make demo` and `make test` each create the virtual environment on
# first use (pinned CPU torch first, then the package in editable mode) and reuse it afterwards.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
READY := $(VENV)/.ready
CACHE := .cache
# two test processes (pytest-xdist), each file's tests in one of them, so that a module's costly
# fixture (Dex-Net's 200 reference grasps, a trained tokenizer) is built once (about 18 min on a
# 2-core machine, set-up included)
PYTEST := $(BIN)/python -m pytest -n 2 --dist loadfile

.PHONY: setup demo test test-quick bench clean

$(READY): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -c constraints.txt torch==2.13.0
	$(BIN)/python -m pip install -q -c constraints.txt -e '.[test,bench]'
	@mkdir -p $(CACHE)
	$(BIN)/python -m pip download -q --no-deps --no-binary :all: -d $(CACHE) graspnetAPI==1.2.11
	touch $(READY)

setup: $(READY)

demo: $(READY)
	$(BIN)/advgrasp demo

test: $(READY)
	$(PYTEST)

test-quick: $(READY)
	$(PYTEST) -m "not slow"

bench: $(READY)
	$(BIN)/python benchmarks/run.py

clean:
	rm -rf $(VENV) $(CACHE) advgrasp-demo .pytest_cache
