//! A deconvolution run in shards (ranges of windows, views, both; by hand and through the
//! Slurm scripts in docs/slurm run by bash as the scheduler would) joined by `xrheo merge`
//! gives the PDFs file of one run bit for bit; shards that do not make one run are refused.

mod util;

use std::path::{Path, PathBuf};
use util::xrheo;
use xrheo_core::io::pdfs::read_tables;

const DECONVOLVE: [&str; 7] = ["deconvolve", "--experiment", "experiment.toml", "--window", "60", "--pairs", "10"];

fn deconvolve(dir: &Path, extra: &[&str]) {
    xrheo(dir, &[&DECONVOLVE[..], extra].concat()).ok();
}

/// The example scene rendered into `dir/ex`, with one whole run in `ex/whole/pdfs.h5`.
fn experiment(dir: &Path) -> PathBuf {
    let ex = util::render(dir, "example_scene.toml", "ex");
    std::fs::create_dir(ex.join("whole")).unwrap();
    deconvolve(&ex, &["--out", "whole/pdfs.h5"]);
    ex
}

/// Asserts two PDFs files hold the same experiment, settings and views, every number to
/// the bit (`Debug` prints each f64 as its shortest round-trip text, NaN and −0 included).
#[track_caller]
fn assert_same_file(a: &Path, b: &Path) {
    let (ea, sa, ta) = read_tables(a).unwrap();
    let (eb, sb, tb) = read_tables(b).unwrap();
    assert_eq!(serde_json::to_value(&ea).unwrap(), serde_json::to_value(&eb).unwrap());
    assert_eq!(sa, sb);
    assert!(sa.is_some(), "the run's settings are recorded");
    assert_eq!(ta.len(), tb.len());
    for (x, y) in ta.iter().zip(&tb) {
        let (x, y) = (format!("{x:?}"), format!("{y:?}"));
        if let Some(i) = x.bytes().zip(y.bytes()).position(|(p, q)| p != q) {
            let at = |s: &str| s[i.saturating_sub(120)..(i + 120).min(s.len())].to_string();
            panic!("{} and {} differ at byte {i}:\n{}\n---\n{}", a.display(), b.display(), at(&x), at(&y));
        }
        assert_eq!(x.len(), y.len());
    }
    for view in ["x", "y"] {
        let (p, q) = (a.with_file_name(format!("{view}.vti")), b.with_file_name(format!("{view}.vti")));
        assert!(
            std::fs::read(&p).unwrap() == std::fs::read(&q).unwrap(),
            "{} differs from {}",
            q.display(),
            p.display()
        );
    }
}

#[test]
fn shards_of_windows_views_or_both_merge_into_one_runs_file_bit_for_bit() {
    let d = tempfile::tempdir().unwrap();
    let ex = experiment(d.path());
    let whole = ex.join("whole/pdfs.h5");
    // Three ways: thirds of every view's windows; one view a shard; one view in halves
    // beside the other whole.
    let ways: [&[&[&str]]; 3] = [
        &[&["--shard", "1/3"], &["--shard", "2/3"], &["--shard", "3/3"]],
        &[&["--views", "x"], &["--views", "y"]],
        &[&["--views", "x", "--shard", "2/2"], &["--views", "y"], &["--views", "x", "--shard", "1/2"]],
    ];
    for (k, way) in ways.iter().enumerate() {
        let dir = ex.join(format!("way{k}"));
        std::fs::create_dir(&dir).unwrap();
        let mut files = Vec::new();
        for (j, args) in way.iter().enumerate() {
            let f = format!("way{k}/part{j}.h5");
            deconvolve(&ex, &[args, &["--out", f.as_str()][..]].concat());
            if args.contains(&"--shard") {
                assert!(!dir.join("x.vti").exists(), "a shard writes no view image");
            }
            files.push(f);
        }
        let merged = format!("way{k}/pdfs.h5");
        let args: Vec<&str> =
            ["merge", "--out", merged.as_str()].into_iter().chain(files.iter().map(String::as_str)).collect();
        xrheo(&ex, &args).ok();
        assert_same_file(&whole, &ex.join(&merged));
    }
    // What `match` makes of the joined file is what it makes of one run's.
    let m = |pdfs: &str, out: &str| {
        xrheo(&ex, &["match", "--experiment", "experiment.toml", "--pdfs", pdfs, "--out", out, "--paths", "300"]).ok();
        std::fs::read(ex.join(out)).unwrap()
    };
    assert!(m("whole/pdfs.h5", "v_whole.vti") == m("way0/pdfs.h5", "v_way0.vti"), "matched fields differ");
}

