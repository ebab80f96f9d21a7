# Two entry points (README quick start): `make paper` and `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
CORES  ?= 2
RUN    ?= default
CONFIG ?= config.yaml

.PHONY: paper calibrate test test-fast smoke lint docs lock bench bench-rebuild clean clean-cache

# The environment: the runtime lock for `make paper`, the development lock beside it
# for the tests; each is rebuilt when its lock or the package metadata changes. Every
# file is checked against the lock's hashes (pip --require-hashes).
$(VENV)/.installed: requirements/runtime.txt pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet --require-hashes -r requirements/runtime.txt
	$(BIN)/python -m pip install --quiet --no-deps -e .
	touch $@

$(VENV)/.installed-dev: $(VENV)/.installed requirements/dev.txt
	$(BIN)/python -m pip install --quiet --require-hashes -r requirements/runtime.txt -r requirements/dev.txt
	touch $@

# make's variables reach the commands as data: each one shell word, never expanded by make
# ($(value ...); and unexported, as make expands what it puts in a recipe's environment)
# nor by the shell (single quotes). bbstudy.workflow.make_targets splits SET as the shell
# splits words and runs nothing in it.
unexport RUN CONFIG SET CORES
define newline


endef
as_data = '$(subst $(newline), ,$(subst ','\'',$(value $(1))))'

# The DAG (workflow/profiles/default: cores, per-rule resources, progress), then
# Snakemake's HTML report beside results/$(RUN)/report.md. First the config files are
# checked (one line on a bad one; Snakemake reads them before the Snakefile's own check)
# and a lock left by a killed run is removed (bbstudy.workflow.snakemake_lock), so a plain
# rerun after a kill just goes on.
# SET: more config values for paper, calibrate and smoke, in Snakemake's --config syntax,
# quoted as the shell needs: make paper RUN=tc20 SET="impact='{contact_time: 0.02}'"
SET ?=
TARGET = $(BIN)/python -m bbstudy.workflow.make_targets --config=$(call as_data,CONFIG) \
	--run=$(call as_data,RUN) --set=$(call as_data,SET) --cores=$(call as_data,CORES)

paper: $(VENV)/.installed
	$(TARGET) paper

# The Matsuoka calibration search (MODEL 8, rule matsuoka_calibration) for $(CONFIG):
# writes results/$(RUN)/matsuoka/calibrated_values.yaml, the values to adopt (with the
# physics fingerprint they hold) into the config. `make paper` only checks the
# configured values, and runs the search itself only when their physics is stale.
calibrate: $(VENV)/.installed
	$(TARGET) calibrate

# On $(CORES) workers (pytest-xdist): the tests that share the smoke DAG, and those of
# PostgreSQL, each keep to one worker (tests/conftest.py).
test: $(VENV)/.installed-dev
	$(BIN)/python -m pytest -n $(call as_data,CORES) --dist loadgroup

# The quick suite: no Snakemake, PostgreSQL, numba kernels, console-script subprocesses,
# docs build or slow tests (under a minute). `make test` runs them all.
test-fast: $(VENV)/.installed-dev
	$(BIN)/python -m pytest -m "not dag and not postgres and not numba and not cli and not slow and not docs"

# The small config of the tests (config.yaml and tests/smoke.yaml, results/smoke/), in
# well under a minute.
smoke: $(VENV)/.installed
	$(TARGET) smoke

# The Snakefile and its rules; ruff over the trees of tests/test_style.py; the layer
# contracts (tests/test_layers.py); the static types (tests/test_types.py). Each reads its
# configuration from pyproject.toml.
lint: $(VENV)/.installed-dev
	$(BIN)/snakemake --lint
	$(BIN)/snakefmt --check Snakefile workflow/rules
	$(BIN)/ruff check src tests benchmarks workflow/scripts docs
	$(BIN)/ruff format --check src tests benchmarks workflow/scripts docs
	$(BIN)/lint-imports
	$(BIN)/mypy

# The documentation site (docs/conf.py) under results/docs/, warnings as errors; its
# gallery (docs/examples/) runs at every build. tests/test_docs.py runs the same build.
DOCS_BUILD := $(BIN)/sphinx-build -W --keep-going -q -b html -d results/docs/.doctrees docs results/docs

docs: $(VENV)/.installed-dev
	$(DOCS_BUILD)

# A full rebuild in a scratch copy, cold and warm caches: docs/speed.md's stage table, then the
# import time of every rule's job.
bench-rebuild: $(VENV)/.installed
	$(BIN)/python benchmarks/rebuild.py --cores $(call as_data,CORES)

bench: $(VENV)/.installed
	$(BIN)/python benchmarks/bench_map.py
	$(BIN)/python benchmarks/bench_jacobian.py
	$(BIN)/python benchmarks/bench_fixed_point.py
	$(BIN)/python benchmarks/bench_sensitivity.py
	$(BIN)/python benchmarks/bench_matsuoka.py

# Re-pin after changing dependencies in pyproject.toml: the runtime lock (the package and
# its cluster extra), then the test, docs and dev extras under its pins (requirements/split.py
# keeps in dev.txt only what runtime.txt lacks). Existing pins are kept; delete a line
# to upgrade that package.
LOCKTOOL := /tmp/bbstudy-lock/bin/pip-compile --quiet --generate-hashes --allow-unsafe \
	--strip-extras --no-emit-index-url --no-emit-find-links

lock:
	rm -rf /tmp/bbstudy-lock && $(PYTHON) -m venv /tmp/bbstudy-lock
	/tmp/bbstudy-lock/bin/pip install --quiet pip-tools==7.5.1
	$(LOCKTOOL) --extra cluster -o requirements/runtime.txt pyproject.toml
	cp requirements/runtime.txt /tmp/bbstudy-lock/full.txt
	cat requirements/dev.txt >> /tmp/bbstudy-lock/full.txt
	$(LOCKTOOL) --extra cluster --extra test --extra docs --extra dev -c requirements/runtime.txt \
		-o /tmp/bbstudy-lock/full.txt pyproject.toml
	$(PYTHON) requirements/split.py requirements/runtime.txt /tmp/bbstudy-lock/full.txt requirements/dev.txt

clean:
	rm -rf results/*/ .snakemake

# numba's cache of the DAG keeps a folder per fingerprint of the kernels' sources
# (bbstudy.io.paths.numba_cache_dir): earlier ones pile up as the sources change. This
# removes them all; the next run compiles the kernels once.
clean-cache:
	rm -rf results/cache/numba
