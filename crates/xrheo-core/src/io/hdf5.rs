//! HDF5 stacks: a 3-D dataset `frames × rows × columns`, read one frame (hyperslab) at a time,
//! written chunked one frame per chunk.

use crate::error::{Error, Result};
use crate::stack::FrameSource;
use ndarray::{Array2, s};
use std::path::{Path, PathBuf};

/// An HDF5 dataset opened for streaming.
pub struct Hdf5Stack {
    path: PathBuf,
    dataset_name: String,
    ds: hdf5::Dataset,
    n: usize,
    shape: [usize; 2],
}

/// Converts an HDF5 error on `path` into the crate's error.
pub(crate) fn h5err(path: &Path, what: &str, e: hdf5::Error) -> Error {
    Error::file(path, format!("{what}: {e}"))
}

impl Hdf5Stack {
    /// Opens `dataset` in `path`; it must be 3-D with a numeric type.
    ///
    /// # Errors
    /// [`Error::File`] naming file and dataset when missing, of the wrong rank or type.
    pub fn open(path: &Path, dataset: &str) -> Result<Self> {
        if !path.is_file() {
            return Err(Error::file(path, "no such HDF5 file"));
        }
        let f = hdf5::File::open(path).map_err(|e| h5err(path, "cannot open as HDF5", e))?;
        let ds = f.dataset(dataset).map_err(|_| Error::file(path, format!("no dataset `{dataset}`")))?;
        let sh = ds.shape();
        if sh.len() != 3 {
            return Err(Error::file(
                path,
                format!(
                    "dataset `{dataset}` has rank {} (shape {sh:?}): expected 3-D frames × rows × columns",
                    sh.len()
                ),
            ));
        }
        let dt = ds.dtype().map_err(|e| h5err(path, dataset, e))?;
        let desc = dt.to_descriptor().map_err(|e| h5err(path, dataset, e))?;
        use hdf5::types::TypeDescriptor as T;
        if !matches!(desc, T::Integer(_) | T::Unsigned(_) | T::Float(_)) {
            return Err(Error::file(
                path,
                format!("dataset `{dataset}` has type {desc:?}: expected integer or float pixels"),
            ));
        }
        Ok(Hdf5Stack { path: path.into(), dataset_name: dataset.into(), ds, n: sh[0], shape: [sh[1], sh[2]] })
    }
}

impl FrameSource for Hdf5Stack {
    fn len(&self) -> usize {
        self.n
    }
    fn shape(&self) -> [usize; 2] {
        self.shape
    }
    fn frame(&mut self, k: usize) -> Result<Array2<f32>> {
        if k >= self.n {
            return Err(Error::Frame {
                source_name: self.name(),
                frame: k,
                msg: format!("out of range: the stack has {} frames", self.n),
            });
        }
        self.ds.read_slice_2d::<f32, _>(s![k, .., ..]).map_err(|e| Error::Frame {
            source_name: self.name(),
            frame: k,
            msg: e.to_string(),
        })
    }
    fn name(&self) -> String {
        format!("{}:{}", self.path.display(), self.dataset_name)
    }
}

/// Writes frames to a new HDF5 file as dataset `dataset` (f32, chunked one frame per
/// chunk), streaming; atomic.
///
/// # Errors
/// [`Error::File`] naming the output; any error from `frames`.
pub fn write_stack(
    path: &Path,
    dataset: &str,
    shape: [usize; 2],
    n: usize,
    frames: impl Iterator<Item = Result<Array2<f32>>>,
) -> Result<usize> {
    let mut written = 0;
    super::atomic_write(path, |tmp| {
        let f = hdf5::File::create(tmp).map_err(|e| h5err(path, "create", e))?;
        let ds = f
            .new_dataset::<f32>()
            .chunk((1, shape[0], shape[1]))
            .shape((n, shape[0], shape[1]))
            .create(dataset)
            .map_err(|e| h5err(path, dataset, e))?;
        for (k, fr) in frames.enumerate() {
            let fr = fr?;
            if fr.dim() != (shape[0], shape[1]) || k >= n {
                return Err(Error::Frame {
                    source_name: path.display().to_string(),
                    frame: k,
                    msg: format!("shape {:?}, expected {shape:?} and at most {n} frames", fr.dim()),
                });
            }
            ds.write_slice(&fr, s![k, .., ..]).map_err(|e| h5err(path, dataset, e))?;
            written += 1;
        }
        Ok(())
    })?;
    Ok(written)
}

/// Writes per-frame fabric tensors `[frames, rows, columns, 2]` (`T_cc`, `T_cr`, f32) as
/// dataset `tensor`, with attributes `first_frame`, `patch` and `step`; atomic.
///
/// # Errors
/// [`Error::File`] naming the output.
pub fn write_fabric_frames(
    path: &Path,
    tensor: &ndarray::Array4<f32>,
    first_frame: usize,
    patch: usize,
    step: usize,
) -> Result<()> {
    super::atomic_write(path, |tmp| {
        let f = hdf5::File::create(tmp).map_err(|e| h5err(path, "create", e))?;
        let ds = f.new_dataset_builder().with_data(tensor).create("tensor").map_err(|e| h5err(path, "tensor", e))?;
        for (name, v) in [("first_frame", first_frame), ("patch", patch), ("step", step)] {
            ds.new_attr::<u64>()
                .create(name)
                .and_then(|a| a.write_scalar(&(v as u64)))
                .map_err(|e| h5err(path, name, e))?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_bit_exact_and_rank_is_checked() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("s.h5");
        let frames: Vec<Array2<f32>> =
            (0..4).map(|k| Array2::from_shape_fn((6, 5), |(r, c)| (r as f32 + 0.1) * (c + k) as f32 + 0.3)).collect();
        write_stack(&p, "frames", [6, 5], 4, frames.iter().cloned().map(Ok)).unwrap();
        let mut s = Hdf5Stack::open(&p, "frames").unwrap();
        assert_eq!(s.len(), 4);
        assert_eq!(s.frame(3).unwrap(), frames[3]);
        let e = Hdf5Stack::open(&p, "nope").err().unwrap().to_string();
        assert!(e.contains("no dataset `nope`"), "{e}");
    }

    #[test]
    fn fabric_frames_round_trip() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("f.h5");
        let t =
            ndarray::Array4::from_shape_fn((3, 2, 4, 2), |(a, b, c, e)| (a * 100 + b * 10 + c) as f32 + e as f32 * 0.5);
        write_fabric_frames(&p, &t, 7, 48, 24).unwrap();
        let f = hdf5::File::open(&p).unwrap();
        let ds = f.dataset("tensor").unwrap();
        assert_eq!(ds.read::<f32, ndarray::Ix4>().unwrap(), t);
        assert_eq!(ds.attr("first_frame").unwrap().read_scalar::<u64>().unwrap(), 7);
    }
}
