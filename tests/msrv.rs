//! The MSRV stated in `Cargo.toml` (`rust-version`) is at least every dependency's own
//! `rust-version`, for everything the lock file resolves on this platform. (This machine
//! has no older toolchain to build with; clippy's `incompatible_msrv` lint, run with
//! `-D warnings`, checks our own use of newer std APIs against the same number.)
//!
//! `cargo metadata` is filtered to the host platform: unfiltered, it wants every package of
//! the lock file, Windows-only ones included, which a Linux build never downloads, so an
//! `--offline` run fails on a machine whose registry cache holds only what the build took.
//! Filtered, it reads exactly the packages the test build itself downloaded.

use std::process::Command;

/// `"1.89"` → `[1, 89, 0]`.
fn version(s: &str) -> [u64; 3] {
    let mut v = [0; 3];
    for (slot, part) in v.iter_mut().zip(s.split('.')) {
        *slot = part.parse().unwrap_or(0);
    }
    v
}

/// The newest `rust_version` among `cargo metadata`'s packages, and who asks for it.
fn newest_requirement(meta: &serde_json::Value) -> ([u64; 3], String) {
    let mut newest = ([0; 3], String::from("none"));
    for p in meta["packages"].as_array().expect("cargo metadata lists packages") {
        if let Some(rv) = p["rust_version"].as_str() {
            let v = version(rv);
            if v > newest.0 {
                newest = (v, format!("{} {} needs {rv}", p["name"], p["version"]));
            }
        }
    }
    newest
}

/// `Err` naming the dependency when one needs a newer Rust than `ours`.
fn check(meta: &serde_json::Value, ours: &str) -> Result<String, String> {
    let newest = newest_requirement(meta);
    if newest.0 <= version(ours) {
        Ok(newest.1)
    } else {
        Err(format!("rust-version {ours} is older than a dependency: {}", newest.1))
    }
}

/// The host target triple, as the compiler that builds these tests reports it.
fn host() -> String {
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let out = Command::new(rustc).arg("-vV").output().expect("run rustc -vV");
    let text = String::from_utf8_lossy(&out.stdout);
    text.lines().find_map(|l| l.strip_prefix("host: ")).expect("rustc -vV names the host").trim().to_string()
}

#[test]
fn stated_msrv_covers_every_dependency() {
    let out = Command::new(env!("CARGO"))
        .args(["metadata", "--format-version", "1", "--locked", "--offline", "--filter-platform", &host()])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(out.status.success(), "cargo metadata: {}", String::from_utf8_lossy(&out.stderr));
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(meta["packages"].as_array().is_some_and(|p| p.len() > 50), "cargo metadata listed too few packages");
    match check(&meta, env!("CARGO_PKG_RUST_VERSION")) {
        Ok(newest) => eprintln!("rust-version {}; newest requirement: {newest}", env!("CARGO_PKG_RUST_VERSION")),
        Err(e) => panic!("{e}"),
    }
}

#[test]
fn a_dependency_needing_a_newer_rust_fails_the_check() {
    let meta = serde_json::json!({ "packages": [
        { "name": "old", "version": "1.0.0", "rust_version": "1.60" },
        { "name": "none", "version": "0.1.0", "rust_version": null },
        { "name": "new", "version": "2.0.0", "rust_version": "1.90.1" },
    ]});
    let e = check(&meta, "1.89").unwrap_err();
    assert!(e.contains("\"new\" \"2.0.0\" needs 1.90.1"), "{e}");
    assert!(check(&meta, "1.90.1").is_ok());
    assert!(check(&meta, "1.91").is_ok());
}
