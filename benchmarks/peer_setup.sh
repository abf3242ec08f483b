#!/usr/bin/env bash
# Sets up the JAX peer, SBX (Stable-Baselines-Jax), in its own virtual environment .peer-venv/ (git-ignored; never a
# dependency of this package), with shimmy's dm_control bindings and torch's CPU wheel (SB3 needs torch).
#   bash benchmarks/peer_setup.sh
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON="${PYTHON:-python3}"
if [ ! -x .peer-venv/bin/python ]; then
  "$PYTHON" -m venv .peer-venv
fi
.peer-venv/bin/python -m pip install --quiet --disable-pip-version-check "torch==2.13.0"
.peer-venv/bin/python -m pip install --quiet --disable-pip-version-check "sbx-rl==0.28.0" "shimmy[dm-control]" \
  "dm-control>=1.0.53" packaging
.peer-venv/bin/python -c "import sbx, shimmy, dm_control; print('sbx', sbx.__version__)"
