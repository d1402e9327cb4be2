#!/usr/bin/env bash
# usage: py_venv.sh VENV "IMPORTS" PACKAGE...
# Makes (once) a Python virtual environment VENV with PACKAGE... installed and checks that
# `import IMPORTS` works; prints the interpreter's path on stdout. Exits non-zero, saying
# why, if Python or the install fails. For the tests that compare with other tools
# (vtk_venv.sh, peer_venv.sh); xrheo itself never needs Python.
set -euo pipefail
venv="$1" imports="$2"
shift 2
py="$venv/bin/python"
if ! "$py" -c "import $imports" >/dev/null 2>&1; then
  command -v python3 >/dev/null 2>&1 || { echo "py_venv: python3 not found" >&2; exit 1; }
  python3 -m venv "$venv" >&2 || { echo "py_venv: python3 -m venv failed (Debian: apt-get install python3-venv)" >&2; exit 1; }
  "$py" -m pip install --quiet --disable-pip-version-check "$@" >&2
  "$py" -c "import $imports" >&2
fi
echo "$(cd "$(dirname "$py")" && pwd)/$(basename "$py")"
