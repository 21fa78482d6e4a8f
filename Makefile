# make demo: set up .venv and run the default scenario headless (report and rerun recording in
# out/demo/).
# make test: ruff (lint and format) and the test suite.
# make firmware: the C firmware (firmware/build/ballbot.hex) and its simavr harness.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test setup lint bench clean

include firmware/firmware.mk

demo: setup
	$(BIN)/ballbot sim run scenarios/default.toml --report out/demo/report.json \
		--rrd out/demo/default.rrd

test: setup lint
	$(BIN)/python -m pytest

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

setup: $(STAMP)
	@scripts/ensure_egl.sh

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e '.[sim,viz,dev,scale]'
	@touch $@

clean:
	rm -rf out .pytest_cache .ruff_cache .hypothesis firmware/build
