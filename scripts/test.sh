#!/usr/bin/env bash
# Sets everything up in a fresh virtual environment (.venv) and runs the test suite.
#   bash scripts/test.sh            # the CI suite (excludes tests marked slow)
#   bash scripts/test.sh -m slow    # the slow learning tests
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export MUJOCO_GL="${MUJOCO_GL:-disable}" JAX_PLATFORMS="${JAX_PLATFORMS:-cpu}"
exec .venv/bin/python -m pytest -q "$@"
