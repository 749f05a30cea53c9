# Fresh clone:  make demo   (set up, run ankle-kin process on sample_data)
#               make test   (set up, run the whole test suite)
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp

.PHONY: setup demo test golden sample-data bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

setup: $(STAMP)

demo: setup
	$(BIN)/ankle-kin process sample_data/session.yaml --out sample_data/out
	@echo "tables: sample_data/out/walk_01.csv, sample_data/out/walk_02.csv; run record: sample_data/out/run.json"

test: setup
	$(BIN)/python -m pytest -q

# The golden tables change only here, never in a test.
golden: setup
	$(BIN)/ankle-kin process sample_data/session.yaml --out tests/golden --quiet
	rm -f tests/golden/run.json

sample-data: setup
	$(BIN)/python scripts/make_sample_data.py

bench: setup
	$(BIN)/python bench/run.py

clean:
	rm -rf $(VENV) sample_data/out .pytest_cache
