//! TIFF stacks: a multi-page file or a folder of single-page files (u8, u16, f32 gray).

use crate::error::{Error, Result};
use crate::stack::FrameSource;
use ndarray::Array2;
use std::fs::File;
use std::io::{BufReader, BufWriter};
use std::path::{Path, PathBuf};
use tiff::decoder::{Decoder, DecodingResult, Limits};
use tiff::encoder::{TiffEncoder, colortype};
use tiff::tags::Tag;

/// A TIFF stack opened for streaming: frame k is decoded alone.
pub struct TiffStack {
    pages: Pages,
    shape: [usize; 2],
    name: String,
}

enum Pages {
    File { path: PathBuf, decoder: Box<Decoder<BufReader<File>>>, count: usize },
    Folder { files: Vec<PathBuf> },
}

fn tiff_err(path: &Path, e: tiff::TiffError) -> Error {
    match e {
        tiff::TiffError::IoError(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => {
            Error::file(path, "not a readable TIFF: the file ends inside its header or a page directory (truncated?)")
        }
        tiff::TiffError::IoError(e) => Error::io(path, e),
        tiff::TiffError::LimitsExceeded => Error::file(
            path,
            format!("not a readable TIFF: a page or directory is larger than {} MiB (corrupt?)", MAX_FRAME_BYTES >> 20),
        ),
        other => Error::file(path, format!("not a readable TIFF: {other}")),
    }
}

/// As [`tiff_err`] for an error while reading page `page` (truncated strips, bad offsets).
fn page_err(path: &Path, page: usize, e: tiff::TiffError) -> Error {
    match e {
        tiff::TiffError::IoError(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => {
            Error::file(path, format!("page {page}: the file ends inside this page (truncated?)"))
        }
        tiff::TiffError::IoError(e) => Error::io(path, e),
        tiff::TiffError::LimitsExceeded => Error::file(
            path,
            format!("page {page}: larger than {} MiB of samples (corrupt size fields?)", MAX_FRAME_BYTES >> 20),
        ),
        other => Error::file(path, format!("page {page}: not a readable TIFF page: {other}")),
    }
}

fn open_decoder(path: &Path) -> Result<Decoder<BufReader<File>>> {
    let f = File::open(path).map_err(|e| Error::io(path, e))?;
    // A small buffer: walking page directories seeks between small reads, and a default
    // 8 KiB buffer would read 8 KiB per page; pixel strips bypass the buffer anyway.
    Decoder::new(BufReader::with_capacity(1024, f)).map(|d| d.with_limits(limits())).map_err(|e| tiff_err(path, e))
}

/// Largest decoded frame, in bytes of samples: 512 MiB is a 16k × 16k u16 frame, far above
/// any radiography detector (thesis: 1920 × 1536). A size field beyond it is corrupt, and
/// must not become a multi-gigabyte allocation (fuzzing found one with unlimited limits).
pub const MAX_FRAME_BYTES: usize = 512 << 20;

fn limits() -> Limits {
    let mut l = Limits::default();
    l.decoding_buffer_size = MAX_FRAME_BYTES;
    l.intermediate_buffer_size = MAX_FRAME_BYTES;
    // Page directories hold strip/tile tables: 1 MiB is 131 072 strips or tiles per page.
    l.ifd_value_size = 1 << 20;
    l
}

/// Decodes the decoder's current page as f32 after checking it is single-channel gray.
fn decode_page(d: &mut Decoder<BufReader<File>>, path: &Path, page: usize) -> Result<Array2<f32>> {
    let ct = d.colortype().map_err(|e| page_err(path, page, e))?;
    let ctx = |msg: String| Error::file(path, format!("page {page}: {msg}"));
    match ct {
        tiff::ColorType::Gray(8 | 16 | 32 | 64) => {}
        other => {
            return Err(ctx(format!("colour type {other:?}: expected 8/16-bit integer or 32-bit float grayscale")));
        }
    }
    let (w, h) = d.dimensions().map_err(|e| page_err(path, page, e))?;
    let data: Vec<f32> = match d.read_image().map_err(|e| page_err(path, page, e))? {
        DecodingResult::U8(v) => v.into_iter().map(f32::from).collect(),
        DecodingResult::U16(v) => v.into_iter().map(f32::from).collect(),
        DecodingResult::F32(v) => v,
        DecodingResult::U32(v) => v.into_iter().map(|x| x as f32).collect(),
        DecodingResult::F64(v) => v.into_iter().map(|x| x as f32).collect(),
        _ => return Err(ctx("unsupported sample format: expected u8, u16 or f32".into())),
    };
    Array2::from_shape_vec((h as usize, w as usize), data)
        .map_err(|_| ctx(format!("pixel count does not match {w}×{h}")))
}

impl TiffStack {
    /// Opens a multi-page TIFF; walks the page directories (not the pixel data) once to count
    /// pages, and keeps that decoder, which then seeks to any page directly.
    ///
    /// # Errors
    /// [`Error::File`] / [`Error::Io`] naming the file.
    pub fn open_file(path: &Path) -> Result<Self> {
        let mut d = open_decoder(path)?;
        let (w, h) = d.dimensions().map_err(|e| tiff_err(path, e))?;
        let mut count = 1;
        while d.more_images() {
            d.next_image().map_err(|e| page_err(path, count, e))?;
            count += 1;
        }
        let decoder = Box::new(d);
        Ok(TiffStack {
            pages: Pages::File { path: path.into(), decoder, count },
            shape: [h as usize, w as usize],
            name: path.display().to_string(),
        })
    }

    /// Opens a folder of single-page TIFF files (`.tif`/`.tiff`), sorted naturally.
    ///
    /// # Errors
    /// [`Error::File`] for an empty folder or unreadable first file.
    pub fn open_folder(dir: &Path) -> Result<Self> {
        let rd = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
        let mut files: Vec<PathBuf> = rd
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.extension()
                    .and_then(|x| x.to_str())
                    .is_some_and(|x| x.eq_ignore_ascii_case("tif") || x.eq_ignore_ascii_case("tiff"))
            })
            .collect();
        files.sort_by(|a, b| super::natural_cmp(&a.to_string_lossy(), &b.to_string_lossy()));
        let first = files.first().ok_or_else(|| Error::file(dir, "no .tif or .tiff files in the folder"))?;
        let mut d = open_decoder(first)?;
        let (w, h) = d.dimensions().map_err(|e| tiff_err(first, e))?;
        Ok(TiffStack {
            pages: Pages::Folder { files },
            shape: [h as usize, w as usize],
            name: dir.display().to_string(),
        })
    }
}

