# Every target creates .venv when it is missing and installs the project into it.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp

.PHONY: venv demo test test-slow fuzz sortie lint format bench reproduce campaign campaign-short campaign-report clean

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,bench]'
	@touch $(STAMP)

venv: $(STAMP)

# `make demo WATCH=1` also serves the live view (companion watch) and prints its URL
demo: $(STAMP)
	$(BIN)/python -m companion.demo $(if $(WATCH),--watch)

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

format: $(STAMP)
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

test: lint
	$(BIN)/python -m pytest -q -p no:cacheprovider

# the tests marked slow (the offline bundle install: needs this machine's package index to
# build the wheelhouse, never to install it)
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
# SHORT_FILTER=on once the safety filter is in the build (a build without it refuses 'on').
SHORT_FILTER ?= off
campaign-short: $(STAMP)
	$(BIN)/companion campaign run campaigns/short.yaml --filter $(SHORT_FILTER) --out docs/campaign/short $(CAMPAIGN_ARGS)
	$(BIN)/companion campaign report docs/campaign/short --docs docs/campaign.md

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .ruff_cache
