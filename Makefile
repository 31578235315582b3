# Two entry points that work on a fresh machine with only Python 3.11:
#   make all   set up .venv and run the whole pipeline (snakemake -c2)
#   make test  set up .venv and run the tests (pytest, then snakemake --lint)
#   make report  the browsable Snakemake report of the last run (results/report.zip)
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
CORES  ?= 2

.PHONY: all test install lint bench clean-results report study

all: install
	$(BIN)/snakemake -c$(CORES)
	@cat results/claims.md

report: install
	$(BIN)/snakemake -c$(CORES)
	$(BIN)/snakemake --report results/report.zip all $(if $(wildcard results/study/optimum.csv),study,)

study: install
	$(BIN)/snakemake study -c$(CORES)

test: install
	$(BIN)/pytest
	$(BIN)/snakemake --lint

install: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@

lint: install
	$(BIN)/snakemake --lint

bench: install
	for b in benchmarks/bench_*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

clean-results:
	find results -mindepth 1 ! -name README.md -delete
