# Both entry points create .venv on first use and install the project into it.
# With the newest Python >= 3.11 on PATH: python3.13, python3.12, python3.11, then python3 (every
# dependency, numba >= 0.61 included, has wheels for 3.11-3.13). Each is run, not only looked up: a
# pyenv shim exists for every installed version but fails unless that version is selected.
# make PYTHON=/path/to/python uses that one instead.
PYTHON_CANDIDATES := python3.13 python3.12 python3.11 python3
PYTHON ?= $(firstword $(foreach p,$(PYTHON_CANDIDATES),$(shell $(p) -c 'import sys; sys.exit(sys.version_info < (3, 11))' >/dev/null 2>&1 && echo $(p))))
NO_PYTHON := no Python >= 3.11 on PATH (tried $(PYTHON_CANDIDATES)): install one, or run make PYTHON=/path/to/python
VENV := .venv
BIN := $(VENV)/bin
STAMP_RUN := $(VENV)/.installed-run
STAMP_TEST := $(VENV)/.installed-test
# The real ArduSub SITL, for the tests that fly it beside uvsitl (they skip, saying why, without it).
ARDUSUB_BIN ?= $(abspath $(wildcard ../shared/ardupilot/ardusub))
export ARDUSUB_BIN

.PHONY: run test bench parity clean

$(BIN)/python:
	$(if $(PYTHON),,$(error $(NO_PYTHON)))$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP_RUN): pyproject.toml | $(BIN)/python
	$(BIN)/pip install --quiet -e .
	touch $@

$(STAMP_TEST): pyproject.toml | $(BIN)/python
	$(BIN)/pip install --quiet -e '.[test]'
	touch $@ $(STAMP_RUN)

run: $(STAMP_RUN)
	$(BIN)/python -m gcs_tools.simulator.demo

# The suite on TEST_WORKERS processes (pytest-xdist), a test file to each at a time so that a module's shared SITL
# starts once, in the order tests/conftest.py gives them (the long modules first). Many tests wait on a vehicle's
# clock (a paced SITL, the real ArduSub in lockstep) rather than compute, so a third worker fills the two cores'
# idle time: a fresh clone's pytest 324 s against 356 s on two.
# Bytecode is written (PYTHONDONTWRITEBYTECODE emptied, for the suite alone): it starts hundreds of interpreters,
# each of which would otherwise compile the project's sources again (~0.1 s of CPU apiece), and each worker
# would rewrite and compile every test module (its collection 8.7 s of CPU instead of 3.5 s).
TEST_WORKERS ?= 3
test: $(STAMP_TEST)
	PYTHONDONTWRITEBYTECODE= $(BIN)/python -m pytest -n $(TEST_WORKERS) --dist loadfile --no-loadscope-reorder

bench: $(STAMP_TEST)
	$(BIN)/python -m bench

# The dialogue against the real ArduSub, then docs/sitl.md's parity table (and docs/parity.json) from its run.
parity: $(STAMP_TEST)
	$(BIN)/python -m pytest tests/conformance/test_ardusub_parity.py -q
	$(BIN)/python -m tests.support.parity_table --update out/parity.json

clean:
	rm -rf $(VENV) out build *.egg-info