impl FrameSource for TiffStack {
    fn len(&self) -> usize {
        match &self.pages {
            Pages::File { count, .. } => *count,
            Pages::Folder { files } => files.len(),
        }
    }
    fn shape(&self) -> [usize; 2] {
        self.shape
    }
    fn frame(&mut self, k: usize) -> Result<Array2<f32>> {
        let n = self.len();
        if k >= n {
            return Err(Error::Frame {
                source_name: self.name.clone(),
                frame: k,
                msg: format!("out of range: the stack has {n} frames"),
            });
        }
        let (f, name) = match &mut self.pages {
            Pages::File { path, decoder, .. } => {
                decoder.seek_to_image(k).map_err(|e| page_err(path, k, e))?;
                (decode_page(decoder, path, k)?, self.name.clone())
            }
            Pages::Folder { files } => {
                // Name the file, not just the folder: it is the file that has to be fixed.
                let p = &files[k];
                let mut d = open_decoder(p)?;
                (decode_page(&mut d, p, 0)?, p.display().to_string())
            }
        };
        crate::stack::check_shape(&name, k, &f.view(), self.shape)?;
        Ok(f)
    }
    fn name(&self) -> String {
        self.name.clone()
    }
}

/// Sample format of a written TIFF stack.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TiffFormat {
    /// 32-bit float: exact.
    F32,
    /// 16-bit integers `round(value · scale)`; the scale is recorded in each page's
    /// ImageDescription as `xrheo scale=<s>`.
    U16 {
        /// Multiplier applied before rounding (pick it so the maximum maps near 65535).
        scale: f32,
    },
}

