#!/usr/bin/env bash
# Sets everything up in a fresh virtual environment (.venv) and runs the test suite.
#   bash scripts/test.sh            # the CI suite (excludes tests marked slow)
#   bash scripts/test.sh -m slow    # the slow learning tests
#   bash scripts/test.sh -n0 tests/test_risk.py   # one file in one process (the suite runs on every core by default)
# The tests run in one pytest-xdist worker per core (PYTEST_WORKERS to change it), each with single-threaded XLA;
# the Ray tests share one worker (their xdist_group), so one local Ray cluster runs at a time.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export MUJOCO_GL="${MUJOCO_GL:-disable}" JAX_PLATFORMS="${JAX_PLATFORMS:-cpu}"
export XLA_FLAGS="${XLA_FLAGS:---xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1}"
exec .venv/bin/python -m pytest -q -n "${PYTEST_WORKERS:-auto}" --dist loadgroup "$@"
