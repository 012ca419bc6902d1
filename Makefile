# Two entry points (see README "Quick start"): `make sim` and `make test`.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
OUT    ?= out/mission
FUZZ_BUDGET ?= 1000000

.PHONY: setup sim test bench fuzz clean

$(STAMP): pyproject.toml
	@echo "make: setting up $(VENV) from pyproject.toml (once, about 2.5 min), then the target runs"
	@test -n "$(PYTHON)" || { echo "error: no python3.11 or python3 on PATH (set PYTHON=/path/to/python3.11)"; exit 1; }
	@$(PYTHON) -c "import sys; sys.exit(sys.version_info < (3, 11))" || { echo "error: $(PYTHON) is older than Python 3.11"; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet -e '.[test]'
	$(BIN)/pip install --quiet --no-deps $$($(BIN)/python -c "import tomllib; print(' '.join(tomllib.load(open('pyproject.toml', 'rb'))['project']['optional-dependencies']['gcs']))")   # MAVProxy without its 3D map (extra gcs)
	$(BIN)/python -m flightsw.tmtc.dialect
	$(BIN)/python -m flightsw.wheel.c.build --board   # the C wheel firmware and its board images; only a note without a compiler
	$(BIN)/python -m plant.c                  # the plant's C twins (docs/tick-engine.md); likewise
	touch $(STAMP)

setup: $(STAMP)

sim: $(STAMP)
	$(BIN)/adcs sim --out $(OUT)

test: $(STAMP)
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/adcs bench --json

# every parser of outside input, FUZZ_BUDGET inputs in all (docs/fuzzing.md); exit 1 on any crash
fuzz: $(STAMP)
	$(BIN)/adcs fuzz --budget $(FUZZ_BUDGET) --out out/fuzz-crashes.json

clean:
	rm -rf $(VENV) out
