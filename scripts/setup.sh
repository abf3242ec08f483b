#!/usr/bin/env bash
# Creates .venv (if missing) and installs the toolkit with its test and distributed (Ray) extras into it. Needs Python >= 3.11 and pip.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON="${PYTHON:-python3}"
if [ ! -x .venv/bin/python ]; then
  "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install --quiet --disable-pip-version-check -e '.[test,distributed]'
