# Every target creates .venv when it is missing and installs the project into it.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp

.PHONY: venv demo test test-slow fuzz lint format bench reproduce clean

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,bench]'
	@touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(BIN)/python -m companion.demo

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

bench: $(STAMP)
	$(BIN)/python -m bench

reproduce: $(STAMP)
	$(BIN)/python -m companion.sim.reproduce

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .ruff_cache
