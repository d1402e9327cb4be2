//! LIGGGHTS/LAMMPS text dumps: `ITEM: TIMESTEP / NUMBER OF ATOMS / BOX BOUNDS / ATOMS ...`.
//!
//! Columns understood: `x y z` (required), `vx vy vz`, `radius`, the LIGGGHTS superquadric
//! columns `shapex shapey shapez blockiness1 blockiness2 quat1 quat2 quat3 quat4`
//! (quat1 is the scalar part). Others are ignored. A file may hold one or many timesteps.

use crate::error::{Error, Result};
use crate::particle::{IDENTITY, Particle, Shape};
use std::path::{Path, PathBuf};

/// One timestep of a dump.
#[derive(Debug, Clone, PartialEq)]
pub struct DumpFrame {
    /// The `TIMESTEP` value.
    pub timestep: u64,
    /// Box bounds `[[xlo, xhi], [ylo, yhi], [zlo, zhi]]`.
    pub bounds: [[f64; 2]; 3],
    /// The grains (μ as given to the reader).
    pub particles: Vec<Particle>,
    /// Velocities, when the dump has `vx vy vz`.
    pub velocities: Option<Vec<[f64; 3]>>,
}

/// Parses every timestep of a dump file; `mu` is the grains' attenuation.
///
/// # Errors
/// [`Error::Line`] naming file and line for a malformed line, a missing column, or an atom
/// count that disagrees with the lines.
pub fn read_dump(path: &Path, mu: f64) -> Result<Vec<DumpFrame>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_dump(&text, path, mu)
}

/// As [`read_dump`] on text already in memory (`path` names it in errors).
///
/// # Errors
/// As [`read_dump`].
pub fn parse_dump(text: &str, path: &Path, mu: f64) -> Result<Vec<DumpFrame>> {
    let lines: Vec<&str> = text.lines().collect();
    let err = |i: usize, msg: String| Error::Line { path: path.into(), line: i + 1, msg };
    let mut frames = Vec::new();
    let mut i = 0;
    let next_item = |i: &mut usize, want: &str| -> Result<()> {
        while *i < lines.len() && lines[*i].trim().is_empty() {
            *i += 1;
        }
        if *i >= lines.len() || !lines[*i].trim_start().starts_with(want) {
            return Err(err(
                (*i).min(lines.len().saturating_sub(1)),
                format!("expected `{want}`, found `{}`", lines.get(*i).map_or("end of file", |l| l.trim())),
            ));
        }
        Ok(())
    };
    loop {
        while i < lines.len() && lines[i].trim().is_empty() {
            i += 1;
        }
        if i >= lines.len() {
            break;
        }
        next_item(&mut i, "ITEM: TIMESTEP")?;
        i += 1;
        let timestep: u64 = lines
            .get(i)
            .and_then(|l| l.trim().parse().ok())
            .ok_or_else(|| err(i, "expected the timestep (an integer)".into()))?;
        i += 1;
        next_item(&mut i, "ITEM: NUMBER OF ATOMS")?;
        i += 1;
        let n: usize = lines
            .get(i)
            .and_then(|l| l.trim().parse().ok())
            .ok_or_else(|| err(i, "expected the number of atoms (an integer)".into()))?;
        i += 1;
        next_item(&mut i, "ITEM: BOX BOUNDS")?;
        i += 1;
        let mut bounds = [[0.0; 2]; 3];
        for b in &mut bounds {
            let v: Vec<f64> =
                lines.get(i).map(|l| l.split_whitespace().filter_map(|t| t.parse().ok()).collect()).unwrap_or_default();
            if v.len() < 2 {
                return Err(err(i, "expected box bounds `lo hi`".into()));
            }
            *b = [v[0], v[1]];
            i += 1;
        }
        next_item(&mut i, "ITEM: ATOMS")?;
        let cols: Vec<&str> = lines[i].split_whitespace().skip(2).collect();
        let col = |name: &str| cols.iter().position(|c| *c == name);
        let header_line = i;
        let (x, y, z) = match (col("x"), col("y"), col("z")) {
            (Some(x), Some(y), Some(z)) => (x, y, z),
            _ => return Err(err(header_line, format!("missing column: expected x y z among {cols:?}"))),
        };
        let vel = match (col("vx"), col("vy"), col("vz")) {
            (Some(a), Some(b), Some(c)) => Some([a, b, c]),
            _ => None,
        };
        let shape_cols = match (col("shapex"), col("shapey"), col("shapez")) {
            (Some(a), Some(b), Some(c)) => Some([a, b, c]),
            _ => None,
        };
        let radius = col("radius");
        if shape_cols.is_none() && radius.is_none() {
            return Err(err(header_line, "missing column: expected `radius` or `shapex shapey shapez`".into()));
        }
        let block = [col("blockiness1"), col("blockiness2")];
        let quat = [col("quat1"), col("quat2"), col("quat3"), col("quat4")];
        i += 1;
        // Reserve no more than the lines that are left: NUMBER OF ATOMS is input, and a
        // corrupt one must become the line-numbered error below, not a huge allocation.
        let cap = n.min(lines.len().saturating_sub(i));
        let mut particles = Vec::with_capacity(cap);
        let mut velocities = vel.map(|_| Vec::with_capacity(cap));
        for _ in 0..n {
            let Some(line) = lines.get(i) else {
                return Err(err(
                    i.min(lines.len().saturating_sub(1)),
                    format!("NUMBER OF ATOMS is {n} but the file ends after {} atom lines", particles.len()),
                ));
            };
            if line.trim_start().starts_with("ITEM:") {
                return Err(err(i, format!("NUMBER OF ATOMS is {n} but only {} atom lines follow", particles.len())));
            }
            let vals: Vec<&str> = line.split_whitespace().collect();
            if vals.len() < cols.len() {
                return Err(err(i, format!("{} values, expected {} ({})", vals.len(), cols.len(), cols.join(" "))));
            }
            let get = |c: usize| -> Result<f64> {
                vals[c]
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| err(i, format!("column `{}`: `{}` is not a finite number", cols[c], vals[c])))
            };
            let pos = [get(x)?, get(y)?, get(z)?];
            let shape = match shape_cols {
                Some([a, b, c]) => {
                    let n1 = block[0].map(&get).transpose()?.unwrap_or(2.0);
                    let n2 = block[1].map(&get).transpose()?.unwrap_or(2.0);
                    Shape::Superquadric { a: get(a)?, b: get(b)?, c: get(c)?, n1, n2 }
                }
                None => Shape::Sphere { r: get(radius.unwrap_or(x))? },
            };
            shape.validate().map_err(|e| err(i, e.to_string()))?;
            let q = match quat {
                [Some(a), Some(b), Some(c), Some(d)] => [get(a)?, get(b)?, get(c)?, get(d)?],
                _ => IDENTITY,
            };
            particles.push(Particle { pos, shape, q, mu });
            if let (Some(v), Some([a, b, c])) = (velocities.as_mut(), vel) {
                v.push([get(a)?, get(b)?, get(c)?]);
            }
            i += 1;
        }
        if let Some(l) = lines.get(i)
            && !l.trim().is_empty()
            && !l.trim_start().starts_with("ITEM:")
        {
            return Err(err(i, format!("NUMBER OF ATOMS is {n} but more atom lines follow")));
        }
        frames.push(DumpFrame { timestep, bounds, particles, velocities });
    }
    if frames.is_empty() {
        return Err(Error::file(path, "no timesteps: expected `ITEM: TIMESTEP`"));
    }
    Ok(frames)
}

