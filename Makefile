# The README's commands. `make demo` and `make test` do all the set-up on a fresh machine:
# a libLLVM >= 16 for Dr.Jit (installed with apt-get when root), a virtual environment and
# shadelab in editable mode. `make demo` installs only what rendering needs; `make test` adds
# every extra, the test tools and Chromium for the explorer's browser tests. The set-up
# scripts that install system packages live in tools/, outside the runtime package.
PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin

.PHONY: setup setup-test demo test test-fast bench bench-full report scenes docs clean

setup: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	$(PYTHON) tools/install_llvm.py
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e .
	touch $@

setup-test: $(VENV)/.installed-test

$(VENV)/.installed-test: $(VENV)/.installed
	$(PYTHON) tools/install_chromium.py
	$(BIN)/pip install -q -e '.[test]'
	touch $@

demo: setup
	$(BIN)/shadelab render

# The suite runs on every core, a test file per worker (module fixtures: one browser, one
# Dask cluster per file): 18 min on one core of these 2, about 13 on both.
test: setup-test
	$(BIN)/python -m pytest -q -n auto --dist loadfile

test-fast: setup-test
	$(BIN)/python -m pytest -q -n auto --dist loadfile -m "not slow"

# Quick versions of every benchmark, written to out/bench/<topic> so that the committed
# full-run results in benchmarks/results/ stay as measured. `make bench-full` replaces them.
bench: setup-test
	for b in benchmarks/bench_*.py; do t=$$(basename $$b .py); \
	  $(BIN)/python $$b --quick --out out/bench/$${t#bench_} || exit 1; done

bench-full: setup-test
	for b in benchmarks/bench_*.py; do $(BIN)/python $$b || exit 1; done

report: setup-test
	$(BIN)/shadelab report -o report

scenes: setup
	$(BIN)/shadelab scenes

# The site (docs/site) into docs/_build/html, warnings as errors; tests/core/test_docs.py
# runs the same build, so `make test` checks it too.
docs: setup-test
	$(BIN)/python -m sphinx -b html -W --keep-going -q docs/site docs/_build/html

clean:
	rm -rf out docs/_build $(VENV) *.egg-info
