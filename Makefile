# Every target creates .venv when it is missing and installs the project into it.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp

# Tests run on 2 xdist workers (measured: this machine has 2 cores); XDIST= runs them serially.
XDIST ?= -n 2
PYTEST := $(BIN)/python -m pytest -q -p no:cacheprovider $(XDIST)
# Byte-compile once before the suite: it starts many Python processes, and where bytecode is not
# written (PYTHONDONTWRITEBYTECODE=1, as in many CI images) each would compile the 1.8 MB
# generated dialect again. Up to date, this is a no-op.
COMPILE := $(BIN)/python -m compileall -q companion sitl_mock tests
# `make test-long`: random hypothesis draws, 10x the examples, and longer fuzz runs
FUZZ_LONG ?= 2000

.PHONY: venv demo test test-quick test-long test-slow fuzz faults sortie lint format bench reproduce campaign campaign-short campaign-report clean

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,bench,campaign]'
	@touch $(STAMP)

venv: $(STAMP)

# DEMO_ARGS go to the demo (e.g. --quick, or --connect-base PORT); see companion/demo.py
# `make demo WATCH=1` also serves the live view (companion watch) and prints its URL
demo: $(STAMP)
	$(BIN)/python -m companion.demo $(if $(WATCH),--watch) $(DEMO_ARGS)

# ruff, the import contracts (layers, launchers, purity, no cycles; pyproject.toml) and mypy
lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/lint-imports
	$(BIN)/mypy

format: $(STAMP)
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

test: lint
	@$(COMPILE)
	$(PYTEST) --durations=15

test-quick: $(STAMP)
	@$(COMPILE)
	$(PYTEST) -m "not slow"

test-long: $(STAMP)
	@$(COMPILE)
	HYPOTHESIS_PROFILE=long FUZZ_EXAMPLES=$(FUZZ_LONG) $(PYTEST) --durations=15

# only the tests marked slow (the offline bundle install: needs this machine's package index
# to build the wheelhouse, never to install it; `make test-quick` leaves them out)
test-slow: $(STAMP)
	$(BIN)/python -m pytest -q -p no:cacheprovider -m slow

# the fuzz harness, long: 10^6 MAVLink messages into each of the mock, the swarm bus and the
# agent, and 20000 drawn files per loader (the suite runs a short, seeded version)
FUZZ_MESSAGES ?= 1000000
FUZZ_EXAMPLES ?= 20000
FUZZ_SEED ?= 0
FUZZ_AGENT_PER_TICK ?= 20
fuzz: $(STAMP)
	FUZZ_MESSAGES=$(FUZZ_MESSAGES) FUZZ_EXAMPLES=$(FUZZ_EXAMPLES) FUZZ_SEED=$(FUZZ_SEED) \
		FUZZ_AGENT_PER_TICK=$(FUZZ_AGENT_PER_TICK) \
		$(BIN)/python -m pytest -q -p no:cacheprovider -s -p no:logging \
		-o timeout=0 tests/fuzz

# issue 18: the six faulty flights of demo.yaml on the agent stack (make test flies three)
faults: $(STAMP)
	FAULT_FLIGHTS=all $(BIN)/python -m pytest -q -p no:cacheprovider $(XDIST) tests/faults

# issue 11: two sorties on the same (not restarted) mock vehicles, real CLIs over UDP (~2 min)
sortie: $(STAMP)
	$(BIN)/python -m pytest -q -p no:cacheprovider tests/sortie

bench: $(STAMP)
	$(BIN)/python -m bench; rc=$$?; $(BIN)/python -m bench.readme; exit $$rc

reproduce: $(STAMP)
	$(BIN)/python -m companion.sim.reproduce

# The 1000-scenario fault campaign, filter off then on (docs/campaign.md; its Cost section has
# measured per-scenario times: tens of minutes per campaign on 2 cores). Not part of `make test`.
# CAMPAIGN_ARGS=--scheduler tcp://HOST:8786 runs it on a Dask cluster instead of a LocalCluster.
CAMPAIGN_SPEC ?= campaigns/default.yaml
CAMPAIGN_OUT ?= runs/campaign
CAMPAIGN_ARGS ?=
campaign: $(STAMP)
	$(BIN)/companion campaign run $(CAMPAIGN_SPEC) --filter off --out $(CAMPAIGN_OUT)/filter-off $(CAMPAIGN_ARGS)
	$(BIN)/companion campaign run $(CAMPAIGN_SPEC) --filter on --out $(CAMPAIGN_OUT)/filter-on $(CAMPAIGN_ARGS)

# A few short scenarios on a LocalCluster (a minute or two), report into docs/campaign.md.
# The short campaign flies with the safety filter (SHORT_FILTER=off for the raw laws).
SHORT_FILTER ?= on
campaign-short: $(STAMP)
	$(BIN)/companion campaign run campaigns/short.yaml --filter $(SHORT_FILTER) --out docs/campaign/short $(CAMPAIGN_ARGS)
	$(BIN)/companion campaign report docs/campaign/short --docs docs/campaign.md

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .ruff_cache
