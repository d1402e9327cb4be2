//! The one way the CLI tests run `xrheo`: in a folder, quiet (`-q`), output captured.
//! Each test file takes it with `mod util;`; a file uses the parts it needs.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

/// What a run of `xrheo` returned.
#[derive(Debug)]
pub struct Run {
    /// Exit code (-1 when killed by a signal).
    pub code: i32,
    /// Standard output.
    pub stdout: String,
    /// Standard error.
    pub stderr: String,
}

impl Run {
    /// Asserts that the run succeeded and returns its standard output.
    #[track_caller]
    pub fn ok(&self) -> &str {
        assert_eq!(self.code, 0, "exit code {}; stderr: {}", self.code, self.stderr);
        &self.stdout
    }
    /// Asserts success and parses standard output as JSON (`--json`).
    #[track_caller]
    pub fn json(&self) -> serde_json::Value {
        serde_json::from_str(self.ok()).unwrap_or_else(|e| panic!("{e}: {}", self.stdout))
    }
    /// Asserts an input error: exit code 2, no panic, and every needle in stderr.
    #[track_caller]
    pub fn input_error(&self, needles: &[&str]) {
        assert_eq!(self.code, 2, "exit code; stderr: {}", self.stderr);
        assert!(!self.stderr.contains("panicked") && !self.stderr.contains("RUST_BACKTRACE"), "{}", self.stderr);
        for n in needles {
            assert!(self.stderr.contains(n), "expected `{n}` in: {}", self.stderr);
        }
    }
}

/// Runs `xrheo <args> -q` in `dir` with extra environment variables.
pub fn xrheo_env(dir: &Path, env: &[(&str, &str)], args: &[&str]) -> Run {
    let out = Command::new(env!("CARGO_BIN_EXE_xrheo"))
        .current_dir(dir)
        .envs(env.iter().copied())
        .args(args)
        .arg("-q")
        .output()
        .expect("the xrheo binary runs");
    Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// Runs `xrheo <args> -q` in `dir`.
pub fn xrheo(dir: &Path, args: &[&str]) -> Run {
    xrheo_env(dir, &[], args)
}

/// The repository's root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A file of the repository's `data/` folder, as a string for an argument list.
pub fn data(name: &str) -> String {
    root().join("data").join(name).to_string_lossy().into_owned()
}

/// Renders the scene file `data/<scene>` into `dir/<out>` and returns that folder.
pub fn render(dir: &Path, scene: &str, out: &str) -> PathBuf {
    xrheo(dir, &["project", "--scene", &data(scene), "--out", out]).ok();
    dir.join(out)
}

/// True under CI (`CI` set to anything but empty, `0` or `false`), where no test may skip.
pub fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| !matches!(v.trim(), "" | "0" | "false"))
}

/// The peer Python (`XRHEO_PEER_PYTHON`, made by `scripts/peer_venv.sh`: OpenPIV and
/// PynamiX); `None` where it is not set, which only a developer's machine may accept: under
/// CI it panics naming `what` the test needs it for.
pub fn peer_python(what: &str) -> Option<String> {
    let py = std::env::var("XRHEO_PEER_PYTHON").ok().filter(|p| !p.is_empty() && Path::new(p).exists());
    if py.is_none() {
        let why = format!("XRHEO_PEER_PYTHON is not set to a Python with {what} (scripts/peer_venv.sh makes one)");
        assert!(!in_ci(), "under CI a missing peer fails: {why}");
        eprintln!("SKIPPED: {why}");
    }
    py
}

/// [`Run::ok`] as an owned string, for call sites that keep the output.
#[track_caller]
pub fn ok(r: &Run) -> String {
    r.ok().to_owned()
}
