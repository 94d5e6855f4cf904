# The two commands of the README. Both set up everything they need on a fresh machine.
#   make demo   installs into .venv, generates a building into out/ and validates it
#   make test   installs into .venv (with the test extras) and runs the test suite
#   make test-fast   the suite without the tests marked slow: the everyday edit-test loop
#   make lint   ruff's lint and format check over the whole tree, and mypy over the installed
#               package (run by .ci/run)
VENV ?= .venv
PROMPT ?= a three-storey red brick townhouse with a gable roof and two balconies
SOURCES := pyproject.toml $(shell find bb_usd model schemas_usd asset_prims -type f -not -name '*.pyc' 2>/dev/null)

.PHONY: demo test test-fast lint install clean

demo: $(VENV)/.installed
	$(VENV)/bin/bb-usd generate "$(PROMPT)" --out out --seed 0
	$(VENV)/bin/bb-usd validate out

test: $(VENV)/.installed
	$(VENV)/bin/python tests/interop_env.py
	$(VENV)/bin/pytest

test-fast: $(VENV)/.installed
	$(VENV)/bin/pytest -m "not slow"

lint: $(VENV)/.installed
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	# from inside the venv, so that mypy reads the installed bb_usd (with bb_usd.model), not ./bb_usd
	cd $(VENV) && bin/mypy --config-file ../pyproject.toml -p bb_usd

install: $(VENV)/.installed

# A real (non-editable) install: what users get from `pip install .`.
$(VENV)/.installed: $(SOURCES)
	test -x $(VENV)/bin/python || python3 -m venv $(VENV)
	$(VENV)/bin/pip install --quiet --disable-pip-version-check ".[test]"
	touch $@

clean:
	rm -rf $(VENV) build *.egg-info out
