//! VTK XML ImageData (`.vti`) for ParaView, VTK, meshio and pyvista.
//!
//! Arrays are point data, Float64, stored inline as base64 binary with a UInt32 byte-count
//! header (VTK's `format="binary"`), x varying fastest, then y, then z. NaN marks
//! "no value" (outside the mask, undetermined).

use crate::error::{Error, Result};
use base64::Engine;
use base64::engine::general_purpose::STANDARD;
use std::io::Write;
use std::path::Path;

pub use crate::field::{DataArray, ImageData};

/// Writes `img` as `.vti` (atomic).
///
/// # Errors
/// [`Error::Io`] naming the file; [`Error::Invalid`] for inconsistent arrays.
pub fn write_vti(path: &Path, img: &ImageData) -> Result<()> {
    img.validate()?;
    let mut s = String::new();
    let [nx, ny, nz] = img.dims;
    let extent = format!("0 {} 0 {} 0 {}", nx.saturating_sub(1), ny.saturating_sub(1), nz.saturating_sub(1));
    s.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt32\">\n");
    s.push_str(&format!(
        "  <ImageData WholeExtent=\"{extent}\" Origin=\"{} {} {}\" Spacing=\"{} {} {}\">\n    <Piece Extent=\"{extent}\">\n      <PointData>\n",
        img.origin[0], img.origin[1], img.origin[2], img.spacing[0], img.spacing[1], img.spacing[2]
    ));
    for a in &img.arrays {
        let mut bytes = Vec::with_capacity(4 + 8 * a.values.len());
        bytes.extend_from_slice(&((8 * a.values.len()) as u32).to_le_bytes());
        for v in &a.values {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        s.push_str(&format!(
            "        <DataArray type=\"Float64\" Name=\"{}\" NumberOfComponents=\"{}\" format=\"binary\">\n          {}\n        </DataArray>\n",
            a.name, a.components, STANDARD.encode(&bytes)
        ));
    }
    s.push_str("      </PointData>\n      <CellData>\n      </CellData>\n    </Piece>\n  </ImageData>\n</VTKFile>\n");
    super::atomic_write(path, |tmp| {
        let mut f = std::fs::File::create(tmp).map_err(|e| Error::io(path, e))?;
        f.write_all(s.as_bytes()).map_err(|e| Error::io(path, e))
    })
}

fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let key = format!("{name}=\"");
    let i = tag.find(&key)? + key.len();
    let j = tag[i..].find('"')?;
    Some(&tag[i..i + j])
}

fn nums<const N: usize>(s: Option<&str>, path: &Path, what: &str) -> Result<[f64; N]> {
    let v: Vec<f64> = s.unwrap_or("").split_whitespace().filter_map(|t| t.parse().ok()).collect();
    v.try_into().map_err(|_| Error::file(path, format!("{what}: expected {N} numbers")))
}

/// Reads a `.vti` written by [`write_vti`] (Float64/Float32 binary inline arrays).
///
/// # Errors
/// [`Error::File`] naming the file and what is malformed.
pub fn read_vti(path: &Path) -> Result<ImageData> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let head =
        text.find("<ImageData").ok_or_else(|| Error::file(path, "not a VTK ImageData file: no <ImageData> element"))?;
    let tag = &text[head..head + text[head..].find('>').unwrap_or(0)];
    let ext: [f64; 6] = nums(attr(tag, "WholeExtent"), path, "WholeExtent")?;
    let origin = nums(attr(tag, "Origin"), path, "Origin")?;
    let spacing = nums(attr(tag, "Spacing"), path, "Spacing")?;
    let dims = [(ext[1] - ext[0]) as usize + 1, (ext[3] - ext[2]) as usize + 1, (ext[5] - ext[4]) as usize + 1];
    let mut arrays = Vec::new();
    let mut rest = &text[head..];
    while let Some(i) = rest.find("<DataArray") {
        let end = rest[i..].find('>').ok_or_else(|| Error::file(path, "unterminated DataArray"))? + i;
        let tag = &rest[i..end];
        let close = rest[end..].find("</DataArray>").ok_or_else(|| Error::file(path, "unterminated DataArray"))? + end;
        let body = rest[end + 1..close].trim();
        let name = attr(tag, "Name").unwrap_or("").to_string();
        let components: usize = attr(tag, "NumberOfComponents").and_then(|v| v.parse().ok()).unwrap_or(1);
        let bytes = STANDARD.decode(body).map_err(|e| Error::file(path, format!("array `{name}`: bad base64: {e}")))?;
        if bytes.len() < 4 {
            return Err(Error::file(path, format!("array `{name}`: no data")));
        }
        let data = &bytes[4..];
        let values: Vec<f64> = match attr(tag, "type") {
            Some("Float64") => {
                data.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8]))).collect()
            }
            Some("Float32") => {
                data.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap_or([0; 4])) as f64).collect()
            }
            other => {
                return Err(Error::file(path, format!("array `{name}`: type {other:?}, expected Float64 or Float32")));
            }
        };
        arrays.push(DataArray { name, components, values });
        rest = &rest[close..];
    }
    let img = ImageData { origin, spacing, dims, arrays };
    img.validate().map_err(|e| Error::file(path, e.to_string()))?;
    Ok(img)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vti_round_trip_keeps_nan() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("f.vti");
        let img = ImageData {
            origin: [1.0, 2.0, 3.0],
            spacing: [0.5, 0.5, 2.0],
            dims: [2, 3, 1],
            arrays: vec![DataArray {
                name: "v".into(),
                components: 3,
                values: (0..18).map(|i| if i == 4 { f64::NAN } else { i as f64 }).collect(),
            }],
        };
        write_vti(&p, &img).unwrap();
        let back = read_vti(&p).unwrap();
        assert_eq!(back.dims, img.dims);
        assert!(back.arrays[0].values[4].is_nan());
        assert_eq!(back.arrays[0].values[5], 5.0);
    }
}
