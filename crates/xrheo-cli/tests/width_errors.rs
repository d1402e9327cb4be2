//! Each full PDF's width carries a sampling error through the binary: `--json`'s
//! `width_error_px_rms`, the `width_error` array of `<view>.vti`, and in `pdfs.h5` the
//! estimates that give it back; the one-point model's windows have none.

mod util;

use std::path::Path;
use xrheo_core::io::pdfs::read_tables;

#[test]
fn widths_get_sampling_errors_that_the_pdfs_file_gives_back() {
    let d = tempfile::tempdir().unwrap();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/example_scene.toml");
    util::xrheo(d.path(), &["project", "--scene", scene.to_str().unwrap(), "--out", "ex"]).ok();
    let ex = d.path().join("ex");
    let dec = ["deconvolve", "--experiment", "experiment.toml", "--window", "60", "--pairs", "10", "--max-shift", "12"];
    let run = |extra: &[&str], out: &str| {
        let j = util::xrheo(&ex, &[&dec[..], extra, &["--out", out, "--json"]].concat()).json();
        let (_, _, tables) = read_tables(&ex.join(out)).unwrap();
        (j, tables)
    };
    let (j, tables) = run(&[], "full.h5");
    for (view, t) in j["views"].as_array().unwrap().iter().zip(&tables) {
        let widths = t.width_errors();
        let (mut sum, mut n) = (0.0, 0usize);
        for ((w, pdf), m) in widths.iter().zip(&t.pdfs.pdfs).zip(&t.support) {
            if let (Some(w), Some(_), Some(m)) = (w, pdf, m) {
                for (e, _) in w.iter().zip(m).filter(|&(_, &m)| m > 0) {
                    assert!(e.is_finite() && *e > 0.0, "a width error of {e} px");
                    sum += e * e;
                    n += 1;
                }
            }
        }
        let usable = t.pdfs.pdfs.iter().filter(|p| p.is_some()).count();
        assert!(n >= usable, "{n} widths' errors for {usable} usable windows");
        let rms = (sum / n as f64).sqrt();
        let reported = view["width_error_px_rms"].as_f64().expect("width_error_px_rms");
        assert_eq!(rms, reported, "the file's widths' errors give back the run's RMS");
    }
    let vti = std::fs::read_to_string(ex.join("x.vti")).unwrap();
    assert!(vti.contains("Name=\"width_error\""), "no width_error array in x.vti");
    // The one-point model fits no width: no error, and no RMS.
    let (j, tables) = run(&["--model", "rigid"], "rigid.h5");
    assert!(j["views"].as_array().unwrap().iter().all(|v| v["width_error_px_rms"].is_null()));
    assert!(tables.iter().all(|t| t.width_errors().iter().all(Option::is_none)));
}
