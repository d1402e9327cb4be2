//! Frame sources, the streamed temporal mean and log-normalisation (thesis eq. 3.7).
//!
//! Stacks are gigabytes (1000 frames of 1920×1536 u16 per view), so nothing here holds a
//! stack: a [`FrameSource`] hands out one frame at a time, [`temporal_mean`] keeps a running
//! sum, and [`Normalised`] yields `L = ln(I / mean_t I)` frame by frame.

use crate::error::{Error, Result};
use ndarray::{Array2, ArrayView2};

mod normalise;
pub use normalise::*;

/// Anything that yields frames by index: files, an HDF5 dataset, a camera SDK, memory.
///
/// Frames are `[rows, columns]` f32 intensities. Implementors must return every frame at
/// the same shape; callers check it.
pub trait FrameSource: Send {
    /// Number of frames.
    fn len(&self) -> usize;
    /// True when there are no frames.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// `[rows, columns]` of every frame.
    fn shape(&self) -> [usize; 2];
    /// Frame `k` (0-based).
    ///
    /// # Errors
    /// Whatever reading the frame can fail with, naming the source and frame.
    fn frame(&mut self, k: usize) -> Result<Array2<f32>>;
    /// A name for messages (a path, or `"memory"`).
    fn name(&self) -> String;
}

/// Frames held in memory (tests, synthetic pipelines, small embedders).
#[derive(Debug, Clone)]
pub struct MemoryStack {
    frames: Vec<Array2<f32>>,
    name: String,
}

impl MemoryStack {
    /// A stack of equal-shape frames.
    ///
    /// # Errors
    /// [`Error::Frame`] when a frame's shape differs from the first's, [`Error::Invalid`] when empty.
    pub fn new(frames: Vec<Array2<f32>>, name: impl Into<String>) -> Result<Self> {
        let name = name.into();
        let first = frames.first().ok_or_else(|| Error::invalid("stack", format!("{name}: no frames")))?.dim();
        for (k, f) in frames.iter().enumerate() {
            if f.dim() != first {
                return Err(Error::Frame {
                    source_name: name,
                    frame: k,
                    msg: format!("shape {:?}, expected {:?} like frame 0", f.dim(), first),
                });
            }
        }
        Ok(MemoryStack { frames, name })
    }
}

impl FrameSource for MemoryStack {
    fn len(&self) -> usize {
        self.frames.len()
    }
    fn shape(&self) -> [usize; 2] {
        let (r, c) = self.frames[0].dim();
        [r, c]
    }
    fn frame(&mut self, k: usize) -> Result<Array2<f32>> {
        self.frames.get(k).cloned().ok_or_else(|| Error::Frame {
            source_name: self.name.clone(),
            frame: k,
            msg: format!("out of range: the stack has {} frames", self.frames.len()),
        })
    }
    fn name(&self) -> String {
        self.name.clone()
    }
}

/// Frames produced on demand by a closure `k -> frame` (e.g. a renderer or a camera SDK).
pub struct FnSource<F> {
    len: usize,
    shape: [usize; 2],
    name: String,
    f: F,
}

impl<F: FnMut(usize) -> Result<Array2<f32>> + Send> FnSource<F> {
    /// `len` frames of `shape`, frame `k` computed by `f(k)`.
    pub fn new(len: usize, shape: [usize; 2], name: impl Into<String>, f: F) -> Self {
        FnSource { len, shape, name: name.into(), f }
    }
}

impl<F: FnMut(usize) -> Result<Array2<f32>> + Send> FrameSource for FnSource<F> {
    fn len(&self) -> usize {
        self.len
    }
    fn shape(&self) -> [usize; 2] {
        self.shape
    }
    fn frame(&mut self, k: usize) -> Result<Array2<f32>> {
        let f = (self.f)(k)?;
        check_shape(&self.name, k, &f.view(), self.shape)?;
        Ok(f)
    }
    fn name(&self) -> String {
        self.name.clone()
    }
}

/// Checks a frame's shape.
///
/// # Errors
/// [`Error::Frame`] naming source and frame.
pub(crate) fn check_shape(name: &str, k: usize, f: &ArrayView2<f32>, shape: [usize; 2]) -> Result<()> {
    let (r, c) = f.dim();
    if [r, c] != shape {
        return Err(Error::Frame {
            source_name: name.into(),
            frame: k,
            msg: format!("{r}×{c} pixels, expected {}×{} like the first frame", shape[0], shape[1]),
        });
    }
    Ok(())
}

/// Checks every pixel is finite and positive (the log of eq. 3.7 needs I > 0).
///
/// # Errors
/// [`Error::Frame`] naming the first bad pixel.
pub(crate) fn check_positive(name: &str, k: usize, f: &ArrayView2<f32>) -> Result<()> {
    if let Some(((r, c), v)) = f.indexed_iter().find(|(_, v)| !(v.is_finite() && **v > 0.0)) {
        return Err(Error::Frame {
            source_name: name.into(),
            frame: k,
            msg: format!("pixel (row {r}, column {c}) is {v}: intensities must be finite and positive to take the log"),
        });
    }
    Ok(())
}
