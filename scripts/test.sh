#!/usr/bin/env bash
# Sets everything up in a fresh virtual environment (.venv) and runs the test suite.
#   bash scripts/test.sh            # the CI suite (excludes tests marked slow)
#   bash scripts/test.sh -m slow    # the slow learning tests
#   bash scripts/test.sh -n0 tests/test_risk.py   # one file in one process (the suite runs on every core by default)
# The tests run in one pytest-xdist worker per core (PYTEST_WORKERS to change it), each with XLA's single-thread
# flag (which jax 0.10 does not honour: sdpg_control/experiments/cores.py; the workers are not pinned);
# the Ray tests share one worker (their xdist_group), so one local Ray cluster runs at a time. Compiled XLA programs
# are cached on disk (.cache/jax, git-ignored; JAX_COMPILATION_CACHE_DIR to move it): the suite compiles the same tiny
# agents in many processes, and a cache hit halves a tiny launch/run.py run (19.8 against 10.9 s, measured).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export MUJOCO_GL="${MUJOCO_GL:-disable}" JAX_PLATFORMS="${JAX_PLATFORMS:-cpu}"
export XLA_FLAGS="${XLA_FLAGS:---xla_cpu_multi_thread_eigen=false}"
export JAX_COMPILATION_CACHE_DIR="${JAX_COMPILATION_CACHE_DIR:-$PWD/.cache/jax}"
export JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS="${JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS:-0}"
export JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES="${JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES:-0}"
exec .venv/bin/python -m pytest -q -n "${PYTEST_WORKERS:-auto}" --dist loadgroup "$@"
