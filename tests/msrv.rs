//! The MSRV stated in `Cargo.toml` (`rust-version`) is at least every dependency's own
//! `rust-version`, for everything the lock file resolves. (This machine has no older
//! toolchain to build with; clippy's `incompatible_msrv` lint, run with `-D warnings`,
//! checks our own use of newer std APIs against the same number.)

use std::process::Command;

/// `"1.89"` → `[1, 89, 0]`.
fn version(s: &str) -> [u64; 3] {
    let mut v = [0; 3];
    for (slot, part) in v.iter_mut().zip(s.split('.')) {
        *slot = part.parse().unwrap_or(0);
    }
    v
}

#[test]
fn stated_msrv_covers_every_dependency() {
    let out = Command::new(env!("CARGO"))
        .args(["metadata", "--format-version", "1", "--locked", "--offline"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(out.status.success(), "cargo metadata: {}", String::from_utf8_lossy(&out.stderr));
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let ours = version(env!("CARGO_PKG_RUST_VERSION"));
    let mut newest = ([0; 3], String::new());
    for p in meta["packages"].as_array().unwrap() {
        if let Some(rv) = p["rust_version"].as_str() {
            let v = version(rv);
            if v > newest.0 {
                newest = (v, format!("{} {} needs {rv}", p["name"], p["version"]));
            }
        }
    }
    assert!(
        newest.0 <= ours,
        "rust-version {} is older than a dependency: {}",
        env!("CARGO_PKG_RUST_VERSION"),
        newest.1
    );
    eprintln!("rust-version {}; newest dependency requirement: {}", env!("CARGO_PKG_RUST_VERSION"), newest.1);
}
