//! One-way layers in the core: every `crate::<module>` path in its sources (outside
//! comments and test code) names a module of the same or a lower layer, as docs/design.md
//! lists them; and no source file of the repository is longer than the house allows.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

/// The layers of docs/design.md's numbered list under "## Layers": module name → layer.
fn layers(design: &str) -> HashMap<String, usize> {
    let section = design.split("## Layers").nth(1).expect("a Layers section").split("\n## ").next().unwrap_or("");
    let mut out = HashMap::new();
    let mut layer = 0;
    for line in section.lines() {
        let t = line.trim_start();
        let numbered = t.split_once(". **").filter(|(n, _)| n.chars().all(|c| c.is_ascii_digit()));
        if numbered.is_some() {
            layer += 1;
        }
        if layer == 0 || !(numbered.is_some() || line.starts_with("   ")) {
            continue;
        }
        for (k, part) in t.split('`').enumerate() {
            if k % 2 == 1 && part.chars().all(|c| c.is_ascii_lowercase() || c == '_') {
                out.entry(part.to_string()).or_insert(layer);
            }
        }
    }
    out
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The code of a source file that the library is built from: without comment lines and
/// without everything from the first `#[cfg(test)]` on (tests sit at the end of a file or
/// in `tests.rs`).
fn library_code(text: &str) -> String {
    text.lines()
        .take_while(|l| l.trim() != "#[cfg(test)]")
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// `crate::<name>` paths in `code`, and `crate::{a, b}` groups.
fn crate_paths(code: &str) -> Vec<String> {
    let mut out = Vec::new();
    for (i, _) in code.match_indices("crate::") {
        let rest = &code[i + 7..];
        if let Some(group) = rest.strip_prefix('{') {
            let inner = group.split('}').next().unwrap_or("");
            out.extend(inner.split(',').map(|s| s.trim().split("::").next().unwrap_or("").to_string()));
        } else {
            out.push(rest.chars().take_while(|c| c.is_ascii_lowercase() || *c == '_').collect());
        }
    }
    out.retain(|s| !s.is_empty() && s.chars().next().is_some_and(|c| c.is_ascii_lowercase()));
    out
}

#[test]
fn the_core_imports_only_from_its_own_layer_or_below() {
    let design = std::fs::read_to_string(root().join("docs/design.md")).unwrap();
    let rank = layers(&design);
    assert!(rank.len() >= 15 && rank["error"] == 1 && rank["io"] > rank["pipeline"], "layers read: {rank:?}");
    let src = root().join("crates/xrheo-core/src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut bad = Vec::new();
    for f in &files {
        let rel = f.strip_prefix(&src).unwrap();
        let top = rel.components().next().unwrap().as_os_str().to_string_lossy().trim_end_matches(".rs").to_string();
        if top == "lib" || rel.file_name().is_some_and(|n| n == "tests.rs") {
            continue;
        }
        let Some(&own) = rank.get(&top) else {
            bad.push(format!("{}: module `{top}` is not in docs/design.md's layers", rel.display()));
            continue;
        };
        for m in crate_paths(&library_code(&std::fs::read_to_string(f).unwrap())) {
            // `crate::Error`-style re-exports are filtered above; a lower-case name is a module.
            match rank.get(&m) {
                Some(&r) if r <= own => {}
                Some(&r) => bad.push(format!("{}: `{top}` (layer {own}) imports `{m}` (layer {r})", rel.display())),
                None => bad.push(format!("{}: `crate::{m}` is not a listed module", rel.display())),
            }
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

#[test]
fn the_checker_sees_an_import_that_runs_back() {
    let code =
        library_code("//! doc naming crate::io\nuse crate::{geom::View, io::config};\n#[cfg(test)]\nuse crate::cli;");
    assert_eq!(crate_paths(&code), ["geom", "io"]);
    let rank = layers("## Layers\n1. **data**: `geom`;\n2. **formats**: `io`,\n   `pictures`;\n## Next\n`later`");
    assert_eq!((rank["geom"], rank["io"], rank["pictures"]), (1, 2, 2));
    assert!(!rank.contains_key("later"));
}

#[test]
fn no_source_file_is_longer_than_the_house_allows() {
    let mut files = Vec::new();
    for dir in ["crates", "tests", "benches", "src"] {
        let d = root().join(dir);
        if d.is_dir() {
            rust_files(&d, &mut files);
        }
    }
    let long: Vec<String> = files
        .iter()
        .filter(|f| !f.components().any(|c| c.as_os_str() == "target"))
        .filter_map(|f| {
            let n = std::fs::read_to_string(f).unwrap().lines().count();
            (n > 620).then(|| format!("{}: {n} lines", f.strip_prefix(root()).unwrap().display()))
        })
        .collect();
    assert!(long.is_empty(), "split these by concept: {long:?}");
}
