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

# ROS 2 from PyPI wheels (no apt ROS): docs/ros.md, "Installing ROS 2 from PyPI"
ROS_WHEELS := ros-rclpy ros-rmw-fastrtps-cpp ros-std-msgs ros-geometry-msgs ros-nav-msgs ros-std-srvs \
              ros-diagnostic-msgs ros-lifecycle-msgs ros-visualization-msgs
# Isolated, quickly discovering DDS for the demo: localhost only, its own domain.
ROS_ENV := ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=$${ROS_DOMAIN_ID:-77} \
           FASTDDS_DEFAULT_PROFILES_FILE=$(CURDIR)/config/fastdds_fast_discovery.xml

$(STAMP): $(BIN)/python setup.py package.xml
	$(BIN)/pip install --quiet $(ROS_WHEELS)
	$(BIN)/pip install --quiet -e '.[test,bench]'
	$(BIN)/python -m search_planner.planning.compile_kernels  # kernels compiled ahead of time; numba's cache; packaged scenarios validated
	touch $(STAMP)

demo: $(STAMP)
	$(ROS_ENV) $(BIN)/bringup --ros-args -p scenario:=paper -p figure:=out/mission.png

test: $(STAMP)
	$(BIN)/ruff check search_planner msg_adapters test benchmarks launch
	SEARCH_PLANNER_REQUIRE_ROS=1 $(BIN)/python -m pytest

lint: $(STAMP)
	$(BIN)/ruff check search_planner msg_adapters test benchmarks launch

bench: $(STAMP)
	$(BIN)/python -m benchmarks

results: $(STAMP)
	$(BIN)/python -m search_planner.evaluation.results_page --trials 10000 --jobs 2 --out docs

clean:
	rm -rf $(VENV) build install log *.egg-info
