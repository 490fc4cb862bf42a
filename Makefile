# Two commands on a fresh machine with Python >= 3.11 and pip: `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-$(shell cat pyproject.toml | cksum | cut -d' ' -f1)
# pdoc lists only the submodules named in frpqp.__all__: name every module
API_MODULES := $(subst /,.,$(patsubst %.py,%,$(filter-out %/__init__.py,$(wildcard frpqp/*.py frpqp/paper/*.py)))) frpqp.qp

.PHONY: install demo test test-fast bench lint docs clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[dev]"
	rm -f $(VENV)/.installed-*; touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(PY) examples/demo.py
	$(PY) examples/experiment.py

test: $(STAMP)
	bash scripts/install-browser.sh
	$(PY) -m pytest -q

test-fast: $(STAMP)
	$(PY) -m pytest -q -m "not slow"

bench: $(STAMP)
	$(PY) -m pip install --quiet -e ".[dev,bench]"
	$(PY) benchmarks/run.py

lint: $(STAMP)
	$(VENV)/bin/ruff check frpqp tests benchmarks examples
	$(VENV)/bin/mypy

docs: $(STAMP)
	$(VENV)/bin/pdoc -o docs/api frpqp $(API_MODULES)

clean:
	rm -rf $(VENV) out .pytest_cache .benchmarks docs/api
