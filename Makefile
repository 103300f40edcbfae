# Quick start:  make run   (set up, then run the main job)
#               make test  (run the test suite)
VENV ?= .venv
export MUJOCO_GL ?= osmesa
export PYOPENGL_PLATFORM ?= osmesa

.PHONY: setup run test bench model
setup:
	@VENV=$(VENV) scripts/setup.sh

run: setup
	$(VENV)/bin/lang2ltl run

test: setup
	$(VENV)/bin/python -m pytest -q

bench: setup
	$(VENV)/bin/python bench/run_all.py

# Rebuild the shipped grounding model from the corpus's train and dev splits (deterministic; the hash seed
# fixes the order in which candidates, and so floating-point sums, come).
model: setup
	PYTHONHASHSEED=0 $(VENV)/bin/lang2ltl train --default
