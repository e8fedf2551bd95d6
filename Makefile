# The README's two commands: `make demo` and `make test`. Both set up whatever is
# missing first (venv with pinned wheels, colcon build), and only when an input changed.
SHELL := /bin/bash
VENV_STAMP  := .venv/.nermo-installed
BUILD_STAMP := ros_ws/install/.nermo-built
WS_SOURCES  := $(shell find ros_ws/src -type f -not -path '*/__pycache__/*' -not -name '*.pyc' 2>/dev/null)
WITH_ENV    := source scripts/env.sh &&
PYTEST_ARGS ?=

.PHONY: setup test demo clean bench help
help:
	@echo "make demo   - run the whole stack for one episode (sets up on first use)"
	@echo "make test   - run the test suite (sets up on first use)"
	@echo "make setup  - only set up (.venv + colcon build of ros_ws)"
	@echo "make bench  - run the benchmarks (prints ratios against baselines)"
	@echo "make clean  - remove build outputs (keeps .venv)"

$(VENV_STAMP): requirements/python.txt requirements/ros-jazzy-wheels.txt scripts/setup.sh
	scripts/setup.sh venv

$(BUILD_STAMP): $(VENV_STAMP) $(WS_SOURCES)
	flock /tmp/nermo-colcon-build.lock scripts/setup.sh build

setup: $(BUILD_STAMP)

test: setup
	$(WITH_ENV) python -m pytest $(PYTEST_ARGS)

demo: setup
	./nermo demo

bench: setup
	./nermo bench

clean:
	rm -rf ros_ws/build ros_ws/install ros_ws/log
