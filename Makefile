# Two entry points: `make run` (the default sweep with figures) and `make test`.
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: run test setup benchmark reference clean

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

benchmark: $(STAMP)
	$(BIN)/python benchmarks/bench_cases.py

reference: $(STAMP)
	$(BIN)/python -m lce_core.regression --write

clean:
	rm -rf results .snakemake
