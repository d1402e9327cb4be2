#!/usr/bin/env bash
# Installs what a fresh machine lacks to build xrheo: the HDF5 C library (Debian's
# libhdf5-dev, found by pkg-config) and pkg-config itself. Idempotent; prints nothing
# when everything is already there.
set -euo pipefail
need=()
command -v pkg-config >/dev/null 2>&1 || need+=(pkg-config)
if ! pkg-config --exists hdf5 2>/dev/null; then need+=(libhdf5-dev); fi
if [ ${#need[@]} -gt 0 ]; then
  echo "setup: installing ${need[*]} (apt-get)" >&2
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
fi
command -v cargo >/dev/null 2>&1 || { echo "setup: cargo not found; install Rust (rustup) first" >&2; exit 1; }
