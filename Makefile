# Set-up and entry points. `make run` and `make test` each create the virtual
# environment on first use, install the pinned dependencies, then do their job.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
# Every version installed here is pinned in requirements/constraints.txt.
PIP    := $(BIN)/pip install --disable-pip-version-check -q -c requirements/constraints.txt

.PHONY: run test docs lint format bench check-kernels install clean

install: $(STAMP)

$(STAMP): pyproject.toml requirements/constraints.txt
	$(PYTHON) -m venv $(VENV)
	# torch first, pinned to the CPU build: an unpinned torch pulls a CUDA build of several GB.
	$(PIP) torch==2.13.0
	$(PIP) -e ".[dev,render,tune,distributed,deploy,docs]"
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/furuta compare --quick

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	# The API reference site, strictly (a broken reference or a missing docstring fails).
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --quiet
	# The packages' layers (pyproject.toml's [tool.importlinter]), function-level imports included.
	$(BIN)/lint-imports
	# Static types of every package (pyproject.toml's [tool.mypy]; no baseline of known errors).
	$(BIN)/mypy
	# In a loopback-only network namespace where one can be made (benchmarks/loopback.py);
	# the Ray tests make their own anyway, or skip saying why.
	$(BIN)/python -m benchmarks.loopback --if-possible $(BIN)/pytest -n 2 --dist loadfile -q

# The API reference site (mkdocs.yml, docs/site/) in build/site/; a warning fails it.
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

lint: $(STAMP)
	$(BIN)/ruff check --fix .
	$(BIN)/ruff format .

bench: $(STAMP)
	$(BIN)/furuta bench

# A developer check, not part of `make test` or CI: the numerical tests, `furuta reproduce`
# and every design once per OpenBLAS kernel this CPU runs (benchmarks/check_kernels.py).
check-kernels: $(STAMP)
	$(BIN)/python -m benchmarks.check_kernels

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .import_linter_cache .mypy_cache
