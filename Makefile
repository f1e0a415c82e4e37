# Entry points for developers and CI. `make test` builds the environment on first use.

VENV ?= .venv
PYTHON ?= python3
STAMP := $(VENV)/.installed
PYTEST_ARGS ?=

.PHONY: venv test clean

venv: $(STAMP)

# Re-run only when the pins or the package definition change; a second `make test` installs nothing.
$(STAMP): requirements.txt setup.py setup.cfg
	test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install -r requirements.txt
	$(VENV)/bin/python -m pip install --no-deps --no-build-isolation -e .
	touch $@

test: $(STAMP)
	$(VENV)/bin/python -m pytest -q test $(PYTEST_ARGS)

# Later targets (demo, train-default, bench) join here with the code they run.

# Removes build outputs; keeps the venv (rm -rf $(VENV) to rebuild it).
clean:
	rm -rf build install log .pytest_cache .hypothesis *.egg-info
	find . -path ./$(VENV) -prune -o -name __pycache__ -type d -exec rm -rf {} +
