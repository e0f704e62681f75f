# Two commands matter: `make demo` and `make test`. Both create .venv when it is missing.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install demo test test-fast test-soak test-faults test-dune test-campaign soak-faults bench lint clean

install: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/auv run --report out/report.json --plot out/map.png
	@echo "report: out/report.json   map: out/map.png"

# Two test processes: a whole mission spends half its wall time waiting on the bus's hops, so
# a second process fills the other core (each test has its own ports and files).
test: $(STAMP)
	$(BIN)/python -m pytest -n 2 --dist worksteal

# The unit tests alone: every pure piece, no bus, no process; on both cores, and with the
# expensive property tests drawing a quarter of their examples (tests/helpers/budget.py).
test-fast: $(STAMP)
	$(BIN)/python -m pytest -m unit -n 2 --dist worksteal --hypothesis-profile=fast

# Long runs on a loaded host (CPU hogs started by the tests themselves); .ci/run runs them.
test-soak: $(STAMP)
	$(BIN)/python -m pytest -m soak

# `auv campaign` on real Dask clusters (issue 26): a local one, one started separately, Ctrl-C,
# a lost worker, a hung mission; .ci/run runs them.
test-campaign: $(STAMP)
	$(BIN)/python -m pytest -m campaign -n 2

# Whole missions with one fault each (issue 13's table), on a real router: .ci/run runs them.
test-faults: $(STAMP)
	$(BIN)/python -m pytest -m faults

# Whole missions flown by LSTS DUNE's simulated LAUV (issue 15), in real time: DUNE is built
# first, once, into ~/.cache/auv/dune (minutes); each mission runs in its own private network
# namespace, so the two run side by side. .ci/run runs it.
DUNE_STAMP := $(VENV)/.installed-dune

$(DUNE_STAMP): $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[dev,dune]'
	touch $(DUNE_STAMP)

test-dune: $(DUNE_STAMP)
	$(BIN)/python -c 'from dune_frontseat.dune import binary; print("DUNE:", binary())'
	$(BIN)/python -m pytest -m dune -n 2

# Ten small missions back to back, each with one fault at a random moment (bench/soak.py).
soak-faults: $(STAMP)
	$(BIN)/python bench/soak.py

BENCH_STAMP := $(VENV)/.installed-bench

$(BENCH_STAMP): $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[dev,bench]'
	touch $(BENCH_STAMP)

# Open3D (bench/detector.py) also needs Debian's libusb-1.0-0.
bench: $(BENCH_STAMP)
	$(BIN)/python bench/bus.py
	$(BIN)/python bench/frontseat.py
	$(BIN)/python bench/detector.py
	$(BIN)/python bench/planner.py
	$(BIN)/python bench/mission.py
	$(BIN)/python bench/scoring.py

lint: $(STAMP)
	$(BIN)/ruff check .

clean:
	rm -rf $(VENV) out .pytest_cache
