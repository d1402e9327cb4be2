//! α per window through the binary: `--alpha-rule cross-validated` gives each window its
//! own α from the grid the rule tries, says so in `--json` (`alpha_rule`, `alpha_windows`)
//! and in `pdfs.h5` (`choices.alphas`), and the fixed rule records the one α everywhere.

mod util;

use xrheo_core::deconvolve::ALPHAS;
use xrheo_core::io::pdfs::read_tables;

#[test]
fn a_cross_validated_alpha_is_each_windows_own_and_recorded() {
    let d = tempfile::tempdir().unwrap();
    let ex = util::render(d.path(), "example_scene.toml", "ex");
    let dec = [
        "deconvolve",
        "--experiment",
        "experiment.toml",
        "--views",
        "x",
        "--window",
        "60",
        "--pairs",
        "10",
        "--max-shift",
        "12",
        "--json",
    ];
    let run = |extra: &[&str], out: &str| {
        let j = util::xrheo(&ex, &[&dec[..], extra, &["--out", out]].concat()).json();
        let (_, _, tables) = read_tables(&ex.join(out)).unwrap();
        (j["views"][0].clone(), tables.into_iter().next().unwrap())
    };
    let (j, t) = run(&["--alpha-rule", "cross-validated"], "cv.h5");
    assert_eq!(j["alpha_rule"], "cross-validated");
    let solved: Vec<f64> = t.alphas.iter().flatten().copied().collect();
    assert_eq!(t.alphas.len(), t.pdfs.windows.len());
    assert!(!solved.is_empty());
    assert!(solved.iter().all(|a| ALPHAS.contains(a)), "α outside the rule's grid: {solved:?}");
    let counted: u64 = j["alpha_windows"].as_array().unwrap().iter().map(|c| c[1].as_u64().unwrap()).sum();
    assert_eq!(counted as usize, solved.len(), "--json counts every solved window's α once");
    for c in j["alpha_windows"].as_array().unwrap() {
        let (a, n) = (c[0].as_f64().unwrap(), c[1].as_u64().unwrap() as usize);
        assert_eq!(solved.iter().filter(|&&s| s == a).count(), n, "windows at α = {a}");
    }
    let (j, t) = run(&["--alpha", "0.02"], "fixed.h5");
    assert_eq!(j["alpha_rule"], "fixed");
    assert!(t.alphas.iter().flatten().all(|&a| a == 0.02));
    assert_eq!(j["alpha_windows"][0][0].as_f64(), Some(0.02));
}
