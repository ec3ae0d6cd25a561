# Two entry points: `make demo` and `make test`. Each creates .venv if missing.
# `make docs` builds the documentation site into docs/_build/html (installs the docs extra).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DOCS_STAMP := $(VENV)/.installed-docs

.PHONY: demo test test-slow bench docs clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/gelphase reproduce --scale demo -o results/demo

# The tests run on two worker processes (pytest-xdist): CI has two cores, and more workers than
# cores would only compete for them (several tests start a two-worker Dask cluster of their own,
# and the fault-injection tests time their kills). A fixed 2 rather than -n auto, which counts
# physical cores (1 on some two-vCPU machines). Override with `make test TEST_WORKERS=4`;
# TEST_WORKERS=0 runs serially in this process. --dist worksteal: each worker starts on one half
# of the collection in file order, so a module's expensive fixture is built once, as in a serial
# run, and a worker that runs out of tests takes the rest of the other's queue; the tests last
# from milliseconds to minutes, so stealing keeps both cores busy to the end.
TEST_WORKERS ?= 2
PYTEST_XDIST = -n $(TEST_WORKERS) --dist worksteal

test: $(STAMP)
	$(BIN)/python -m pytest -q $(PYTEST_XDIST)

test-slow: $(STAMP)
	$(BIN)/python -m pytest -q -m slow $(PYTEST_XDIST)

$(DOCS_STAMP): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[docs]"
	touch $(DOCS_STAMP)

# -E: read every page afresh, so that -W sees every warning, not only those of changed pages
docs: $(DOCS_STAMP)
	$(BIN)/python -m sphinx -W --keep-going -n -E -q -b html docs docs/_build/html
	@echo "documentation: docs/_build/html/index.html"

clean:
	rm -rf $(VENV) results build *.egg-info src/*.egg-info docs/_build docs/_generated \
		docs/api/generated
