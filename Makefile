# Two commands set everything up on a fresh Debian machine:
#   make demo   - install what is missing, then run the main job on cases/demo.yaml
#   make test   - install what is missing, then run the tests
# Both are idempotent: a second call installs nothing and goes straight to the work.

SHELL      := /bin/bash
PYTHON     ?= python3
VENV       := .venv
PY         := $(VENV)/bin/python
STAMP      := $(VENV)/.installed
SUDO       := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
APT        := DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get
PYTEST_ARGS ?=
# pytest-xdist workers: one test file per worker at a time (--dist loadfile keeps a module's
# fixtures in one process); 2 matches the CI machine's cores
PYTEST_WORKERS ?= 2

export NUMBA_CACHE_DIR ?= $(CURDIR)/.numba_cache
export NUMBA_THREADING_LAYER ?= omp

.PHONY: demo test setup python-env system-deps clean

setup: python-env system-deps

python-env: $(STAMP)

$(STAMP): pyproject.toml
	@[ -x $(PY) ] || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	@touch $(STAMP)

# YADE 2023.02a (the external reference) and headless Chromium (report tests) come from Debian.
system-deps:
	@missing=""; \
	command -v yade >/dev/null 2>&1 || missing="$$missing yade"; \
	command -v chromium >/dev/null 2>&1 || missing="$$missing chromium chromium-driver"; \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages:$$missing"; \
	  $(APT) update -q && $(APT) install -y -q $$missing; \
	fi

demo: setup
	$(VENV)/bin/harness demo

test: setup
	@$(PY) -m pytest -n $(PYTEST_WORKERS) --dist loadfile $(PYTEST_ARGS); rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "make test: pytest collected no tests (exit code 5); a run that tests nothing is a failure"; exit 1; fi; \
	exit $$rc

clean:
	rm -rf $(VENV) .numba_cache .pytest_cache .hypothesis
