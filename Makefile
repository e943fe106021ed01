# Quick start: `make demo` (the main job) and `make test` (the whole suite). Both create .venv
# if it is missing and install the package with its dependencies into it.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo test lint bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip

$(STAMP): $(BIN)/python setup.py package.xml
	$(BIN)/pip install --quiet -e '.[test,bench]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/search-planner inspect paper

test: $(STAMP)
	$(BIN)/ruff check search_planner msg_adapters test benchmarks
	$(BIN)/python -m pytest

lint: $(STAMP)
	$(BIN)/ruff check search_planner msg_adapters test benchmarks

bench: $(STAMP)
	$(BIN)/python -m benchmarks

clean:
	rm -rf $(VENV) build install log *.egg-info
