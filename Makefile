# The two commands of a fresh machine (README.md): `make demo` and `make test`.
.PHONY: setup demo test bench lint
setup:
	@bash scripts/setup.sh

demo: setup
	cargo run --release -p xrheo-cli -- demo --out demo

test: setup
	cargo test --workspace

bench: setup
	cargo bench

lint: setup
	cargo fmt --all -- --check
	cargo clippy --workspace --all-targets -- -D warnings
