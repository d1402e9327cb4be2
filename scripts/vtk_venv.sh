#!/usr/bin/env bash
# Makes a Python virtual environment with the VTK library, for the test that reads every
# .vti xrheo writes with VTK itself (crates/xrheo-cli/tests/vtk_readback.rs). Prints the
# interpreter's path on stdout; exits non-zero, saying why, if Python or the install fails.
# xrheo itself never needs Python.
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${XRHEO_VTK_VENV:-target/vtk-venv}"
py="$venv/bin/python"
if ! "$py" -c "import vtk, numpy" >/dev/null 2>&1; then
  command -v python3 >/dev/null 2>&1 || { echo "vtk_venv: python3 not found" >&2; exit 1; }
  python3 -m venv "$venv" >&2 || { echo "vtk_venv: python3 -m venv failed (Debian: apt-get install python3-venv)" >&2; exit 1; }
  "$py" -m pip install --quiet --disable-pip-version-check "vtk>=9.3" numpy >&2
  "$py" -c "import vtk, numpy" >&2
fi
echo "$(cd "$(dirname "$py")" && pwd)/$(basename "$py")"
