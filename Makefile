# The README's commands. `make demo` and `make test` do all the set-up on a fresh machine:
# a libLLVM >= 16 for Dr.Jit (installed with apt-get when root), a virtual environment,
# and shadelab installed in editable mode with its test extras.
PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin

.PHONY: setup demo test test-fast bench bench-full report scenes docs clean

setup: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	$(PYTHON) shadelab/llvm.py
	$(PYTHON) shadelab/explore/chromium.py
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[test]'
	touch $@

demo: setup
	$(BIN)/shadelab render

test: setup
	$(BIN)/python -m pytest -q

test-fast: setup
	$(BIN)/python -m pytest -q -m "not slow"

# Quick versions of every benchmark, written to out/bench/<topic> so that the committed
# full-run results in benchmarks/results/ stay as measured. `make bench-full` replaces them.
bench: setup
	for b in benchmarks/bench_*.py; do t=$$(basename $$b .py); \
	  $(BIN)/python $$b --quick --out out/bench/$${t#bench_} || exit 1; done

bench-full: setup
	for b in benchmarks/bench_*.py; do $(BIN)/python $$b || exit 1; done

report: setup
	$(BIN)/shadelab report -o report

scenes: setup
	$(BIN)/shadelab scenes

# The site (docs/site) into docs/_build/html, warnings as errors; tests/core/test_docs.py
# runs the same build, so `make test` checks it too.
docs: setup
	$(BIN)/python -m sphinx -b html -W --keep-going -q docs/site docs/_build/html

clean:
	rm -rf out docs/_build $(VENV) *.egg-info
