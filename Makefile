# fusion_nav: `make demo` runs the main job, `make test` the whole test suite.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.fusion_nav-installed
# Simulations never talk to the network unless the caller says otherwise.
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST

.PHONY: venv test lint demo bench campaign mutation clean

venv: $(STAMP)

$(STAMP): setup.py setup.cfg requirements.txt requirements-dev.txt
	@$(PYTHON) -c 'import sys; assert sys.version_info >= (3, 11), "fusion_nav needs Python 3.11 or 3.12"'
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r requirements-dev.txt
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation -e .
	touch $(STAMP)

# the suite on PYTEST_JOBS processes (pytest-xdist; each ROS test holds its own ROS_DOMAIN_ID),
# then the tests marked serial alone
PYTEST_JOBS ?= 2

test: venv lint
	$(BIN)/python -m pytest -n $(PYTEST_JOBS) --dist worksteal -m 'not serial'
	$(BIN)/python -m pytest -m serial

# ament's flake8 conventions (line length 99, single quotes, sorted imports), with ruff
lint: venv
	$(BIN)/python -m ruff check --no-cache fusion_nav scripts test

# mutation testing of the algorithm modules (long: not part of make test), then the seeded bugs
mutation: venv
	rm -rf mutants
	$(BIN)/python scripts/mutation.py $(ARGS)
	$(BIN)/python scripts/seeded_bugs.py

demo: venv
	$(BIN)/python scripts/demo.py

bench: venv
	$(BIN)/python scripts/bench_planners.py
	$(BIN)/python scripts/bench_dwa.py
	$(BIN)/python scripts/bench_ros.py
	$(BIN)/python scripts/bench_record.py

# seeded scenarios on every map, one table; e.g. make campaign ARGS='--runs 12 --moving 0'
campaign: venv
	$(BIN)/python scripts/campaign.py $(ARGS)

clean:
	rm -rf $(VENV) build install log *.egg-info
