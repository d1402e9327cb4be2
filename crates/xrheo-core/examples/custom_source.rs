//! Frames from your own camera SDK or file format: implement [`FrameSource`] and the
//! pipeline streams from it, one frame at a time, without files.
//!
//! Here the "camera" films a texture of blurred grains sliding by (1, 3) px per frame
//! (rows, columns); the example correlates 16 windows over 20 frame pairs, deconvolves the
//! displacement PDF of each, and prints its mean against the truth.
//!
//! `cargo run --release -p xrheo-core --example custom_source`

use ndarray::{Array2, s};
use xrheo_core::correlate::{CorrelationSettings, correlate_stack, regular_windows};
use xrheo_core::deconvolve::{DeconvolveSettings, Support, deconvolve};
use xrheo_core::stack::{FrameSource, Normalised};

/// A stand-in for a camera SDK: frame `k` is read on demand from a moving texture.
struct SlidingCamera {
    texture: Array2<f32>,
    frames: usize,
    shape: [usize; 2],
    step: [usize; 2],
}

impl SlidingCamera {
    fn new(frames: usize, shape: [usize; 2], step: [usize; 2]) -> Self {
        let (h, w) = (shape[0] + frames * step[0], shape[1] + frames * step[1]);
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        let mut rnd = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        // Gaussian grains of radius ~3 px at random places: attenuation, then Beer–Lambert.
        let mut att = Array2::<f64>::zeros((h, w));
        for _ in 0..(h * w / 40) {
            let (r0, c0) = (rnd() * h as f64, rnd() * w as f64);
            let (ri, ci) = (r0 as isize, c0 as isize);
            for r in (ri - 8).max(0)..(ri + 9).min(h as isize) {
                for c in (ci - 8).max(0)..(ci + 9).min(w as isize) {
                    let d2 = (r as f64 - r0).powi(2) + (c as f64 - c0).powi(2);
                    att[[r as usize, c as usize]] += 0.3 * (-d2 / 9.0).exp();
                }
            }
        }
        SlidingCamera { texture: att.mapv(|a| (-a).exp() as f32), frames, shape, step }
    }
}

impl FrameSource for SlidingCamera {
    fn len(&self) -> usize {
        self.frames
    }
    fn shape(&self) -> [usize; 2] {
        self.shape
    }
    fn frame(&mut self, k: usize) -> xrheo_core::Result<Array2<f32>> {
        // Content moves by +step per frame: frame k starts (frames − k)·step into the texture.
        let (r0, c0) = ((self.frames - k) * self.step[0], (self.frames - k) * self.step[1]);
        Ok(self.texture.slice(s![r0..r0 + self.shape[0], c0..c0 + self.shape[1]]).to_owned())
    }
    fn name(&self) -> String {
        "sliding camera".into()
    }
}

fn main() -> xrheo_core::Result<()> {
    let mut cam = SlidingCamera::new(41, [256, 256], [1, 3]);
    let corr = CorrelationSettings { window: 64, pairs: 20, max_shift: Some(12), ..Default::default() };
    let windows = regular_windows(cam.shape(), corr.window, corr.window);
    let mut norm = Normalised::with(&mut cam, corr.normalisation, &|_, _| {})?;
    let cs = correlate_stack(&mut norm, &windows, &corr, 1, &|_, _| {})?;
    let dec = DeconvolveSettings { support: Support::Fixed(5), ..Default::default() };
    let mut worst: f64 = 0.0;
    for (w, c) in windows.iter().zip(&cs) {
        let d = deconvolve(c.auto.view(), c.cross.view(), &dec)?;
        let (mr, mc) = ((d.f.nrows() / 2) as f64, (d.f.ncols() / 2) as f64);
        let (mut er, mut ec) = (0.0, 0.0);
        for ((i, j), &p) in d.f.indexed_iter() {
            er += p * (i as f64 - mr);
            ec += p * (j as f64 - mc);
        }
        worst = worst.max((er - 1.0).abs().max((ec - 3.0).abs()));
        println!("window at {:?}: mean displacement ({er:.3}, {ec:.3}) px, truth (1, 3); {:?}", w.center, d.status);
    }
    println!("worst error of the mean over {} windows: {worst:.3} px", windows.len());
    check(worst < 0.2, format!("worst error {worst:.3} px, expected below 0.2 px"))
}

/// The example's own check: an error (non-zero exit) when the result is off.
fn check(ok: bool, msg: String) -> xrheo_core::Result<()> {
    if ok { Ok(()) } else { Err(xrheo_core::Error::invalid("example check", msg)) }
}
