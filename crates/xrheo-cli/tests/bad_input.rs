//! Bad input through the real binary: non-zero exit (2), a one-line message naming the file
//! and what was expected, no panic, and no output left behind.

mod util;

use std::path::{Path, PathBuf};
use util::xrheo;

fn example() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/example_scene.toml")
}

fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

#[test]
fn unknown_scene_key_is_an_error_naming_file_and_key() {
    let d = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(example()).unwrap().replace("[scene]\n", "[scene]\nframez = 3\n");
    std::fs::write(d.path().join("s.toml"), text).unwrap();
    let r = xrheo(d.path(), &["project", "--scene", "s.toml", "--out", "out"]);
    util::Run::input_error(&r, &["s.toml", "unknown field `framez`"]);
    assert!(files(&d.path().join("out")).is_empty(), "no output on error");
}

#[test]
fn non_orthogonal_view_is_rejected() {
    let d = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(example()).unwrap().replacen("columns = \"+Y\"", "columns = \"+X\"", 1);
    std::fs::write(d.path().join("s.toml"), text).unwrap();
    let r = xrheo(d.path(), &["project", "--scene", "s.toml", "--out", "out"]);
    util::Run::input_error(&r, &["s.toml", "not orthogonal"]);
}

/// Renders the example once into `dir/ex`.
fn rendered(dir: &Path) -> PathBuf {
    let r = xrheo(dir, &["project", "--scene", example().to_str().unwrap(), "--out", "ex"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    dir.join("ex")
}

#[test]
fn missing_stack_and_short_stack_and_grid_mismatch() {
    let d = tempfile::tempdir().unwrap();
    let ex = rendered(d.path());
    // Too many pairs for the stack.
    let r = xrheo(
        &ex,
        &["deconvolve", "--experiment", "experiment.toml", "--out", "pdfs.h5", "--window", "60", "--pairs", "80"],
    );
    util::Run::input_error(&r, &["x.tif", "frames", "--pairs"]);
    assert!(!ex.join("pdfs.h5").exists());
    // A missing stack file.
    std::fs::rename(ex.join("y.tif"), ex.join("y_moved.tif")).unwrap();
    let r = xrheo(
        &ex,
        &["deconvolve", "--experiment", "experiment.toml", "--out", "pdfs.h5", "--window", "60", "--pairs", "10"],
    );
    assert!(r.code != 0 && r.stderr.contains("y.tif"), "{}", r.stderr);
    std::fs::rename(ex.join("y_moved.tif"), ex.join("y.tif")).unwrap();
    // PDFs from another experiment (different grid) given to match.
    let r = xrheo(
        &ex,
        &[
            "deconvolve",
            "--experiment",
            "experiment.toml",
            "--out",
            "pdfs.h5",
            "--window",
            "60",
            "--pairs",
            "10",
            "--max-shift",
            "12",
        ],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    // The per-window edge diagnostics are in the file, one finite share per window. Read from
    // a copy: HDF5 opens without O_CLOEXEC, and a child spawned meanwhile must not inherit a
    // lock on the file the commands below use.
    std::fs::copy(ex.join("pdfs.h5"), ex.join("readback.h5")).unwrap();
    {
        let f = hdf5::File::open(ex.join("readback.h5")).unwrap();
        let v = f.group("views/x").unwrap();
        let mass: Vec<f64> = v.dataset("edge_mass").unwrap().read_raw().unwrap();
        let peak: Vec<f64> = v.dataset("edge_peak").unwrap().read_raw().unwrap();
        assert_eq!(mass.len(), peak.len());
        assert!(peak.iter().chain(&mass).all(|x| (0.0..=1.0).contains(x)), "{mass:?} {peak:?}");
        // The sampling error of each usable window's mean, (rows, columns) in px per lag:
        // finite and below a pixel where the PDF is usable, NaN (not estimated) elsewhere.
        let se = v.dataset("sampling_error").unwrap().read_2d::<f64>().unwrap();
        assert_eq!(se.dim(), (mass.len(), 2));
        let meta: serde_json::Value =
            serde_json::from_str(v.attr("meta").unwrap().read_scalar::<hdf5::types::VarLenUnicode>().unwrap().as_str())
                .unwrap();
        for (row, usable) in se.outer_iter().zip(meta["usable"].as_array().unwrap()) {
            if usable.as_bool().unwrap() {
                assert!(row.iter().all(|e| (0.0..1.0).contains(e)), "{se:?}");
            } else {
                assert!(row.iter().all(|e| e.is_nan()), "{se:?}");
            }
        }
    }
    // A `sampling_error` of another shape is a damaged file, not a file without errors.
    std::fs::copy(ex.join("pdfs.h5"), ex.join("damaged.h5")).unwrap();
    {
        let f = hdf5::File::open_rw(ex.join("damaged.h5")).unwrap();
        let v = f.group("views/x").unwrap();
        let n = v.dataset("sampling_error").unwrap().shape()[0];
        v.unlink("sampling_error").unwrap();
        v.new_dataset::<f64>()
            .shape((n, 3))
            .create("sampling_error")
            .unwrap()
            .write(&ndarray::Array2::<f64>::zeros((n, 3)))
            .unwrap();
    }
    let r = xrheo(&ex, &["match", "--experiment", "experiment.toml", "--pdfs", "damaged.h5", "--out", "v.vti"]);
    util::Run::input_error(&r, &["damaged.h5", "views/x", "sampling_error"]);
    assert!(!ex.join("v.vti").exists());
    let other = std::fs::read_to_string(ex.join("experiment.toml")).unwrap().replacen(
        "    9,\n    9,\n    9,\n",
        "    7,\n    7,\n    7,\n",
        1,
    );
    std::fs::write(ex.join("other.toml"), other).unwrap();
    let r = xrheo(&ex, &["match", "--experiment", "other.toml", "--pdfs", "pdfs.h5", "--out", "v.vti"]);
    util::Run::input_error(&r, &["pdfs.h5", "another experiment"]);
    assert!(!ex.join("v.vti").exists());
    // And the right experiment works.
    let r = xrheo(
        &ex,
        &[
            "match",
            "--experiment",
            "experiment.toml",
            "--pdfs",
            "pdfs.h5",
            "--out",
            "v.vti",
            "--paths",
            "200",
            "--best",
            "10",
        ],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(ex.join("v.vti").exists());
}

#[test]
fn zero_pixel_names_file_and_frame() {
    let d = tempfile::tempdir().unwrap();
    let ex = rendered(d.path());
    // Rewrite x.tif with a zero pixel in frame 3 (via the core writer).
    let mut src = xrheo_core::io::tiff::TiffStack::open_file(&ex.join("x.tif")).unwrap();
    use xrheo_core::stack::FrameSource;
    let frames: Vec<_> = (0..src.len())
        .map(|k| {
            let mut f = src.frame(k).unwrap();
            if k == 3 {
                f[[10, 12]] = 0.0;
            }
            Ok(f)
        })
        .collect();
    xrheo_core::io::tiff::write_stack(&ex.join("x.tif"), xrheo_core::io::tiff::TiffFormat::F32, frames.into_iter())
        .unwrap();
    let r = xrheo(
        &ex,
        &[
            "deconvolve",
            "--experiment",
            "experiment.toml",
            "--out",
            "pdfs.h5",
            "--window",
            "60",
            "--pairs",
            "10",
            "--views",
            "x",
        ],
    );
    util::Run::input_error(&r, &["x.tif: frame 3", "row 10, column 12", "positive"]);
}

// ---- The rest of the corpus: stacks, pixels, experiments and dumps. ----

use xrheo_core::io::tiff::TiffStack;
use xrheo_core::stack::FrameSource as _;

/// A `w`×`h` textured u16 frame (values 1000..=1999, never zero).
fn texture(w: usize, h: usize, seed: usize) -> Vec<u16> {
    (0..w * h).map(|i| (1000 + (i * 7919 + seed * 104_729) % 1000) as u16).collect()
}

/// Runs `args` in `dir` and checks the input-error contract, including that the folder holds
/// exactly the files it held before (nothing written, nothing half-written).
fn rejects(dir: &Path, args: &[&str], needles: &[&str]) -> String {
    let before = files(dir);
    let r = xrheo(dir, args);
    util::Run::input_error(&r, needles);
    assert_eq!(files(dir), before, "output left behind by {args:?}");
    assert_eq!(r.stderr.trim().lines().count(), 1, "one-line message: {}", r.stderr);
    r.stderr
}

/// A little-endian, one-page, uncompressed TIFF written by hand, for what the `tiff` encoder
/// cannot write (tiles, 1-bit): `tags` are `(tag, type, value)` with one value each, `blocks`
/// the strips (tags 273/279) or tiles (324/325).
fn handmade_tiff(tags: &[(u16, u16, u32)], blocks: &[Vec<u8>], tiled: bool) -> Vec<u8> {
    let mut out = b"II*\0\0\0\0\0".to_vec();
    let mut offsets = Vec::new();
    for b in blocks {
        offsets.push(out.len() as u32);
        out.extend(b);
    }
    let mut array = |v: &[u32]| {
        let at = out.len() as u32;
        v.iter().for_each(|x| out.extend(x.to_le_bytes()));
        at
    };
    let counts: Vec<u32> = blocks.iter().map(|b| b.len() as u32).collect();
    let (off, cnt) = if blocks.len() == 1 { (offsets[0], counts[0]) } else { (array(&offsets), array(&counts)) };
    let ifd = out.len() as u32;
    out[4..8].copy_from_slice(&ifd.to_le_bytes());
    let (ot, ct) = if tiled { (324, 325) } else { (273, 279) };
    let mut all: Vec<(u16, u16, u32, u32)> = tags.iter().map(|&(t, ty, v)| (t, ty, 1, v)).collect();
    all.push((ot, 4, blocks.len() as u32, off));
    all.push((ct, 4, blocks.len() as u32, cnt));
    all.sort_by_key(|e| e.0);
    out.extend((all.len() as u16).to_le_bytes());
    for (t, ty, n, v) in all {
        out.extend(t.to_le_bytes());
        out.extend(ty.to_le_bytes());
        out.extend(n.to_le_bytes());
        out.extend(v.to_le_bytes());
    }
    out.extend(0u32.to_le_bytes());
    out
}

const SHORT: u16 = 3;

/// Gray tags of a `w`×`h` image with `bits` per sample.
fn gray_tags(w: u32, h: u32, bits: u32) -> Vec<(u16, u16, u32)> {
    vec![(256, SHORT, w), (257, SHORT, h), (258, SHORT, bits), (259, SHORT, 1), (262, SHORT, 1), (277, SHORT, 1)]
}

/// A 40×36 16-bit image in 16×16 tiles (the last column and row of tiles padded).
fn tiled_tiff(pixels: &[u16]) -> Vec<u8> {
    let (w, h, t) = (40usize, 36usize, 16usize);
    let mut blocks = Vec::new();
    for tr in 0..h.div_ceil(t) {
        for tc in 0..w.div_ceil(t) {
            let mut b = Vec::with_capacity(t * t * 2);
            for r in tr * t..(tr + 1) * t {
                for c in tc * t..(tc + 1) * t {
                    let v = if r < h && c < w { pixels[r * w + c] } else { 0 };
                    b.extend(v.to_le_bytes());
                }
            }
            blocks.push(b);
        }
    }
    let mut tags = gray_tags(w as u32, h as u32, 16);
    tags.extend([(322, SHORT, t as u32), (323, SHORT, t as u32)]);
    handmade_tiff(&tags, &blocks, true)
}

fn write_gray16(path: &Path, big: bool, frames: &[Vec<u16>], w: u32, h: u32) {
    use tiff::encoder::{TiffEncoder, colortype::Gray16};
    let f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    if big {
        let mut e = TiffEncoder::new_big(f).unwrap();
        frames.iter().for_each(|fr| e.write_image::<Gray16>(w, h, fr).unwrap());
    } else {
        let mut e = TiffEncoder::new(f).unwrap();
        frames.iter().for_each(|fr| e.write_image::<Gray16>(w, h, fr).unwrap());
    }
}

fn frame_values(path: &Path, k: usize) -> Vec<u16> {
    TiffStack::open_file(path).unwrap().frame(k).unwrap().iter().map(|&v| v as u16).collect()
}

#[test]
fn bigtiff_and_tiled_tiff_are_read_exactly() {
    let d = tempfile::tempdir().unwrap();
    // BigTIFF (64-bit offsets: what a 5.9 GB stack needs), three pages.
    let frames: Vec<Vec<u16>> = (0..3).map(|k| texture(64, 56, k)).collect();
    write_gray16(&d.path().join("big.tif"), true, &frames, 64, 56);
    let mut s = TiffStack::open_file(&d.path().join("big.tif")).unwrap();
    assert_eq!((s.len(), s.shape()), (3, [56, 64]));
    for (k, f) in frames.iter().enumerate() {
        assert_eq!(s.frame(k).unwrap().iter().map(|&v| v as u16).collect::<Vec<_>>(), *f, "BigTIFF page {k}");
    }
    // Tiled, with partial edge tiles.
    let px = texture(40, 36, 5);
    std::fs::write(d.path().join("tiled.tif"), tiled_tiff(&px)).unwrap();
    assert_eq!(frame_values(&d.path().join("tiled.tif"), 0), px, "tiled TIFF");
    // And the binary takes both.
    let r = xrheo(d.path(), &["fabric", "big.tif", "--out", "big.vti", "--patch", "32"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(d.path().join("big.vti").exists());
}

#[test]
fn unusable_tiffs_name_the_file_page_and_expectation() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    // RGB.
    {
        use tiff::encoder::{TiffEncoder, colortype::RGB8};
        let mut e = TiffEncoder::new(std::fs::File::create(p.join("rgb.tif")).unwrap()).unwrap();
        e.write_image::<RGB8>(64, 64, &vec![7u8; 64 * 64 * 3]).unwrap();
    }
    let m = rejects(p, &["fabric", "rgb.tif", "--out", "o.vti"], &["rgb.tif", "page 0", "RGB", "expected"]);
    eprintln!("rgb: {m}");
    // 1-bit.
    let mut tags = gray_tags(64, 64, 1);
    tags.push((278, SHORT, 64));
    std::fs::write(p.join("bits.tif"), handmade_tiff(&tags, &[vec![0b1010_1010; 8 * 64]], false)).unwrap();
    let m = rejects(p, &["fabric", "bits.tif", "--out", "o.vti"], &["bits.tif", "page 0", "Gray(1)", "expected"]);
    eprintln!("1-bit: {m}");
    // Signed 16-bit.
    {
        use tiff::encoder::{TiffEncoder, colortype::GrayI16};
        let mut e = TiffEncoder::new(std::fs::File::create(p.join("signed.tif")).unwrap()).unwrap();
        e.write_image::<GrayI16>(64, 64, &vec![-3i16; 64 * 64]).unwrap();
    }
    let m = rejects(p, &["fabric", "signed.tif", "--out", "o.vti"], &["signed.tif", "page 0", "expected"]);
    eprintln!("signed: {m}");
    // Truncated: a four-page stack cut inside its pixel data, and one cut inside its header.
    let frames: Vec<Vec<u16>> = (0..4).map(|k| texture(64, 64, k)).collect();
    write_gray16(&p.join("full.tif"), false, &frames, 64, 64);
    let bytes = std::fs::read(p.join("full.tif")).unwrap();
    std::fs::remove_file(p.join("full.tif")).unwrap();
    std::fs::write(p.join("cut.tif"), &bytes[..bytes.len() * 3 / 5]).unwrap();
    let m = rejects(p, &["fabric", "cut.tif", "--out", "o.vti"], &["cut.tif", "page 2", "truncated"]);
    eprintln!("truncated: {m}");
    std::fs::write(p.join("stub.tif"), &bytes[..6]).unwrap();
    let m = rejects(p, &["fabric", "stub.tif", "--out", "o.vti"], &["stub.tif", "TIFF", "truncated"]);
    eprintln!("stub: {m}");
    // A page that claims 60000 × 60000 pixels (7.2 GB): refused before any allocation.
    let huge =
        handmade_tiff(&[gray_tags(60_000, 60_000, 16), vec![(278, SHORT, 60_000)]].concat(), &[vec![1; 64]], false);
    std::fs::write(p.join("huge.tif"), huge).unwrap();
    let m = rejects(p, &["fabric", "huge.tif", "--out", "o.vti"], &["huge.tif", "page 0", "larger than 512 MiB"]);
    eprintln!("huge: {m}");
    // Not a TIFF at all.
    std::fs::write(p.join("text.tif"), "hello").unwrap();
    let m = rejects(p, &["fabric", "text.tif", "--out", "o.vti"], &["text.tif", "not a readable TIFF"]);
    eprintln!("text: {m}");
}

#[test]
fn tiff_folders_empty_or_of_mixed_sizes_are_rejected() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    std::fs::create_dir(p.join("empty")).unwrap();
    std::fs::write(p.join("empty/notes.txt"), "no frames here").unwrap();
    let m = rejects(p, &["fabric", "empty", "--out", "o.vti"], &["empty", "no .tif or .tiff files"]);
    eprintln!("empty folder: {m}");
    std::fs::create_dir(p.join("mixed")).unwrap();
    for (k, (w, h)) in [(64, 64), (64, 64), (64, 60)].into_iter().enumerate() {
        write_gray16(&p.join(format!("mixed/f{k}.tif")), false, &[texture(w, h, k)], w as u32, h as u32);
    }
    let m = rejects(p, &["fabric", "mixed", "--out", "o.vti"], &["f2.tif", "frame 2", "64", "60"]);
    eprintln!("mixed sizes: {m}");
}

#[test]
fn bad_hdf5_datasets_name_file_and_dataset() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    // HDF5 opens files without O_CLOEXEC and holds an flock on them: an `xrheo` child that
    // another test thread spawns while this file is open inherits the descriptor and keeps
    // the lock for its whole run, so the reader below would fail with "unable to lock file"
    // (seen once in CI). Build the file under another name and read a plain copy of it.
    {
        let f = hdf5::File::create(p.join("build.h5")).unwrap();
        f.new_dataset_builder().with_data(&ndarray::Array2::<u16>::from_elem((64, 64), 9)).create("flat").unwrap();
        f.new_dataset_builder()
            .with_data(&ndarray::Array3::<bool>::from_elem((2, 64, 64), true))
            .create("flags")
            .unwrap();
        f.close().unwrap();
    }
    std::fs::copy(p.join("build.h5"), p.join("s.h5")).unwrap();
    let m = rejects(p, &["fabric", "s.h5:/missing", "--out", "o.vti"], &["s.h5", "no dataset `/missing`"]);
    eprintln!("missing dataset: {m}");
    let m = rejects(p, &["fabric", "s.h5:/flat", "--out", "o.vti"], &["s.h5", "`/flat`", "rank 2", "expected 3-D"]);
    eprintln!("wrong rank: {m}");
    let m =
        rejects(p, &["fabric", "s.h5:/flags", "--out", "o.vti"], &["s.h5", "`/flags`", "expected integer or float"]);
    eprintln!("wrong type: {m}");
    std::fs::write(p.join("fake.h5"), "not hdf5").unwrap();
    let m = rejects(p, &["fabric", "fake.h5:/x", "--out", "o.vti"], &["fake.h5", "HDF5"]);
    eprintln!("not HDF5: {m}");
}

/// Rewrites frame 3 of `ex/x.tif` with `value` at (10, 12).
fn poison(ex: &Path, value: f32) {
    let mut src = TiffStack::open_file(&ex.join("x.tif")).unwrap();
    let frames: Vec<_> = (0..src.len())
        .map(|k| {
            let mut f = src.frame(k).unwrap();
            if k == 3 {
                f[[10, 12]] = value;
            }
            Ok(f)
        })
        .collect();
    xrheo_core::io::tiff::write_stack(&ex.join("x.tif"), xrheo_core::io::tiff::TiffFormat::F32, frames.into_iter())
        .unwrap();
}

#[test]
fn non_finite_and_negative_pixels_name_file_frame_and_pixel() {
    let d = tempfile::tempdir().unwrap();
    let ex = rendered(d.path());
    let args = ["deconvolve", "--experiment", "experiment.toml", "--out", "pdfs.h5", "--window", "60", "--views", "x"];
    for (v, shown) in [(f32::NAN, "NaN"), (f32::INFINITY, "inf"), (-1.0, "-1")] {
        poison(&ex, v);
        let m = rejects(&ex, &args, &["x.tif: frame 3", "row 10, column 12", shown, "finite and positive"]);
        eprintln!("{shown} pixel: {m}");
    }
    // Fabric needs no log, but still no non-finite pixel.
    poison(&ex, f32::NAN);
    let m = rejects(&ex, &["fabric", "x.tif", "--out", "f.vti"], &["x.tif", "frame 3", "NaN", "finite"]);
    eprintln!("fabric NaN: {m}");
}

/// The rendered example's experiment with `edit` applied, written as `name`.
fn edited(ex: &Path, name: &str, edit: impl Fn(String) -> String) {
    let text = std::fs::read_to_string(ex.join("experiment.toml")).unwrap();
    let new = edit(text.clone());
    assert_ne!(new, text, "the edit for {name} changed nothing");
    std::fs::write(ex.join(name), new).unwrap();
}

#[test]
fn bad_experiments_name_file_and_key() {
    let d = tempfile::tempdir().unwrap();
    let ex = rendered(d.path());
    let run = |name: &str, needles: &[&str]| {
        let m = rejects(&ex, &["deconvolve", "--experiment", name, "--out", "pdfs.h5", "--window", "60"], needles);
        eprintln!("{name}: {m}");
    };
    edited(&ex, "unknown.toml", |t| t.replace("[time]\n", "[time]\nframe_rate = 1\n"));
    run("unknown.toml", &["unknown.toml", "unknown field `frame_rate`", "expected"]);
    edited(&ex, "unknown_table.toml", |t| format!("{t}\n[correlation]\nwindow = 60\npairz = 3\n"));
    run("unknown_table.toml", &["unknown_table.toml", "unknown field `pairz`"]);
    edited(&ex, "oblique.toml", |t| t.replacen("columns = \"+Y\"", "columns = \"+X\"", 1));
    run("oblique.toml", &["oblique.toml", "not orthogonal"]);
    edited(&ex, "outside.toml", |t| {
        t.replace("    0.0,\n]\nupper", "    100.0,\n]\nupper").replace("    40.0,\n]\ncells", "    140.0,\n]\ncells")
    });
    run("outside.toml", &["outside.toml", "views[0] `x`", "outside the 201×201 image", "expected the grid inside"]);
    // A grid larger than the views: its top cells have no window.
    edited(&ex, "uncovered.toml", |t| t.replace("    40.0,\n]\ncells", "    60.0,\n]\ncells"));
    run("uncovered.toml", &["uncovered.toml", "grid cell [0, 0, 8]", "outside"]);
    edited(&ex, "empty_mask.toml", |t| t.replacen("radius = 20.0\n", "radius = 0.0\n", 1));
    run("empty_mask.toml", &["empty_mask.toml", "mask", "empty"]);
    edited(&ex, "far_mask.toml", |t| t.replacen("    0.0,\n    0.0,\n]\nradius", "    90.0,\n    0.0,\n]\nradius", 1));
    run("far_mask.toml", &["far_mask.toml", "mask", "no grid cell centre"]);
    edited(&ex, "dt.toml", |t| t.replace("dt = 0.1", "dt = -0.1"));
    run("dt.toml", &["dt.toml", "time.dt", "positive"]);
    edited(&ex, "views.toml", |t| t.replace("name = \"y\"", "name = \"x\""));
    run("views.toml", &["views.toml", "duplicate view name"]);
}

#[test]
fn bad_dumps_name_file_and_line() {
    let d = tempfile::tempdir().unwrap();
    let ex = rendered(d.path());
    let good = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS ff ff ff\n-20 20\n-20 20\n0 40\n\
                ITEM: ATOMS id type x y z vx vy vz radius\n1 1 0 0 10 1 0 0 1\n2 1 5 0 20 0 1 0 1\n";
    std::fs::write(ex.join("good.dump"), good).unwrap();
    let r = xrheo(&ex, &["coarse-grain", "--dump", "good.dump", "--experiment", "experiment.toml", "--out", "g.vti"]);
    assert_eq!(r.code, 0, "the good dump: {}", r.stderr);
    std::fs::remove_file(ex.join("g.vti")).unwrap();
    let cases = [
        (
            "nocol.dump",
            good.replace(" z vx", " vx").replace(" 10 1 0 0 1\n", " 1 0 0 1\n"),
            vec!["nocol.dump:9", "missing column"],
        ),
        ("short.dump", good.replace("2 1 5 0 20 0 1 0 1", "2 1 5 0"), vec!["short.dump:11", "4 values, expected 9"]),
        ("few.dump", good.replace("ATOMS\n2\n", "ATOMS\n3\n"), vec!["few.dump", "NUMBER OF ATOMS is 3"]),
        ("many.dump", good.replace("ATOMS\n2\n", "ATOMS\n1\n"), vec!["many.dump:11", "more atom lines follow"]),
        (
            "huge.dump",
            good.replace("ATOMS\n2\n", "ATOMS\n900000000000000000\n"),
            vec!["huge.dump", "NUMBER OF ATOMS is 9"],
        ),
        ("nan.dump", good.replace("5 0 20", "5 nan 20"), vec!["nan.dump:11", "column `y`", "not a finite number"]),
        ("head.dump", good.replace("ITEM: TIMESTEP\n0\n", "ITEM: TIMESTEP\nzero\n"), vec!["head.dump:2", "timestep"]),
    ];
    for (name, text, needles) in cases {
        std::fs::write(ex.join(name), text).unwrap();
        let m = rejects(
            &ex,
            &["coarse-grain", "--dump", name, "--experiment", "experiment.toml", "--out", "c.vti"],
            &needles,
        );
        eprintln!("{name}: {m}");
    }
}

#[test]
fn windows_and_patches_larger_than_the_image_name_both_sizes_and_the_stack() {
    let d = tempfile::tempdir().unwrap();
    // The example scene seen by two 64×64 px detectors of 0.7 mm pixels.
    let text = std::fs::read_to_string(example())
        .unwrap()
        .replace("frames = 60", "frames = 6")
        .replace("pixel_size = 0.2", "pixel_size = 0.7")
        .replace("size = [201, 201]", "size = [64, 64]")
        .replace("origin = [-20.0, 40.0]", "origin = [-22.05, 42.05]")
        .replace("origin = [20.0, 40.0]", "origin = [22.05, 42.05]");
    std::fs::write(d.path().join("small.toml"), text).unwrap();
    let r = xrheo(d.path(), &["project", "--scene", "small.toml", "--out", "ex"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let ex = d.path().join("ex");
    let r = xrheo(&ex, &["deconvolve", "--experiment", "experiment.toml", "--out", "pdfs.h5", "--pairs", "2"]);
    util::Run::input_error(&r, &["x.tif", "180×180 px interrogation windows are larger than the 64×64 px image"]);
    assert!(!ex.join("pdfs.h5").exists());
    let r = xrheo(&ex, &["fabric", "x.tif", "--out", "f.vti", "--patch", "96"]);
    util::Run::input_error(&r, &["x.tif", "96 px patches do not fit a 64×64 image"]);
    assert!(!ex.join("f.vti").exists());
}
