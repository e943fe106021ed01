# Quick start: `make demo` (the main job) and `make test` (the whole suite). Both create .venv
# if it is missing and install the package with its dependencies into it.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo test lint bench results clean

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

results: $(STAMP)
	$(BIN)/python -m search_planner.results_page --trials 10000 --jobs 2 --out docs

clean:
	rm -rf $(VENV) build install log *.egg-info
