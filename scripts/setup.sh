#!/usr/bin/env bash
# Creates .venv (if missing) and installs the toolkit with its test and distributed (Ray) extras into it. Needs Python >= 3.11 and pip.
# As root on a Debian/Ubuntu machine without an offscreen OpenGL library, it also installs Mesa's OSMesa
# (libosmesa6), so that `launch/evaluate.py --video` renders headless; elsewhere it prints the one command instead.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON="${PYTHON:-python3}"
# pip byte-compiles what it installs on one core; into a fresh .venv, compileall does it on every core instead (fresh
# installs on the 2-core machine, `rm -rf .venv; time bash scripts/setup.sh` with this script and its previous
# version alternating: 146 s with pip's compile, 125 s this way).
fresh=0
compile=()
if [ ! -x .venv/bin/python ]; then
  "$PYTHON" -m venv .venv
  fresh=1
  compile=(--no-compile)
fi
.venv/bin/python -m pip install --quiet --disable-pip-version-check "${compile[@]}" -e '.[test,distributed]'
if [ "$fresh" = 1 ]; then
  .venv/bin/python -m compileall -q -j 0 "$(.venv/bin/python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')" \
    >/dev/null || true
fi
if ! ldconfig -p 2>/dev/null | grep -qE 'libEGL_mesa\.so|libOSMesa\.so'; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends libosmesa6) \
      >/dev/null 2>&1 || echo "setup: could not install libosmesa6; videos need: apt-get install -y libosmesa6" >&2
  else
    echo "setup: no offscreen OpenGL library; for evaluate.py --video run: sudo apt-get install -y libosmesa6" >&2
  fi
fi
