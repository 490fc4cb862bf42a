# Two commands on a fresh machine with Python >= 3.11 and pip: `make demo` and `make test`
# (`make lint` for the checks CI also runs, `make test-fast` for the inner loop).
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
SUM    := $(shell cat pyproject.toml | cksum | cut -d' ' -f1)
STAMP  := $(VENV)/.installed-$(SUM)
DEMO   := $(VENV)/.demo-$(SUM)
# pdoc lists only the submodules named in frpqp.__all__: name every module
API_MODULES := $(sort $(subst /,.,$(patsubst %/__init__,%,$(patsubst %.py,%,$(shell find frpqp -name '*.py' ! -name __main__.py)))))

.PHONY: install demo test test-fast bench lint docs clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[dev]"
	rm -f $(VENV)/.installed-*; touch $(STAMP)

# The demo needs the package and matplotlib only, not the development toolchain.
$(DEMO): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet -e ".[plot]"
	rm -f $(VENV)/.demo-*; touch $(DEMO)

install: $(STAMP)

demo: $(DEMO)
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
	$(VENV)/bin/ruff format --check frpqp tests benchmarks examples
	$(VENV)/bin/mypy

docs: $(STAMP)
	$(VENV)/bin/pdoc -o docs/api $(API_MODULES)

clean:
	rm -rf $(VENV) out .pytest_cache .benchmarks docs/api
