# Quick start (README): `make repro` regenerates every result, `make test` runs the tests.
# Both create the virtual environment and install everything on first use.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install browser repro test

install: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	# torch pinned to 2.13.0 in the same resolve: its CPU wheel (2.13.0+cpu, on this disk) sorts above
	# PyPI's 2.13.0, which is a multi-GB CUDA build. The venv's own pip suffices (no self-upgrade).
	# pip byte-compiles in one process; compileall writes the same .pyc files on every core (as pip,
	# a file that does not compile is left for Python to read as source: not an install error).
	$(BIN)/python -m pip install --quiet --no-compile torch==2.13.0 -e '.[test]'
	$(BIN)/python -m compileall -q -j 0 $(VENV)/lib >/dev/null || true
	touch $(STAMP)

# Debian's Chromium for the report's browser test (tests/test_report_browser.py skips without it); needs root.
browser:
	command -v chromium >/dev/null || (apt-get update && apt-get install -y chromium)

repro: $(STAMP)
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/python -m posereg repro

test: $(STAMP)
	$(BIN)/ruff check src stages tests bench
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/python -m pytest -q
