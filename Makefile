# HIMoS workspace.  `make demo` and `make test` bootstrap whatever is missing first.
SHELL := /bin/bash
VENV  := .venv
PY    := $(VENV)/bin/python
# Keep DDS discovery on this host (see himos_planning/ros_env.py).
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST

.PHONY: setup demo test lock clean

setup:
	@bash scripts/setup.sh

demo: setup
	@$(VENV)/bin/himos doctor
	@$(VENV)/bin/himos run --planner boustrophedon --map easy_01 --budget 2000 --seed 0 \
		--out out/demo/result.json --plot out/demo/mission.png --quiet

test: setup
	@bash scripts/run_tests.sh

# Re-resolve the pinned versions from requirements/*.txt into requirements/constraints.txt.
lock:
	@bash scripts/lock.sh

clean:
	rm -rf $(VENV) ros2_ws/build ros2_ws/log