#[test]
fn shards_that_do_not_make_one_run_are_refused_with_the_windows_named() {
    let d = tempfile::tempdir().unwrap();
    let ex = experiment(d.path());
    for k in 1..=3 {
        deconvolve(&ex, &["--shard", &format!("{k}/3"), "--out", &format!("s{k}.h5")]);
    }
    let other = ["deconvolve", "--experiment", "experiment.toml", "--window", "60", "--pairs", "8"];
    xrheo(&ex, &[&other[..], &["--shard", "3/3", "--out", "other.h5"]].concat()).ok();
    let merge = |files: &[&str]| xrheo(&ex, &[&["merge", "--out", "m.h5"][..], files].concat());
    merge(&["s1.h5", "s2.h5"]).input_error(&["s1.h5", "view `x`", "windows 54..81 of 81", "none of the shards"]);
    merge(&["s1.h5", "s2.h5", "s3.h5", "s2.h5"]).input_error(&["s2.h5", "windows 27..54", "also in"]);
    merge(&["s1.h5", "s2.h5", "other.h5"]).input_error(&["other.h5", "other correlation or deconvolution settings"]);
    merge(&["s1.h5", "nothing.h5"]).input_error(&["nothing.h5", "no such PDFs file"]);
    // A shard whose per-window models do not match its windows is a damaged file.
    std::fs::copy(ex.join("s3.h5"), ex.join("damaged.h5")).unwrap();
    {
        use hdf5::types::VarLenUnicode;
        let f = hdf5::File::open_rw(ex.join("damaged.h5")).unwrap();
        let v = f.group("views/x").unwrap();
        let mut choices: serde_json::Value =
            serde_json::from_str(v.attr("choices").unwrap().read_scalar::<VarLenUnicode>().unwrap().as_str()).unwrap();
        choices["models"].as_array_mut().unwrap().pop();
        v.delete_attr("choices").unwrap();
        let text: VarLenUnicode = choices.to_string().parse().unwrap();
        v.new_attr::<VarLenUnicode>().create("choices").unwrap().write_scalar(&text).unwrap();
    }
    merge(&["s1.h5", "s2.h5", "damaged.h5"]).input_error(&["damaged.h5", "views/x", "`models` is not a list of 81"]);
    assert!(!ex.join("m.h5").exists(), "no output from a refused merge");
    xrheo(&ex, &["match", "--experiment", "experiment.toml", "--pdfs", "s2.h5", "--out", "v.vti"]).input_error(&[
        "s2.h5",
        "windows 27..54 of 81 only",
        "join its shards",
    ]);
    for bad in ["0/3", "4/3", "3", "a/b"] {
        xrheo(&ex, &[&DECONVOLVE[..], &["--shard", bad, "--out", "bad.h5"]].concat()).input_error(&["--shard", bad]);
    }
    xrheo(&ex, &[&DECONVOLVE[..], &["--shard", "1/100", "--out", "bad.h5"]].concat())
        .input_error(&["view `x` has 81 windows, fewer than 100 shards"]);
    // A shard of another experiment: the same stacks said to be filmed at another rate.
    let text = std::fs::read_to_string(ex.join("experiment.toml")).unwrap();
    assert!(text.contains("dt = 0.1"));
    std::fs::write(ex.join("slower.toml"), text.replace("dt = 0.1", "dt = 0.2")).unwrap();
    let other = ["--experiment", "slower.toml", "--shard", "3/3", "--out", "slower.h5"];
    xrheo(&ex, &[&DECONVOLVE[..1], &DECONVOLVE[3..], &other[..]].concat()).ok();
    merge(&["s1.h5", "s2.h5", "slower.h5"]).input_error(&[
        "slower.h5",
        "another experiment",
        "not a shard of the same run",
    ]);
}

