# HIMoS workspace.  `make demo` and `make test` bootstrap whatever is missing first.
SHELL := /bin/bash
VENV  := .venv
PY    := $(VENV)/bin/python
# Keep DDS discovery on this host (see himos_core/ros/env.py).
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST

.PHONY: setup demo test reference lock clean

setup:
	@bash scripts/setup.sh

# A HIMoS mission through the node graph (separate processes over DDS), recorded and drawn.
demo: setup
	@$(VENV)/bin/himos doctor
	@rm -rf out/demo
	@$(VENV)/bin/himos mission --planner himos --map hard_02 --budget 600 --seed 0 \
		--bag out/demo/bag --plot out/demo/mission.png

test: setup
	@bash scripts/run_tests.sh

# The committed compact-suite reference (docs/experiments.md, "Smoke-scale reference"): hours on 2 cores, resumable -
# rerunning continues where an interrupted run stopped.
reference: setup
	@$(VENV)/bin/himos bench --reference
	@$(VENV)/bin/himos report results/reference

# Re-resolve the pinned versions from requirements/*.txt into requirements/constraints.txt.
lock:
	@bash scripts/lock.sh

clean:
	rm -rf $(VENV) ros2_ws/build ros2_ws/log
