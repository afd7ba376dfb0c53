# Each target bootstraps .venv on a fresh machine, then does its job.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: run test bench fmu clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test]'
	touch $(STAMP)

run: $(STAMP)
	$(VENV)/bin/cosim build-fmu
	$(VENV)/bin/cosim run $(SCENARIO)

test: $(STAMP)
	$(VENV)/bin/cosim build-fmu
	$(PY) -m pytest -q -n 2

bench: $(STAMP)
	$(VENV)/bin/cosim build-fmu
	@for b in benchmarks/*.py; do echo "== $$b"; $(PY) $$b || exit 1; done

fmu: $(STAMP)
	$(VENV)/bin/cosim build-fmu

clean:
	rm -rf fmu/build runs .pytest_cache
