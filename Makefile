# Two commands on a fresh machine: `make demo` and `make test` (each sets up .venv first).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DOCS_STAMP := $(VENV)/.installed-docs
LINTED := $(wildcard src tests benchmarks examples docs)

.PHONY: demo test lint format paper bench docs clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

# The docs extra (Sphinx, numpydoc, sphinx-gallery, ...) on top of dev, once per pyproject change.
$(DOCS_STAMP): $(STAMP) pyproject.toml
	$(BIN)/python -m pip install --quiet -e '.[dev,docs]'
	touch $(DOCS_STAMP)

demo: $(STAMP)
	$(BIN)/casteljau demo

test: $(STAMP) lint
	$(BIN)/python -m pytest

lint: $(STAMP)
	$(BIN)/ruff check $(LINTED)
	$(BIN)/ruff format --check $(LINTED)

format: $(STAMP)
	$(BIN)/ruff format $(LINTED)
	$(BIN)/ruff check --fix $(LINTED)

paper: $(STAMP)
	$(BIN)/casteljau paper

bench: $(STAMP)
	$(BIN)/python benchmarks/objective.py
	$(BIN)/python benchmarks/solvers.py
	$(BIN)/python benchmarks/large_fit.py
	$(BIN)/python benchmarks/peers.py
	$(BIN)/python benchmarks/scaling.py
	$(BIN)/python benchmarks/gradient_samples.py

# The site, into docs/_build/html: warnings are errors, and the gallery's examples run.
docs: $(DOCS_STAMP)
	$(BIN)/sphinx-build -W --keep-going -b html -d docs/_build/doctrees docs docs/_build/html

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache *.egg-info
	rm -rf docs/_build docs/_generated docs/generated docs/gallery docs/sg_execution_times.rst
