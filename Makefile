# ricecal — make targets. Set-up on a fresh Debian machine: `make setup`, then `make test`.
PYTHON ?= python3
SUDO   := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
WORKERS ?=
RUN    := ricecal run $(if $(WORKERS),--workers $(WORKERS))

.PHONY: setup setup-liggghts setup-python test test-fast campaign-single-hwr campaign-single-dwr \
        campaign-ci campaign-quick campaign-hwr campaign-dwr bench clean help

help:
	@echo "make setup      install LIGGGHTS (Debian package 'liggghts') and ricecal"
	@echo "make test       run the test suite (real LIGGGHTS at small particle counts)"
	@echo "make campaign-single-hwr / campaign-single-dwr   one full 40 g run (~25-45 min on one core)"

setup: setup-liggghts setup-python

setup-liggghts:
	@if command -v liggghts >/dev/null 2>&1; then echo "liggghts: $$(command -v liggghts)"; else \
	  $(SUDO) apt-get update && DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y --no-install-recommends liggghts; fi

setup-python:
	$(PYTHON) -m pip install --upgrade pip >/dev/null
	$(PYTHON) -m pip install -e '.[test]'

test:
	$(PYTHON) -m pytest -q

test-fast:
	$(PYTHON) -m pytest -q -m "not liggghts"

campaign-single-hwr:
	$(RUN) campaigns/single-hwr.yaml

campaign-single-dwr:
	$(RUN) campaigns/single-dwr.yaml

clean:
	rm -rf runs/test-small .pytest_cache
