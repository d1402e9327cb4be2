#!/usr/bin/env bash
# A Python virtual environment with the VTK library, for the test that reads every .vti
# xrheo writes with VTK itself (crates/xrheo-cli/tests/vtk_readback.rs). Prints the
# interpreter's path; see py_venv.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
exec bash scripts/py_venv.sh "${XRHEO_VTK_VENV:-target/vtk-venv}" "vtk, numpy" "vtk>=9.3" numpy
