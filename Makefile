# ris_twin: the two commands are `make demo` and `make test` (see README.md).
SHELL := /bin/bash
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
# DDS never leaves this host; a fixed domain for make targets (tests pick their own).
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export ROS_DOMAIN_ID ?= 42
export RMW_IMPLEMENTATION ?= rmw_fastrtps_cpp
export MPLBACKEND := Agg
OUT ?= out

.PHONY: venv test demo bench clean contract verteq2

venv: $(STAMP)

$(STAMP): requirements.txt setup.py
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -r requirements.txt
	$(PY) -m pip install -q --no-deps -e .
	touch $(STAMP)

test: $(STAMP)
	$(PY) -m pytest -q tests

demo: $(STAMP)
	$(VENV)/bin/ris-twin demo --out $(OUT)

bench: $(STAMP)
	$(PY) bench/run.py

# Regenerate the shipped VERTEQ-II-like record (byte-identical for the same seed) and its figure.
verteq2: $(STAMP)
	$(PY) tools/make_verteq2.py --seed 2 --out ris_twin/data/verteq2_like.csv --plot docs/img/verteq2_spectrum.png

contract: $(STAMP)
	python3 ../shared/checks/contract.py

clean:
	rm -rf $(OUT) .pytest_cache
