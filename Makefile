# Quick start: `make demo` runs the thesis decks end to end, `make test` runs the tests.
# Both bootstrap .venv with what they need; only python3 must exist.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test test-all bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	mkdir -p demo
	cd demo && ../$(VENV)/bin/trubal run --quiet ../inputs/compaction.dat ../inputs/triaxial.dat ../inputs/triaxial-long.dat
	$(PY) -m trubal.summary demo/compaction.history.csv demo/triaxial-long.history.csv

test: $(STAMP)
	$(PY) -m pytest -q

test-all: $(STAMP)
	$(PY) -m pytest -q -m ''

bench: $(STAMP)
	$(PY) -m bench

clean:
	rm -rf demo .pytest_cache
