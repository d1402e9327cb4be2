//! The core's warnings as the command line prints them: the core's text, which names the
//! settings of an experiment file, followed by the flags that change those settings.

use xrheo_core::Warning;

/// The flags that address a warning, if any.
pub fn flags(w: &Warning) -> Option<String> {
    Some(match w {
        Warning::TexturePoor { .. } => "--window (larger) or --pairs (more)".into(),
        Warning::NotConverged { .. } => "--alpha (larger) or --solver clarabel".into(),
        Warning::StaticTexture { .. } => "--normalisation mean-intensity".into(),
        Warning::EdgePileUp { support, .. } => format!("--lag (smaller) or --support {}", 2 * (*support).max(1)),
        Warning::SamplingError { needed, .. } => format!("--pairs {needed}"),
        Warning::OrderWithinNoise { .. } => "--patch (larger) or more --frames".into(),
        Warning::SearchOutside { .. } => "--max-shift (smaller), or a grid inside the image".into(),
        Warning::SharedConfiguration { .. } => "--model gaussian (a mean and a width per window)".into(),
        Warning::EdgeTail { .. } => "--support (a larger fixed one, where the PDF is cut short)".into(),
        Warning::Flat { .. }
        | Warning::OutsideImage { .. }
        | Warning::GaussianRejected { .. }
        | Warning::NonUnique { .. }
        | Warning::ParallelAnalysis { .. }
        | Warning::FlatPatches { .. } => return None,
        Warning::UncheckedFabricErrors { .. } => "--frames (two or more)".into(),
    })
}

/// Experiment-file settings that a flag of the command line also sets.
const SETTING_FLAGS: [(&str, &str); 14] = [
    ("`correlation.window`", "--window"),
    ("`correlation.pairs`", "--pairs"),
    ("`correlation.max_shift`", "--max-shift"),
    ("`correlation.normalisation`", "--normalisation"),
    ("`correlation.highpass`", "--highpass"),
    ("`time.lag`", "--lag"),
    ("`deconvolution.alpha`", "--alpha"),
    ("`deconvolution.solver", "--solver"),
    ("`deconvolution.support`", "--support"),
    ("`matching.paths`", "--paths"),
    ("`matching.best`", "--best"),
    ("`matching.draws`", "--draws"),
    ("`fabric.patch`", "--patch"),
    ("`fabric.overlap`", "--overlap"),
];

/// The flags that set the settings a core message names, in the order of the table.
pub fn flags_named_in(text: &str) -> Vec<&'static str> {
    SETTING_FLAGS.iter().filter(|(s, _)| text.contains(s)).map(|(_, f)| *f).collect()
}

/// One warning as a line: the core's message, then `[flags: …]` where a flag helps.
pub fn line(w: &Warning) -> String {
    match flags(w) {
        Some(f) => format!("{w} [flags: {f}]"),
        None => w.to_string(),
    }
}

/// Prints each warning on stderr as `warning: <line>` (warnings are printed under
/// `--quiet` too: they are results, not progress).
pub fn print(ws: &[Warning]) {
    for w in ws {
        eprintln!("warning: {}", line(w));
    }
}

/// A warning for `--json`: its typed fields (`kind` and the numbers) and the `message`
/// a person reads.
pub fn json(ws: &[Warning]) -> serde_json::Value {
    ws.iter()
        .map(|w| {
            let mut v = serde_json::to_value(w).unwrap_or(serde_json::Value::Null);
            if let Some(o) = v.as_object_mut() {
                o.insert("message".into(), line(w).into());
            }
            v
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use xrheo_core::warning::Windows;

    #[test]
    fn the_line_adds_the_flags_to_the_settings_the_core_names() {
        let w = Warning::EdgePileUp { view: "x".into(), windows: Windows(vec![[0, 1]]), support: 4 };
        let l = line(&w);
        assert!(l.contains("`deconvolution.support`") && l.ends_with("[flags: --lag (smaller) or --support 8]"), "{l}");
        let j = json(std::slice::from_ref(&w));
        assert_eq!(j[0]["kind"], "edge_pile_up");
        assert_eq!(j[0]["message"], l);
    }

    #[test]
    fn an_error_naming_settings_gets_their_flags() {
        let msg = "fewer pairs (`correlation.pairs`) or a shorter lag (`time.lag`)";
        assert_eq!(flags_named_in(msg), ["--pairs", "--lag"]);
        assert!(flags_named_in("the stack has 60 frames").is_empty());
    }
}
