# asm-envs: one-command set-up. `make demo` and `make test` each create .venv if needed and install.
PYTHON ?= python3
VENV   := .venv
VPY    := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp
# Headless rendering through EGL (Mesa); override with MUJOCO_GL=osmesa if EGL is unavailable.
export MUJOCO_GL ?= egl
export PYOPENGL_PLATFORM ?= $(MUJOCO_GL)

.PHONY: help install sysdeps demo test test-fast test-other-machine lint bench clean

help:  ## list targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | sed 's/:.*## /\t/'

$(VPY):
	$(PYTHON) -m venv $(VENV)

# torch==2.13.0 first: it is the CPU build on this machine's disk. Any other torch request
# would pull a multi-GB CUDA build; pyproject keeps the open range torch>=2.3.
$(STAMP): pyproject.toml | $(VPY)
	$(VPY) -m pip install --quiet --upgrade pip
	$(VPY) -m pip install --quiet torch==2.13.0
	$(VPY) -m pip install --quiet -e '.[all,dev]'
	touch $(STAMP)

sysdeps:  ## Debian packages for headless rendering (EGL/OSMesa), installed only if missing
	@bash .ci/sysdeps.sh

install: sysdeps $(STAMP)  ## create .venv and install the project with all extras

demo: install  ## the whole pipeline with its defaults (demos, skill, dataset, PMNN, closed loop)
	$(VENV)/bin/asm-envs demo

test: install  ## the whole test suite (slow tests included)
	$(VPY) -m pytest

# "Another machine" on this one (docs/cross_machine.md): numba compiled for a generic x86-64
# (in a cache of its own) and OpenBLAS's Prescott kernels. A machine that sets
# OPENBLAS_CORETYPE itself, as some do for correctness, keeps its own value.
OTHER_MACHINE_ENV := NUMBA_CPU_NAME=generic NUMBA_CACHE_DIR=$(CURDIR)/$(VENV)/numba-cache-generic \
	OPENBLAS_CORETYPE=$${OPENBLAS_CORETYPE:-Prescott}

test-other-machine: install  ## the whole suite again, as on another x86-64 CPU (CI's second pass)
	env $(OTHER_MACHINE_ENV) $(VPY) -m pytest

test-fast: install  ## the test suite without tests marked slow
	$(VPY) -m pytest -m "not slow"

lint: install  ## ruff on everything, mypy on asm_envs and feedback_models
	$(VPY) -m ruff check .
	$(VPY) -m mypy

bench: install  ## the speed benchmarks; results under runs/bench
	$(VENV)/bin/asm-envs bench dmp --out runs/bench/dmp
	$(VENV)/bin/asm-envs bench sim --out runs/bench/sim
	$(VENV)/bin/asm-envs bench sim-cost --out runs/study/sim_cost --episodes 3
	$(VENV)/bin/asm-envs bench env --out runs/bench/env

clean:  ## remove the venv and run outputs
	rm -rf $(VENV) runs .pytest_cache .ruff_cache
