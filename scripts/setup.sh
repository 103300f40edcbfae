#!/usr/bin/env bash
# Set up lang2ltl on a fresh machine: system libraries for headless rendering,
# a virtual environment in .venv, and the package with its dev extra.
# Idempotent: a second run only checks.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${VENV:-.venv}
PYTHON=${PYTHON:-python3}

have_osmesa() { ldconfig -p 2>/dev/null | grep -q 'libOSMesa\.so'; }

if ! have_osmesa; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "setup: installing libosmesa6 (headless MuJoCo rendering)" >&2
    export DEBIAN_FRONTEND=noninteractive
    apt-get install -y -q libosmesa6 >/dev/null 2>&1 || {
      apt-get update -q >/dev/null && apt-get install -y -q libosmesa6 >/dev/null; }
  elif command -v sudo >/dev/null && command -v apt-get >/dev/null; then
    sudo apt-get install -y -q libosmesa6 >/dev/null
  else
    echo "setup: warning: libOSMesa not found; install Debian's libosmesa6 for headless video" >&2
  fi
fi

"$PYTHON" -c 'import sys; sys.exit(sys.version_info < (3, 11))' || {
  echo "setup: Python >= 3.11 is required (found $("$PYTHON" --version 2>&1))" >&2; exit 2; }

stamp="$VENV/.installed"
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
  [ -x "$VENV/bin/python" ] || "$PYTHON" -m venv "$VENV"
  "$VENV/bin/python" -m pip install -q --upgrade pip >/dev/null
  "$VENV/bin/python" -m pip install -q -e '.[dev]'
  touch "$stamp"
fi
