# The two commands of the README: `make demo` (the main job) and `make test`.
# Both set everything up first (scripts/bootstrap.sh, idempotent).
SHELL := /bin/bash
VENV := .venv
BIN := $(VENV)/bin

# DDS discovery stays on loopback unless the caller chose a range.
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST

test-realtime: setup
	@$(BIN)/python -m pytest -m realtime $(PYTEST_ARGS)

.PHONY: setup demo test test-realtime test-docker bench bench-smoke lock clean

setup:
	@scripts/bootstrap.sh

demo: setup
	@$(BIN)/twokpi-demo

# The realtime tests alone, then the others on one pytest worker per core (scripts/test.sh).
test: setup
	@scripts/test.sh $(PYTEST_ARGS)

# The image built without a registry and the compose graph run (docker/README.md).
test-docker: setup
	@scripts/docker-test.sh $(PYTEST_ARGS)

bench: setup
	@$(BIN)/python bench/run_all.py

bench-smoke: setup
	@$(BIN)/python bench/run_all.py --smoke

lock:
	@scripts/lock.sh

clean:
	rm -rf $(VENV) build