/// Writes frames as one multi-page TIFF, frame by frame (atomic: temporary name, then rename).
///
/// # Errors
/// [`Error::Io`] / [`Error::File`] naming the output; any error from `frames`.
pub fn write_stack(
    path: &Path,
    format: TiffFormat,
    frames: impl Iterator<Item = Result<Array2<f32>>>,
) -> Result<usize> {
    let mut n = 0;
    super::atomic_write(path, |tmp| {
        let f = File::create(tmp).map_err(|e| Error::io(path, e))?;
        let mut enc = TiffEncoder::new(BufWriter::new(f)).map_err(|e| tiff_err(path, e))?;
        for fr in frames {
            let fr = fr?;
            let (h, w) = fr.dim();
            let data: Vec<f32> = fr.iter().copied().collect();
            match format {
                TiffFormat::F32 => enc
                    .write_image::<colortype::Gray32Float>(w as u32, h as u32, &data)
                    .map_err(|e| tiff_err(path, e))?,
                TiffFormat::U16 { scale } => {
                    let q: Vec<u16> = data.iter().map(|v| (v * scale).round().clamp(0.0, 65535.0) as u16).collect();
                    let mut img =
                        enc.new_image::<colortype::Gray16>(w as u32, h as u32).map_err(|e| tiff_err(path, e))?;
                    img.encoder()
                        .write_tag(Tag::ImageDescription, format!("xrheo scale={scale}").as_str())
                        .map_err(|e| tiff_err(path, e))?;
                    img.write_data(&q).map_err(|e| tiff_err(path, e))?;
                }
            }
            n += 1;
        }
        Ok(())
    })?;
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn f32_and_u16_round_trips_are_bit_exact() {
        let d = tempfile::tempdir().unwrap();
        let frames: Vec<Array2<f32>> =
            (0..3).map(|k| Array2::from_shape_fn((5, 7), |(r, c)| (r * 7 + c + k) as f32 * 0.37 + 1.0)).collect();
        let p = d.path().join("s.tif");
        write_stack(&p, TiffFormat::F32, frames.iter().cloned().map(Ok)).unwrap();
        let mut s = TiffStack::open_file(&p).unwrap();
        assert_eq!(s.len(), 3);
        for k in [2, 0, 1] {
            assert_eq!(s.frame(k).unwrap(), frames[k]);
        }
        let ints: Vec<Array2<f32>> = frames.iter().map(|f| f.mapv(|v| (v * 100.0).round())).collect();
        let p16 = d.path().join("s16.tif");
        write_stack(&p16, TiffFormat::U16 { scale: 1.0 }, ints.iter().cloned().map(Ok)).unwrap();
        let mut s = TiffStack::open_file(&p16).unwrap();
        assert_eq!(s.frame(1).unwrap(), ints[1]);
    }

    #[test]
    fn folder_is_read_in_natural_order() {
        let d = tempfile::tempdir().unwrap();
        for k in [1usize, 2, 10] {
            let f = Array2::from_elem((2, 2), k as f32);
            write_stack(&d.path().join(format!("f{k}.tif")), TiffFormat::F32, std::iter::once(Ok(f))).unwrap();
        }
        let mut s = TiffStack::open_folder(d.path()).unwrap();
        assert_eq!(s.len(), 3);
        assert_eq!(s.frame(2).unwrap()[[0, 0]], 10.0);
    }
}
