#!/usr/bin/env bash
# A Python virtual environment with the peers the comparison tests run: OpenPIV 0.26.1,
# whose own correlation peaks the real-image test compares with and whose wheel ships the
# public PIV recording that test reads (crates/xrheo-cli/tests/real_images.rs), and
# PynamiX 0.35.0, whose orientation map the fabric test runs on the same frames
# (crates/xrheo-cli/tests/fabric.rs). PynamiX is installed without its declared
# dependencies (they include Sphinx, pandoc and pre-commit, which its code never
# imports); what its modules import is installed first. Prints the interpreter's path;
# see py_venv.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${XRHEO_PEER_VENV:-target/peer-venv}"
py=$(bash scripts/py_venv.sh "$venv" "openpiv, tifffile, astropy, progressbar, ipywidgets, IPython, requests" \
  "openpiv==0.26.1" tifffile astropy progressbar2 ipywidgets ipython requests)
if ! "$py" -c "import pynamix.measure" >/dev/null 2>&1; then
  "$py" -m pip install --quiet --disable-pip-version-check --no-deps "pynamix==0.35.0" >&2
  "$py" -c "import pynamix.measure" >&2
fi
echo "$py"
