# Two entry points: `make run` (the default sweep with figures) and `make test`
# (every test; `make test-quick` leaves out the simulations, `make lint` checks
# style: ruff on the Python, snakefmt on the Snakemake files, and builds the
# documentation strictly; `make docs` serves the documentation locally).
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: run test test-quick lint docs setup benchmark regress reference clean

setup: $(STAMP)

$(STAMP): pyproject.toml
	@PY=$$(tools/find-python) || exit 1; \
	  echo "using $$PY"; \
	  [ -x $(BIN)/python ] || $$PY -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/snakemake --cores 2

test: $(STAMP)
	$(BIN)/python -m pytest -q tests

# the tests that run no simulation (marks slow and mpi, see pyproject.toml)
test-quick: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow and not mpi" tests

# every check runs, and the target fails if any failed
lint: $(STAMP)
	@status=0; \
	echo "ruff check ."; $(BIN)/ruff check . || status=1; \
	echo "ruff format --check ."; $(BIN)/ruff format --check . || status=1; \
	echo "snakefmt --check Snakefile workflow/"; $(BIN)/snakefmt --check Snakefile workflow/ || status=1; \
	echo "mkdocs build --strict"; $(BIN)/mkdocs build --strict --quiet || status=1; \
	exit $$status

# the documentation (mkdocs.yml, docs/) at http://127.0.0.1:8000, rebuilt on every change;
# `make lint` builds it into results/site
docs: $(STAMP)
	$(BIN)/mkdocs serve

benchmark: $(STAMP)
	$(BIN)/python benchmarks/bench_cases.py

# compare results/thresholds.csv with tests/reference (config regression); runs the sweep if needed
regress: $(STAMP)
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/snakemake --cores 2 regress

# Regenerate the references on purpose: make reference MSG="why". The default
# sweep's table and the quick coarse table are rewritten and the changelog
# beside them gains a line: date, code version (recipes are expanded before
# they run, so git describe sees the tree that computed the tables) and MSG.
reference: $(STAMP)
	@test -n "$$MSG" || { echo 'make reference needs a reason: make reference MSG="why"' >&2; exit 2; }
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/snakemake --cores 2
	cp results/thresholds.csv tests/reference/thresholds.csv
	$(BIN)/python tests/regression_support.py --write
	printf -- '- %s, %s: %s\n' "$$(date +%F)" "$(shell git describe --always --dirty)" "$$MSG" >> tests/reference/CHANGELOG.md

clean:
	rm -rf results .snakemake
