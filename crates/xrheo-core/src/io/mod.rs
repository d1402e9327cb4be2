//! File formats: stacks (TIFF, HDF5), experiment and scene files (TOML), VTK ImageData,
//! LIGGGHTS/LAMMPS dumps, PNG/SVG pictures. Each optional format sits behind its cargo feature.
//!
//! Every writer here writes to a temporary name in the destination folder and renames on
//! success ([`atomic_write`]), so a failed run never leaves a half-written file.

pub mod config;
pub mod dump;
#[cfg(feature = "hdf5")]
pub mod hdf5;
pub mod images;
#[cfg(feature = "hdf5")]
pub mod pdfs;
#[cfg(feature = "plot")]
pub mod picture;
#[cfg(feature = "tiff")]
pub mod tiff;
#[cfg(feature = "vtk")]
pub mod vtk;

use crate::error::{Error, Result};
use crate::stack::FrameSource;
use std::path::{Path, PathBuf};

/// Writes `path` through `write(tmp)` on a temporary sibling, renamed onto `path` only
/// when `write` succeeds; the temporary file is removed on failure.
///
/// # Errors
/// The writer's error, or [`Error::Io`] from the rename.
pub fn atomic_write(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !dir.is_dir() {
        return Err(Error::file(dir, "the output folder does not exist"));
    }
    let name = path.file_name().ok_or_else(|| Error::file(path, "expected a file name"))?;
    let tmp = dir.join(format!(".{}.tmp-{}", name.to_string_lossy(), std::process::id()));
    match write(&tmp) {
        Ok(()) => std::fs::rename(&tmp, path).map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            Error::io(path, e)
        }),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

/// How a stack is named in an experiment file.
#[derive(Debug, Clone, PartialEq)]
pub enum StackLocation {
    /// A multi-page TIFF file.
    TiffFile(PathBuf),
    /// A folder of single-page TIFF files, read in natural order.
    TiffFolder(PathBuf),
    /// `file.h5:/dataset`, a 3-D dataset `frames × rows × columns`.
    Hdf5 {
        /// The file.
        file: PathBuf,
        /// The dataset path inside it.
        dataset: String,
    },
}

impl StackLocation {
    /// Parses `spec` relative to `base` (the experiment file's folder).
    pub fn parse(spec: &str, base: &Path) -> StackLocation {
        for ext in [".h5:", ".hdf5:", ".hdf:"] {
            if let Some(i) = spec.find(ext) {
                let (f, d) = spec.split_at(i + ext.len() - 1);
                return StackLocation::Hdf5 { file: base.join(f), dataset: d[1..].to_string() };
            }
        }
        let p = base.join(spec);
        if p.is_dir() { StackLocation::TiffFolder(p) } else { StackLocation::TiffFile(p) }
    }
}

/// Opens a stack for streaming.
///
/// # Errors
/// [`Error::File`] / [`Error::Io`] naming the file; [`Error::Invalid`] when the format's
/// feature is not compiled in.
pub fn open_stack(loc: &StackLocation) -> Result<Box<dyn FrameSource>> {
    match loc {
        #[cfg(feature = "tiff")]
        StackLocation::TiffFile(p) => Ok(Box::new(tiff::TiffStack::open_file(p)?)),
        #[cfg(feature = "tiff")]
        StackLocation::TiffFolder(p) => Ok(Box::new(tiff::TiffStack::open_folder(p)?)),
        #[cfg(feature = "hdf5")]
        StackLocation::Hdf5 { file, dataset } => Ok(Box::new(hdf5::Hdf5Stack::open(file, dataset)?)),
        #[allow(unreachable_patterns)]
        other => Err(Error::invalid(
            "stack",
            format!("{other:?}: this build of xrheo-core lacks the feature for this format"),
        )),
    }
}

/// Natural ("human") ordering of file names: `f2.tif` before `f10.tif`.
pub fn natural_cmp(a: &str, b: &str) -> std::cmp::Ordering {
    fn chunks(s: &str) -> Vec<(bool, String)> {
        let mut out: Vec<(bool, String)> = Vec::new();
        for ch in s.chars() {
            let d = ch.is_ascii_digit();
            match out.last_mut() {
                Some((dd, v)) if *dd == d => v.push(ch),
                _ => out.push((d, ch.to_string())),
            }
        }
        out
    }
    let (ca, cb) = (chunks(a), chunks(b));
    for (x, y) in ca.iter().zip(cb.iter()) {
        let o = match (x.0, y.0) {
            (true, true) => {
                let (tx, ty) = (x.1.trim_start_matches('0'), y.1.trim_start_matches('0'));
                tx.len().cmp(&ty.len()).then_with(|| tx.cmp(ty))
            }
            _ => x.1.cmp(&y.1),
        };
        if o != std::cmp::Ordering::Equal {
            return o;
        }
    }
    ca.len().cmp(&cb.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn natural_order() {
        let mut v = vec!["f10.tif", "f2.tif", "f1.tif"];
        v.sort_by(|a, b| natural_cmp(a, b));
        assert_eq!(v, ["f1.tif", "f2.tif", "f10.tif"]);
    }

    #[test]
    fn atomic_write_leaves_nothing_on_failure() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("out.bin");
        let r = atomic_write(&p, |tmp| {
            std::fs::write(tmp, b"partial").unwrap();
            Err(Error::invalid("x", "fail"))
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 0);
    }

    #[test]
    fn hdf5_location_parses() {
        let l = StackLocation::parse("a/x.h5:/frames", Path::new("/b"));
        assert_eq!(l, StackLocation::Hdf5 { file: "/b/a/x.h5".into(), dataset: "/frames".into() });
    }
}
