VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
# Two workers, each test file on one (module fixtures built once): CI's two cores. The tests run alone too.
TEST_WORKERS ?= 2

.PHONY: demo test lint mutate install clean

$(PY):
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(PY)
	$(PY) -m pip install --quiet -e '.[dev,report]'
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/wildlive demo

test: $(STAMP)
	$(PY) -m pytest -n $(TEST_WORKERS) --dist loadfile

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

mutate: $(STAMP)
	$(PY) -m pip install --quiet -e '.[mutate]'
	$(PY) scripts/mutate.py

clean:
	rm -rf $(VENV) runs build *.egg-info
