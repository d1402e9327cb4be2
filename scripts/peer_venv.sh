#!/usr/bin/env bash
# A Python virtual environment with OpenPIV 0.26.1, the peer whose own correlation peaks
# the real-image test compares with, and whose wheel ships the public PIV recording that
# test reads (crates/xrheo-cli/tests/real_images.rs). Prints the interpreter's path; see
# py_venv.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
exec bash scripts/py_venv.sh "${XRHEO_PEER_VENV:-target/peer-venv}" "openpiv, tifffile" "openpiv==0.26.1" tifffile