/// The `#SBATCH --array=0-N` range of a script and the defaults of `VIEWS` and `SHARDS`.
fn array_and_defaults(script: &str) -> (usize, usize, usize) {
    let array = script
        .lines()
        .find_map(|l| l.strip_prefix("#SBATCH --array=0-"))
        .and_then(|n| n.trim().parse::<usize>().ok())
        .expect("an #SBATCH --array=0-N line");
    let default = |name: &str| {
        let at = script.find(&format!("${{{name}:-")).unwrap_or_else(|| panic!("a default for {name}"));
        let rest = &script[at + name.len() + 4..];
        rest[..rest.find('}').unwrap()].to_string()
    };
    (array + 1, default("VIEWS").split_whitespace().count(), default("SHARDS").parse().unwrap())
}

#[test]
fn the_slurm_scripts_shard_and_merge_a_run_as_a_job_array_would() {
    let docs = util::root().join("docs/slurm");
    let task = docs.join("deconvolve.sbatch");
    let script = std::fs::read_to_string(&task).unwrap();
    let (tasks, views, shards) = array_and_defaults(&script);
    assert_eq!(tasks, views * shards, "the array covers every view's every shard");
    for (script, needle) in [
        ("deconvolve.sbatch", "#SBATCH --mem="),
        ("merge.sbatch", "#SBATCH --mem="),
        ("submit.sh", "--dependency=afterok"),
    ] {
        let text = std::fs::read_to_string(docs.join(script)).unwrap();
        assert!(text.contains(needle), "{script} has {needle}");
        let syntax = std::process::Command::new("bash").arg("-n").arg(docs.join(script)).status().unwrap();
        assert!(syntax.success(), "{script} parses as bash");
    }
    let d = tempfile::tempdir().unwrap();
    let ex = experiment(d.path());
    // The settings in the experiment file, where a job script leaves them.
    let text = std::fs::read_to_string(ex.join("experiment.toml")).unwrap();
    std::fs::write(ex.join("sharded.toml"), format!("{text}\n[correlation]\nwindow = 60\npairs = 10\n")).unwrap();
    xrheo(&ex, &["deconvolve", "--experiment", "sharded.toml", "--out", "whole/sharded.h5"]).ok();
    let bin = Path::new(env!("CARGO_BIN_EXE_xrheo")).parent().unwrap().to_path_buf();
    let path =
        std::env::join_paths(std::iter::once(bin).chain(std::env::split_paths(&std::env::var_os("PATH").unwrap())))
            .unwrap();
    // The scheduler's part: every task of the array with its id, then the join after them.
    let run = |script: &str, id: Option<usize>| {
        let mut c = std::process::Command::new("bash");
        c.arg(docs.join(script)).current_dir(&ex).env("PATH", &path);
        c.envs([("EXPERIMENT", "sharded.toml"), ("VIEWS", "x y"), ("SHARDS", "3"), ("OUT", "slurm")]);
        c.envs([("SLURM_CPUS_PER_TASK", "2"), ("PDFS", "slurm.h5"), ("VELOCITY", "slurm.vti")]);
        match id {
            Some(id) => c.env("SLURM_ARRAY_TASK_ID", id.to_string()),
            None => c.env_remove("SLURM_ARRAY_TASK_ID"),
        };
        let out = c.output().unwrap();
        (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
    };
    for id in 0..2 * 3 {
        let (code, err) = run("deconvolve.sbatch", Some(id));
        assert_eq!(code, Some(0), "task {id}: {err}");
    }
    assert_eq!(std::fs::read_dir(ex.join("slurm")).unwrap().count(), 6);
    let (code, err) = run("deconvolve.sbatch", Some(6));
    assert_eq!(code, Some(2), "a task past the array is refused: {err}");
    assert_eq!(run("deconvolve.sbatch", None).0, Some(1), "outside an array the script stops");
    let (code, err) = run("merge.sbatch", None);
    assert_eq!(code, Some(0), "{err}");
    assert_same_file(&ex.join("whole/sharded.h5"), &ex.join("slurm.h5"));
    assert!(ex.join("slurm.vti").is_file());
}
