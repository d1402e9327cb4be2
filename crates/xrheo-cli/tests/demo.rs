//! `xrheo demo --quick` end to end: the README's main command must finish, say where its
//! results are, and report per-stage errors that stay within what the goals ask (and what
//! was measured when the bounds were set: see docs/results.md).

mod util;

#[test]
fn quick_demo_reports_errors_within_the_goals() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("demo");
    let o = util::xrheo(d.path(), &["demo", "--quick", "--out", "demo"]);
    assert!(o.ok().contains("report.md"), "prints where the report is");
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    // (a) Thesis ch. 3 from exact PDFs: the 0.1 bar at 45°, the 0° case clearly worse and warned.
    let a = j["antisymmetric"].as_array().unwrap();
    let at = |deg: f64| a.iter().find(|c| c["beams_deg"].as_f64() == Some(deg)).unwrap();
    let (e45, e0) = (at(45.0)["rms_w_over_umax"].as_f64().unwrap(), at(0.0)["rms_w_over_umax"].as_f64().unwrap());
    assert!(e45 < 0.10, "45°: RMS(w)/U_max {e45}");
    assert!(e0 > 3.0 * e45, "0° ({e0}) must be clearly worse than 45° ({e45})");
    assert!(at(45.0)["non_unique_warnings"].as_array().unwrap().is_empty());
    assert!(!at(0.0)["non_unique_warnings"].as_array().unwrap().is_empty());
    // (b) Rendered three views through every file format (measured: 0.038; 0.113, 0.117, 0.088).
    let b = &j["three_view"];
    assert_eq!(b["usable"], b["windows"], "every window usable");
    assert!(b["pdf_mean_error_over_vmax"].as_f64().unwrap() < 0.06, "{}", b["pdf_mean_error_over_vmax"]);
    // The projection's own figure: the solid the radiographs show against the grains'
    // (measured 2026-12-14: 1.8e-4 relative at one ray per pixel).
    assert!(b["projected_volume_error"].as_f64().unwrap() < 1e-3, "{}", b["projected_volume_error"]);
    // The deconvolution's sampling error tracks the per-window mean error it
    // cannot see (measured, quick: 0.070 px estimated, 0.091 px against the grains).
    let px = &b["pdf_grain_error_px"];
    let (est, meas) = (px["sampling_error_estimate_rms"].as_f64().unwrap(), px["mean_rms"].as_f64().unwrap());
    assert!(est > 0.5 * meas && est < 2.0 * meas, "sampling error {est} px against a measured {meas} px");
    // (d) 20 independent pairs of the layered shear miss the 0.05 px mean bar (the full
    // demo adds 200, which meet it), and the estimate is there to say so (measured
    // worst 0.109 px, RMS 0.057 px, estimated 0.061 px).
    let d = &j["pairs"][0];
    assert_eq!(d["pairs"], 20);
    let (worst, est) = (d["mean_worst_px"].as_f64().unwrap(), d["sampling_error_estimate_px"].as_f64().unwrap());
    assert!(worst > 0.05 && worst < 0.2 && !d["bar_met"].as_bool().unwrap(), "{d}");
    assert!(est > 0.5 * d["mean_rms_px"].as_f64().unwrap() && est < 0.1, "{d}");
    for c in ["u", "v", "w"] {
        let e = b["rms_over_vmax"][c].as_f64().unwrap();
        assert!(e < 0.15, "{c}: RMS/v_max {e}");
        // The matched velocity's uncertainty from the PDFs' sampling errors is written
        // (measured, quick: 0.044–0.051 of v_max).
        let u = b["uncertainty_rms_over_vmax"][c].as_f64().expect("an uncertainty");
        assert!(u > 0.0 && u.is_finite(), "{c}: uncertainty {u}");
    }
    assert!(b["slope_ratio"]["matched"].as_f64().unwrap() > 0.6, "{}", b["slope_ratio"]);
    // (c) Fabric: order ranks rice > barley > beads, beads below the white-noise floor on average.
    let cases = j["fabric"]["cases"].as_array().unwrap();
    let order = |g: &str| cases.iter().find(|c| c["grains"] == g).unwrap()["errors"]["mean_order"].as_f64().unwrap();
    assert!(order("rice") > order("barley") && order("barley") > order("beads"));
    // (e) Point sources: at the thesis' 1 m the model beats reading the rays as parallel,
    // and with parallel rays the two readings are one.
    let e = j["point_source"].as_array().unwrap();
    let norm = |c: &serde_json::Value, k: &str| -> f64 {
        c[k].as_array().unwrap().iter().map(|x| x.as_f64().unwrap().powi(2)).sum::<f64>().sqrt()
    };
    let metre = e.iter().find(|c| c["metres"].as_f64() == Some(1.0)).unwrap();
    assert!(norm(metre, "point_source") < norm(metre, "as_parallel"), "{metre}");
    let parallel = e.iter().find(|c| c["metres"].is_null()).unwrap();
    assert_eq!(norm(parallel, "point_source"), norm(parallel, "as_parallel"), "{parallel}");
}
