# airflow-oa — every target depends on setup, so any target works on a fresh machine.
SHELL := /bin/bash
PY := .venv/bin/python
STAMP := .venv/.setup-stamp
APT_PACKAGES := gcc clang gcc-arm-linux-gnueabi qemu-user valgrind libxml2-utils file make \
                gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm

.PHONY: setup test bench episodes help
help:  ## list the targets
	@grep -hE '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | sed -E 's/:.*## /\t/' | sort

setup: $(STAMP)  ## create .venv, install the project and the Debian packages it needs (idempotent)
	@$(APT_CHECK)

# checked on every run (dpkg, fast), so a package added here reaches machines set up before
APT_CHECK = missing=""; for p in $(APT_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then echo "apt-get installing:$$missing"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing; fi

$(STAMP): pyproject.toml
	@$(APT_CHECK)
	test -x $(PY) || python3 -m venv .venv
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test,gym,cluster]'
	touch $@

TEST_WORKERS ?= 2
# PYTHONDONTWRITEBYTECODE cleared: pytest keeps its assertion-rewritten test modules in
# tests/__pycache__ (gitignored) instead of rewriting all of them in every worker on every run (~8 CPU s each)
test: setup  ## run the whole test suite on TEST_WORKERS processes (default 2; tests/conftest.py keeps shared fixtures together, prebuilds the extensions)
	PYTHONDONTWRITEBYTECODE= $(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadgroup

bench: setup  ## run the benchmarks; results in bench/results/<name>.json (AUTHORS=DIR: also bench_authors.py on the authors' code)
	@set -e; for b in bench/bench_*.py; do \
	  if [ "$$b" = bench/bench_authors.py ]; then \
	    if [ -z "$(AUTHORS)" ]; then echo "== $$b skipped: give AUTHORS=DIR, the authors' geartvd/paparazzi checkout (7fb7304)"; continue; fi; \
	    echo "== $$b"; $(PY) $$b --authors "$(AUTHORS)"; continue; fi; \
	  echo "== $$b"; $(PY) $$b; done

CHAIN ?= full
TASK ?=
episodes: setup  ## the main job: train (50) and evaluate (20) an agent in the full chain, drone + critic over a real Ivy bus (reconciled configuration, the paper's learner); TASK=ground|ceiling|wall, CHAIN=full|paper
	$(PY) -m harness episodes --chain $(CHAIN)$(if $(TASK), --task $(TASK))

-include mk/*.mk

paparazzi-module: setup  ## render the Paparazzi module of params/bebop1.toml into paparazzi_module/ (a build output)
	rm -rf paparazzi_module
	$(PY) -m codegen generate --params params/bebop1.toml --out paparazzi_module
