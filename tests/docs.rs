//! The documentation a reader sees: a README for users (under 250 lines), links in it and
//! in `docs/` that resolve to files that exist, and a project that speaks of itself only
//! (no tracker or work-log words in sources, docs or reports; history is in git and
//! `CHANGELOG.md`).

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Every text file of the project below `dir`, leaving out build output, git and caches.
fn text_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if p.is_dir() {
            if !(name.starts_with('.') && name != ".ci"
                || name == "target"
                || name == "corpus"
                || name.ends_with("venv"))
            {
                text_files(&p, out);
            }
        } else if [".rs", ".md", ".toml", ".py", ".sh"].iter().any(|x| name.ends_with(x))
            || name == "Makefile"
            || p.parent().and_then(Path::file_name).is_some_and(|d| d == ".ci")
        {
            out.push(p);
        }
    }
}

/// Relative link targets `](target)` of a Markdown text, without `#anchor`s.
fn links(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find("](") {
        rest = &rest[i + 2..];
        let Some(end) = rest.find(')') else { break };
        let target = rest[..end].split('#').next().unwrap_or("");
        if !target.is_empty() && !target.contains("://") {
            out.push(target.to_string());
        }
    }
    out
}

#[test]
fn readme_is_short_and_every_link_resolves() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let lines = readme.lines().count();
    assert!(lines < 250, "README.md has {lines} lines: keep it for users, results go to docs/");
    let mut pages = vec![root().join("README.md")];
    for e in std::fs::read_dir(root().join("docs")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "md") {
            pages.push(p);
        }
    }
    assert!(pages.len() >= 7, "README and docs pages: {pages:?}");
    let mut checked = 0;
    for page in &pages {
        let text = std::fs::read_to_string(page).unwrap();
        for target in links(&text) {
            let path = page.parent().unwrap().join(&target);
            assert!(path.exists(), "{}: the link to {target} goes nowhere", page.display());
            checked += 1;
        }
    }
    assert!(checked > 20, "only {checked} links found");
}

#[test]
fn the_project_speaks_of_itself_only() {
    let mut files = Vec::new();
    text_files(&root(), &mut files);
    assert!(files.len() > 50, "{} files", files.len());
    // Built from parts so that this file does not find itself.
    let words = [["ses", "sion"].concat(), ["iss", "ue "].concat()];
    let mut found = Vec::new();
    for f in files.iter().filter(|f| !f.ends_with("CHANGELOG.md")) {
        let Ok(text) = std::fs::read_to_string(f) else { continue };
        for (n, line) in text.lines().enumerate() {
            let lower = line.to_lowercase();
            let log_word = lower.match_indices(words[0].as_str()).any(|(i, _)| {
                !lower[..i].ends_with(|c: char| c.is_alphanumeric())
                    && !lower[i + 7..].starts_with(char::is_alphanumeric)
            });
            let tracker_word = lower.match_indices(words[1].as_str()).any(|(i, _)| {
                lower[i + 6..].starts_with(|c: char| {
                    c.is_ascii_digit() || c == 'n' && lower[i + 7..].starts_with(|c: char| !c.is_alphanumeric())
                })
            });
            if log_word || tracker_word {
                found.push(format!("{}:{}: {}", f.strip_prefix(root()).unwrap().display(), n + 1, line.trim()));
            }
        }
    }
    assert!(found.is_empty(), "work-log words outside CHANGELOG.md:\n{}", found.join("\n"));
}
