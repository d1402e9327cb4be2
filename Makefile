# The two commands of a fresh machine (README.md): `make demo` and `make test`.
.PHONY: setup demo test bench lint
setup:
	@bash scripts/setup.sh

demo: setup
	cargo run --release -p xrheo-cli -- demo --out demo

# The VTK read-back test needs Python's vtk (scripts/vtk_venv.sh installs it in target/),
# the real-image and PynamiX fabric tests OpenPIV and PynamiX (scripts/peer_venv.sh); if an install fails the test says it
# is skipped and why, and under CI=true it fails.
# --no-fail-fast: one failing test binary does not hide the results of the others.
test: setup
	@py=$$(bash scripts/vtk_venv.sh) || { echo "make test: no VTK reader; vtk_readback is skipped (fails under CI)" >&2; py=""; }; \
	peer=$$(bash scripts/peer_venv.sh) || { echo "make test: no OpenPIV/PynamiX; the peer comparisons are skipped (fail under CI)" >&2; peer=""; }; \
	XRHEO_VTK_PYTHON="$$py" XRHEO_PEER_PYTHON="$$peer" cargo test --workspace --no-fail-fast

bench: setup
	cargo bench

lint: setup
	cargo fmt --all -- --check
	cargo clippy --workspace --all-targets -- -D warnings