/// The dump files matching a glob, in natural order.
///
/// # Errors
/// [`Error::Invalid`] for a bad pattern or no match.
pub fn dump_files(pattern: &str) -> Result<Vec<PathBuf>> {
    let paths = glob::glob(pattern).map_err(|e| Error::invalid("dump", format!("`{pattern}`: {e}")))?;
    let mut files: Vec<PathBuf> = paths.filter_map(|p| p.ok()).filter(|p| p.is_file()).collect();
    files.sort_by(|a, b| crate::io::natural_cmp(&a.to_string_lossy(), &b.to_string_lossy()));
    if files.is_empty() {
        return Err(Error::invalid("dump", format!("no file matches `{pattern}`")));
    }
    Ok(files)
}

/// Every timestep of the dump files, in order, as particle lists with attenuation `mu`.
///
/// # Errors
/// The first malformed line, naming its file and line.
pub fn read_dump_frames(files: &[PathBuf], mu: f64) -> Result<Vec<Vec<Particle>>> {
    let mut out = Vec::new();
    for f in files {
        for fr in read_dump(Path::new(f), mu)? {
            out.push(fr.particles);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    const DUMP: &str = "ITEM: TIMESTEP\n100\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS ff ff ff\n-1 1\n-1 1\n0 2\nITEM: ATOMS id type x y z vx vy vz shapex shapey shapez blockiness1 blockiness2 quat1 quat2 quat3 quat4\n1 1 0.1 0.2 0.3 1 0 0 0.36 0.1 0.085 2 2 1 0 0 0\n2 1 -0.1 0.2 0.9 0 1 0 0.36 0.1 0.085 2 2 0.7071 0 0 0.7071\n";

    #[test]
    fn parses_liggghts_superquadrics() {
        let f = parse_dump(DUMP, Path::new("d.liggghts"), 1.0).unwrap();
        assert_eq!(f.len(), 1);
        assert_eq!(f[0].timestep, 100);
        assert_eq!(f[0].particles.len(), 2);
        assert!(f[0].particles[1].shape.is_ellipsoid());
        assert_eq!(f[0].velocities.as_ref().unwrap()[1], [0.0, 1.0, 0.0]);
    }

    #[test]
    fn atom_count_mismatch_names_the_line() {
        let bad = DUMP.replace("ATOMS\n2\n", "ATOMS\n3\n");
        let e = parse_dump(&bad, Path::new("d.liggghts"), 1.0).unwrap_err().to_string();
        assert!(e.starts_with("d.liggghts:") && e.contains("NUMBER OF ATOMS is 3"), "{e}");
        let short = DUMP.replace("0 0 0.36 0.1 0.085 2 2 1 0 0 0\n", "0 0\n");
        let e = parse_dump(&short, Path::new("d"), 1.0).unwrap_err().to_string();
        assert!(e.contains("d:10:") && e.contains("values, expected 17"), "{e}");
    }
}
