# Two entry points that work on a fresh machine with only Python 3.11:
#   make all   set up .venv and run the whole pipeline (snakemake -c2)
#   make test  set up .venv and run the tests (ruff lint and format check, pytest, snakemake --lint)
#   make test-fast  the unit tests only (pytest -m "not integration"), in an existing .venv
#   make report  the browsable Snakemake report of the last run (results/report.zip)
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
CORES  ?= 2

.PHONY: all test test-fast install install-unpinned lock lint bench clean-results report study

all: install
	$(BIN)/snakemake -c$(CORES)
	@cat results/claims.md

report: install
	$(BIN)/snakemake -c$(CORES)
	$(BIN)/snakemake --report results/report.zip all $(if $(wildcard results/study/optimum.csv),study,)

study: install
	$(BIN)/snakemake study -c$(CORES)

test: install
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/pytest
	$(BIN)/snakemake --lint

# the unit tests only (no Snakemake runs): the loop while editing
test-fast:
	$(BIN)/pytest -m "not integration"

# install: the locked versions of requirements.lock (every package pinned),
# then nonred itself without dependencies. PINNED=0 (or `make
# install-unpinned`) installs the newest releases allowed by pyproject.toml
# instead. Both include the extras the tests need: test, uvdata (pyuvdata,
# for `snakemake export`) and slurm (the SLURM executor plugin). The marker
# $(VENV)/.installed records which of the two was installed.
PINNED ?= 1
EXTRAS := test,uvdata,slurm
LOCK_CMD := uv pip compile pyproject.toml --extra test --extra uvdata --extra slurm \
	--python-version 3.11 --python-platform x86_64-unknown-linux-gnu -o requirements.lock

install: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml requirements.lock
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
ifeq ($(PINNED),0)
	$(BIN)/python -m pip install --quiet -e '.[$(EXTRAS)]'
	echo unpinned > $@
else
	$(BIN)/python -m pip install --quiet -r requirements.lock
	$(BIN)/python -m pip install --quiet --no-deps -e .
	echo pinned > $@
endif

install-unpinned:
	rm -f $(VENV)/.installed
	$(MAKE) install PINNED=0

# Regenerate requirements.lock (after a change of the dependencies in pyproject.toml).
lock:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet uv
	$(BIN)/$(LOCK_CMD)

lint: install
	$(BIN)/snakemake --lint

# every benchmark; each writes benchmarks/results/<name>.json, then the table of docs/performance.md is regenerated
bench: install
	for b in benchmarks/bench_*.py; do echo "== $$b"; OPENBLAS_NUM_THREADS=1 $(BIN)/python $$b || exit 1; done
	$(BIN)/python -m nonred.report.docs performance

clean-results:
	find results -mindepth 1 ! -name README.md -delete
