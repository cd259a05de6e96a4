# RoboReel: `make run` sets up (idempotent) and runs the main job; `make test` runs the tests.
SHELL := /bin/bash
PY := .venv/bin/python
export XDG_RUNTIME_DIR ?= /tmp/roboreel-xdg
export MS_SKIP_ASSET_DOWNLOAD_PROMPT := 1
export PYTHONUNBUFFERED := 1
# Nothing is downloaded from a model hub: weights come from policy.pretrained. (No comment after a
# value: make keeps the spaces before it, and huggingface_hub does not read "1   " as true.)
export HF_HUB_OFFLINE := 1

.PHONY: setup run test test-all bench lint

setup:
	@mkdir -p $(XDG_RUNTIME_DIR)
	@bash scripts/setup.sh

# The embedded default: one real cell (pick_cube x ND x oracle): 3 runs x 20 rollouts, then the table.
run: setup
	$(PY) run.py -m suite=ND policy=oracle task=pick_cube

# A one-node SLURM for tests/test_slurm.py (needs root and apt; elsewhere the script says why
# and the SLURM tests skip): its failure never fails the tests.
LOCAL_SLURM = bash scripts/slurm_local.sh || echo "[slurm] skip: scripts/slurm_local.sh failed (exit $$?); the SLURM tests will skip"

test: setup
	@$(LOCAL_SLURM)
	$(PY) -m pytest -m "not slow" -q

test-all: setup
	@$(LOCAL_SLURM)
	$(PY) -m pytest -q

bench: setup
	$(PY) scripts/bench_runner.py

lint: setup
	.venv/bin/ruff check roboreel baselines tests scripts run.py train.py
