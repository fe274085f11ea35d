# mdlc: `make run` sets everything up and simulates an example; `make test` runs every test.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
MDLC   := $(VENV)/bin/mdlc
OUT    ?= out

.PHONY: setup run test test-python test-runtime bench bench-quick golden docs compliance msl fuzz clean

setup: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	@command -v gcc >/dev/null 2>&1 || (apt-get update -qq && apt-get install -y -qq gcc make)
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test]'
	touch $@

run: setup
	@mkdir -p $(OUT)
	$(MDLC) simulate examples/Electrical/RLC.mdl --output $(OUT)/RLC.csv
	$(MDLC) plot $(OUT)/RLC.csv C.v L.i -o $(OUT)/RLC.png
	@echo "result: $(OUT)/RLC.csv   plot: $(OUT)/RLC.png"

test: setup test-python

test-python:
	$(PY) -m pytest -q tests

test-runtime:
	$(MAKE) -C runtime test BUILD=$(CURDIR)/build/runtime

# the scalable models, the peers (installed into ~/.cache/mdlc-bench on first
# use), speed against reference integrators: writes docs/benchmarks.md
bench: setup
	$(PY) bench/run.py
	$(PY) tests/bench/bench_stiff.py
	$(PY) tests/bench/bench_accuracy.py

bench-quick: setup
	$(PY) bench/run.py --quick --out $(OUT)/benchmarks-quick.md

golden: setup
	$(PY) tests/golden/regenerate.py

# docs/stdlib.md from the stdlib sources (a test checks that it is current)
docs: setup
	$(PY) -m mdlc.stdlib_reference docs/stdlib.md

# the Modelica compliance suite (../shared/modelica-compliance) and the MSL
# examples (../shared/msl): write docs/compliance.md and docs/msl.md, and add
# what is newly right to the ratchets that `make test` checks
compliance: setup
	$(PY) tests/compliance/run.py --update

msl: setup
	$(PY) tests/msl/run.py --update

# the front end's mutation fuzzer, long: 100 000 inputs (make test runs 300)
fuzz: setup
	$(PY) tests/fuzz/fuzz.py -n 100000 --keep $(OUT)/fuzz --report $(OUT)/fuzz.txt

clean:
	rm -rf build $(OUT) .pytest_cache
