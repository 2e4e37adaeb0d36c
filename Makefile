# Both targets create .venv and install the pinned dependencies on first use.
PY := .venv/bin/python
STAMP := .venv/.installed
# the project's own folders: a scratch file elsewhere in the tree does not fail the tests
LINTED := controller wbc robots scenarios tools bench tests

.PHONY: demo test lint bench clean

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

clean:
	rm -rf .venv logs/*
