# Both targets create .venv and install the pinned dependencies on first use.
PY := .venv/bin/python
STAMP := .venv/.installed
# the project's own folders: a scratch file elsewhere in the tree does not fail the tests
LINTED := controller wbc robots scenarios tools bench tests

.PHONY: demo test lint bench validate calibrate clean

$(STAMP): pyproject.toml
	python3 -m venv .venv
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(PY) -m scenarios.demo

test: $(STAMP)
	$(PY) -m ruff check $(LINTED)
	$(PY) -m pytest -q

bench: $(STAMP)
	$(PY) -m bench.run

# the certificate on a fresh sample of the declared envelope (>= 300 runs; ~25 min on 2 cores)
validate: $(STAMP)
	$(PY) -m tools.validate --envelope talos_walking

# re-measure the envelope's WBC budget cells (~12 min on 2 cores); then run make validate
calibrate: $(STAMP)
	$(PY) -m tools.calibrate --envelope talos_walking

clean:
	rm -rf .venv logs/*
