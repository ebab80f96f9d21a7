# Two entry points (README quick start): `make paper` and `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
CORES  ?= 2
RUN    ?= default

.PHONY: paper test test-fast smoke lint lock bench clean

# The environment is rebuilt when the lock or the package metadata changes.
$(VENV)/.installed: requirements.lock pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r requirements.lock
	$(BIN)/python -m pip install --quiet --no-deps -e .
	touch $@

# The DAG (workflow/profiles/default: cores, per-rule resources, progress), then
# Snakemake's HTML report beside results/$(RUN)/report.md.
SNAKEMAKE := $(BIN)/snakemake --configfile config.yaml --config run=$(RUN)

paper: $(VENV)/.installed
	$(SNAKEMAKE) --workflow-profile workflow/profiles/default --cores $(CORES)
	$(SNAKEMAKE) --report results/$(RUN)/report.html

test: $(VENV)/.installed
	$(BIN)/python -m pytest

# The quick suite: no Snakemake, PostgreSQL, numba kernels, console-script subprocesses
# or slow tests (under a minute). `make test` runs them all.
test-fast: $(VENV)/.installed
	$(BIN)/python -m pytest -m "not dag and not postgres and not numba and not cli and not slow"

# The small config of the tests (results/smoke/), in well under a minute.
smoke: $(VENV)/.installed
	$(BIN)/snakemake --configfile config.yaml tests/smoke.yaml --workflow-profile workflow/profiles/default --cores $(CORES)

lint: $(VENV)/.installed
	$(BIN)/snakemake --lint
	$(BIN)/snakefmt --check Snakefile workflow/rules

bench: $(VENV)/.installed
	$(BIN)/python benchmarks/bench_map.py
	$(BIN)/python benchmarks/bench_jacobian.py
	$(BIN)/python benchmarks/bench_fixed_point.py
	$(BIN)/python benchmarks/bench_sensitivity.py
	$(BIN)/python benchmarks/bench_matsuoka.py

# Re-pin after changing dependencies in pyproject.toml.
lock:
	rm -rf /tmp/bbstudy-lock && $(PYTHON) -m venv /tmp/bbstudy-lock
	/tmp/bbstudy-lock/bin/pip install --quiet --upgrade pip
	/tmp/bbstudy-lock/bin/pip install --quiet -e ".[test,cluster,dev]"
	/tmp/bbstudy-lock/bin/pip freeze --exclude-editable | sed '1i # Pinned versions of every package in .venv. Regenerate with `make lock`.' > requirements.lock

clean:
	rm -rf results/*/ .snakemake
