# HIMoS workspace.  `make demo` and `make test` bootstrap whatever is missing first.
SHELL := /bin/bash
VENV  := .venv
PY    := $(VENV)/bin/python
# Keep DDS discovery on this host (see himos_core/ros/env.py).
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST

.PHONY: setup demo test test-quick reference lock clean

setup:
	@bash scripts/setup.sh

# A HIMoS mission through the node graph (separate processes over DDS), recorded and drawn.
demo: setup
	@$(VENV)/bin/himos doctor
	@rm -rf out/demo
	@$(VENV)/bin/himos mission --planner himos --map hard_02 --budget 600 --seed 0 \
		--bag out/demo/bag --plot out/demo/mission.png

# The whole suite, what CI runs (.ci/run): the tests not marked `ros` and the `ros` ones marked
# `lockstep`, then the other `ros` ones - real-time missions, wall-clock checks - alone; both runs must
# pass (scripts/run_tests.sh).  HIMOS_TEST_WORKERS (default auto: the idle cores, at most 2) spreads
# the first run over processes (pytest-xdist).  Times: docs/development.md.
test: setup
	@bash scripts/run_tests.sh

# The unit and short tests only, about 1 minute: -m "not ros and not slow" (pytest.ini's markers:
# `ros` needs the node graph over DDS, `slow` takes more than a few seconds).  Before a commit;
# `make test` before a merge.  Extra pytest arguments: bash scripts/run_tests.sh --quick -k WORD
test-quick: setup
	@bash scripts/run_tests.sh --quick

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
