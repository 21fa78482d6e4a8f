# make demo: set up .venv and run the default scenario headless (report and rerun recording in
# out/demo/).
# make test: ruff (lint and format) and the test suite.
# make firmware: the C firmware (firmware/build/ballbot.hex) and its simavr harness.
# make bookworm-check: the robot-side tests in .venv-bookworm, pinned to Debian bookworm's
# numpy 1.24 and OpenCV 4.6 (deploy/bookworm-constraints.txt); not part of make test, .ci/run
# runs it after make test, on two workers.
# make armhf-check: the robot runtime on Debian bookworm armhf under qemu-arm-static (a cached
# root, the tests, two replays, robot check); slow (tens of minutes), run by hand.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test setup lint bench clean bookworm-check armhf-check

include firmware/firmware.mk

demo: setup
	$(BIN)/ballbot sim run scenarios/default.toml --report out/demo/report.json \
		--rrd out/demo/default.rrd

# The suite on TEST_WORKERS processes (pytest-xdist), a test file to each: 2 for these 2-core
# machines; TEST_WORKERS=0 runs it in this one process.
TEST_WORKERS ?= 2
test: setup lint
	$(BIN)/python -m pytest -n $(TEST_WORKERS) --dist loadfile

lint: setup
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

bench: setup
	$(BIN)/python benchmarks/sim_speed.py --json out/bench/sim_speed.json
	$(BIN)/python benchmarks/serial_link.py --json out/bench/serial_link.json
	$(BIN)/python benchmarks/perception.py --json out/bench/perception.json
	$(BIN)/python benchmarks/localization.py --json out/bench/localization.json
	$(BIN)/python benchmarks/planning.py --json out/bench/planning.json
	$(BIN)/python benchmarks/tracking.py --json out/bench/tracking.json
	$(BIN)/python benchmarks/obstacles.py --json out/bench/obstacles.json
	$(BIN)/python benchmarks/sweep.py --json out/bench/sweep.json
	$(BIN)/python benchmarks/ball_boy.py --json out/bench/ball_boy.json --quick
	$(BIN)/python benchmarks/robot_runtime.py --json out/bench/robot_runtime.json

bookworm-check:
	scripts/bookworm_check.sh

armhf-check: setup
	HOST_PYTHON=$(BIN)/python scripts/armhf_check.sh

setup: $(STAMP)
	@scripts/ensure_egl.sh

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e '.[sim,viz,dev,scale]'
	@touch $@

clean:
	rm -rf out .pytest_cache .ruff_cache .hypothesis firmware/build
