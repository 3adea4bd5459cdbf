# Two entry points: `make run` (the default sweep with figures) and `make test`
# (every test; `make test-quick` leaves out the simulations, `make lint` checks
# style: ruff on the Python, snakefmt on the Snakemake files, and builds the
# documentation strictly; `make docs` serves the documentation locally).
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: run test test-quick slurm-test lint docs setup benchmark regress reference clean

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

# pyproject.toml adds -rs --strict-markers: every skip is listed with its reason, and the
# summary line counts them ("N passed, M skipped")
test: $(STAMP)
	$(BIN)/python -m pytest -q tests

# the tests that run no simulation (marks slow, mpi and slurm, see pyproject.toml)
test-quick: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow and not mpi and not slurm" tests

# the workflow on a single-node Slurm cluster of this machine (tools/slurm-up: root and
# apt; the tests skip without them), brought up and torn down by the tests
slurm-test: $(STAMP)
	$(BIN)/python -m pytest -q -rs -m slurm tests/test_slurm.py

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

# compare results/thresholds.csv with tests/reference (config regression); runs the sweep if
# needed; then the coarse sweep of every case type against its reference (as make test does)
regress: $(STAMP)
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/snakemake --cores 2 regress
	$(BIN)/python -m pytest -q -m slow tests/test_regression.py -k coarse_sweep

# Regenerate the references on purpose: make reference MSG="why", on a committed tree
# (results/ aside), so that the code version names the code that computed them. The
# default sweep is rerun and the coarse sweep computed; both tables are compared with
# the references they replace, and the changelog beside them gains an entry: date, code
# version, MSG and every threshold that moved beyond its tolerance, old → new
# (tests/regression_support.py, lce_core.analysis.regression.update_reference).
reference: $(STAMP)
	@test -n "$$MSG" || { echo 'make reference needs a reason: make reference MSG="why"' >&2; exit 2; }
	@$(BIN)/python tests/regression_support.py --require-clean
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/snakemake --cores 2 --forcerun simulate
	$(BIN)/python tests/regression_support.py --update-references "$$MSG"

clean:
	rm -rf results .snakemake
