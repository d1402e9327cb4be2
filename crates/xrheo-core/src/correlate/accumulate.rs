//! Sums of a window's spectra over pairs, and their normalisation into A and C.

use super::pixel_noise::{incoherent_bound, pixel_noise_spike};
use super::plan::{CorrelationPlan, Scratch};
use super::{BlockCorrelation, Window, WindowCorrelation};
use ndarray::{Array2, ArrayView2, s};
use rustfft::num_complex::Complex32;

/// A window's correlations summed over some pairs, filtered, back at the shifts `|m| ≤ S`
/// but not yet normalised: sums over disjoint pairs add ([`Sums::plus`]), which is how the
/// blocks of the pairs are kept while the accumulator goes on with the next.
pub(super) struct Sums {
    /// Σ A before the high-pass, where the pixel-noise spike is measured.
    pub(super) raw_auto: Option<Array2<f64>>,
    /// Σ A, Σ C after the high-pass.
    pub(super) auto: Array2<f64>,
    pub(super) cross: Array2<f64>,
    pub(super) pairs: usize,
}

impl Sums {
    /// The sums over both sets of pairs.
    pub(super) fn plus(&self, o: &Sums) -> Sums {
        Sums {
            raw_auto: self.raw_auto.as_ref().zip(o.raw_auto.as_ref()).map(|(a, b)| a + b),
            auto: &self.auto + &o.auto,
            cross: &self.cross + &o.cross,
            pairs: self.pairs + o.pairs,
        }
    }
}

/// Accumulates spectra of one window over pairs.
pub(super) struct Accumulator {
    pub(super) auto: Vec<Complex32>,
    pub(super) cross: Vec<Complex32>,
    pub(super) pairs: usize,
    pub(super) flat: usize,
    /// Σ over pairs of the first frame's window spectrum, and of its power; empty (and
    /// skipped) where no static fraction is wanted.
    pub(super) still: Vec<Complex32>,
    pub(super) power: Vec<f32>,
    /// Pairs counted before the last [`Accumulator::split`] (their A and C sums were handed
    /// out and cleared).
    pub(super) before: usize,
    /// Σ over pairs of the first frame's texture centroid, pixel (row, column)
    /// ([`WindowCorrelation::centroid`]).
    pub(super) centroid: (f64, f64),
    /// Per shift, the window's pixels over those whose partner lies inside the image
    /// ([`overlap_factor`]); set by the first pair.
    pub(super) overlap: Option<Array2<f64>>,
}

impl Accumulator {
    /// Hands out the A and C sums so far ([`sums`]) and clears them, so that the rest of the
    /// pairs sum on their own; the pair count and the static sums go on.
    pub(super) fn split(&mut self, plan: &CorrelationPlan, sc: &mut Scratch, gains: Option<&[f32]>, raw: bool) -> Sums {
        let out = sums(plan, self, sc, gains, raw);
        self.auto.fill(Complex32::default());
        self.cross.fill(Complex32::default());
        self.before = self.pairs;
        out
    }
    pub(super) fn new(len: usize, track_static: bool) -> Self {
        let kept = if track_static { len } else { 0 };
        Accumulator {
            auto: vec![Complex32::default(); len],
            cross: vec![Complex32::default(); len],
            pairs: 0,
            flat: 0,
            still: vec![Complex32::default(); kept],
            power: vec![0.0; kept],
            before: 0,
            centroid: (0.0, 0.0),
            overlap: None,
        }
    }
}

/// A window's variance (per pixel) below this counts as flat.
pub(super) const FLAT: f64 = 1e-10;

/// `Σ f(x)` over a view in f64, row by row in eight lanes: independent lanes let the loop
/// vectorise, where one running sum is a chain of dependent additions (that chain was a
/// fifth of the correlation's time).
pub(super) fn lane_sum(x: ArrayView2<f32>, f: impl Fn(f32) -> f64) -> f64 {
    let mut lanes = [0.0f64; 8];
    for row in x.outer_iter() {
        match row.as_slice() {
            Some(s) => {
                let mut chunks = s.chunks_exact(8);
                for c in &mut chunks {
                    lanes.iter_mut().zip(c).for_each(|(l, &v)| *l += f(v));
                }
                lanes.iter_mut().zip(chunks.remainder()).for_each(|(l, &v)| *l += f(v));
            }
            None => row.iter().enumerate().for_each(|(i, &v)| lanes[i % 8] += f(v)),
        }
    }
    lanes.iter().sum()
}

/// A window's mean and sum of squared deviations (two passes, for accuracy).
pub(super) fn mean_ss(x: ArrayView2<f32>) -> (f64, f64) {
    let n = x.len().max(1) as f64;
    let mean = lane_sum(x, |v| v as f64) / n;
    (mean, lane_sum(x, |v| (v as f64 - mean).powi(2)))
}

/// The centroid (row, column) of a window's pixels weighted by `(x − mean)²`, in its own
/// pixels; `ss` is the weights' sum.
fn texture_centroid(x: ArrayView2<f32>, mean: f64, ss: f64) -> (f64, f64) {
    let (mut r, mut c) = (0.0, 0.0);
    for (i, row) in x.outer_iter().enumerate() {
        let (mut s, mut m) = (0.0, 0.0);
        for (j, &v) in row.iter().enumerate() {
            let w = (v as f64 - mean).powi(2);
            s += w;
            m += w * j as f64;
        }
        r += s * i as f64;
        c += m;
    }
    (r / ss, c / ss)
}

/// Per shift `s` (`|s| ≤ S` on each axis), `n_W / n(s)`: the window's pixel count over the
/// count of its pixels `x` whose partner `x + s` lies inside the image (`shape`). A sum over
/// the window of `L(x)·L'(x + s)` sees only those, so near the image's edge it is `n(s)/n_W`
/// of the stationary correlation at that shift; this factor makes every shift an average
/// over the pixels that have data, so that texture leaving the image does not pull the PDF
/// towards the motion that stays in. With `symmetric` the time-reversed pair adds the
/// counts of `−s`. 1 at every shift of a window whose search region is inside the image;
/// 0 where no pixel has a partner.
pub(super) fn overlap_factor(win: &Window, s: usize, shape: (usize, usize), symmetric: bool) -> Array2<f64> {
    let count = |(lo, hi): (usize, usize), n: usize, d: isize| -> f64 {
        ((hi as isize).min(n as isize - d) - (lo as isize).max(-d)).max(0) as f64
    };
    let nw = ((win.rows.1 - win.rows.0) * (win.cols.1 - win.cols.0)) as f64;
    let k = 2 * s + 1;
    let n = |dr: isize, dc: isize| count(win.rows, shape.0, dr) * count(win.cols, shape.1, dc);
    Array2::from_shape_fn((k, k), |(i, j)| {
        let (dr, dc) = (i as isize - s as isize, j as isize - s as isize);
        let both = if symmetric { 0.5 * (n(dr, dc) + n(-dr, -dc)) } else { n(dr, dc) };
        if both >= 1.0 { nw / both } else { 0.0 }
    })
}

/// The search region of a window: W grown by S, clipped to the image, and its top-left in
/// the padded array.
pub(super) fn region(
    win: &Window,
    s: usize,
    shape: (usize, usize),
) -> ((usize, usize), (usize, usize), (usize, usize)) {
    let (r0, c0) = (win.rows.0.saturating_sub(s), win.cols.0.saturating_sub(s));
    let (r1, c1) = ((win.rows.1 + s).min(shape.0), (win.cols.1 + s).min(shape.1));
    ((r0, r1), (c0, c1), (r0 + s - win.rows.0, c0 + s - win.cols.0))
}

/// Adds one pair (`l1` = frame t, `l2` = frame t + lag) to a window's sums. One way (eqs.
/// 4.6/4.7): `A(s) = Σ_W L₁(x) L₁(x+s) / σ₁²` and `C(s) = Σ_W L₁(x) L₂(x+s) / σ₁²`, the
/// window W on frame t and the shifts reaching into its search region. With `symmetric`,
/// also the time-reversed pair flipped, `Σ_W L₂(x) L₂(x−s) / σ₂²` and
/// `Σ_W L₂(x) L₁(x−s) / σ₂²`: in spectra `F_W,₂·conj(F₂)` and `F_W,₂·conj(F₁)` (a flip of
/// the shift is a conjugate spectrum, the window and regions sharing one origin).
pub(super) fn accumulate(
    plan: &CorrelationPlan,
    l1: ArrayView2<f32>,
    l2: ArrayView2<f32>,
    win: &Window,
    symmetric: bool,
    acc: &mut Accumulator,
    sc: &mut Scratch,
) {
    let w = s![win.rows.0..win.rows.1, win.cols.0..win.cols.1];
    let (a, b) = (l1.slice(w), l2.slice(w));
    let n = a.len() as f64;
    let ((m1, sa), (m2, sb)) = (mean_ss(a), mean_ss(b));
    if !(sa / n > FLAT && sb / n > FLAT && sa.is_finite() && sb.is_finite()) {
        acc.flat += 1;
        return;
    }
    let ((er0, er1), (ec0, ec1), at) = region(win, plan.s, l1.dim());
    let e = s![er0..er1, ec0..ec1];
    let [mut fa, mut f1, mut f2, mut fb] = std::mem::take(&mut sc.spec);
    plan.spectrum_with_scratch(a, m1 as f32, (plan.s, plan.s), &mut fa, sc);
    plan.spectrum_with_scratch(l1.slice(e), m1 as f32, at, &mut f1, sc);
    plan.spectrum_with_scratch(l2.slice(e), m2 as f32, at, &mut f2, sc);
    let k = (1.0 / sa) as f32;
    for (((au, cr), x), (y1, y2)) in
        acc.auto.iter_mut().zip(acc.cross.iter_mut()).zip(fa.iter()).zip(f1.iter().zip(f2.iter()))
    {
        let xc = x.conj();
        *au += xc * y1 * k;
        *cr += xc * y2 * k;
    }
    if symmetric {
        plan.spectrum_with_scratch(b, m2 as f32, (plan.s, plan.s), &mut fb, sc);
        let k = (1.0 / sb) as f32;
        for (((au, cr), x), (y1, y2)) in
            acc.auto.iter_mut().zip(acc.cross.iter_mut()).zip(fb.iter()).zip(f1.iter().zip(f2.iter()))
        {
            *au += x * y2.conj() * k;
            *cr += x * y1.conj() * k;
        }
    }
    for ((st, pw), x) in acc.still.iter_mut().zip(acc.power.iter_mut()).zip(fa.iter()) {
        *st += x;
        *pw += x.norm_sqr();
    }
    sc.spec = [fa, f1, f2, fb];
    if acc.overlap.is_none() {
        acc.overlap = Some(overlap_factor(win, plan.s, l1.dim(), symmetric));
    }
    let (cr, cc) = texture_centroid(a, m1, sa);
    acc.centroid.0 += win.rows.0 as f64 + cr;
    acc.centroid.1 += win.cols.0 as f64 + cc;
    acc.pairs += 1;
}

/// The spectra of `acc` since its last reset back at the shifts: filtered by `gains` (the
/// high-pass of [`highpass_gains`]; none: no filter), and unfiltered too when `raw` (the
/// pixel-noise spike is measured there, before the high-pass spreads it over the shifts).
pub(super) fn sums(
    plan: &CorrelationPlan,
    acc: &Accumulator,
    sc: &mut Scratch,
    gains: Option<&[f32]>,
    raw: bool,
) -> Sums {
    let raw_auto = raw.then(|| plan.shifts_with_scratch(&acc.auto, sc));
    let filtered = |x: &[Complex32], sc: &mut Scratch| match gains {
        Some(g) => {
            let y: Vec<Complex32> = x.iter().zip(g).map(|(v, &g)| v * g).collect();
            plan.shifts_with_scratch(&y, sc)
        }
        None => plan.shifts_with_scratch(x, sc),
    };
    Sums { raw_auto, auto: filtered(&acc.auto, sc), cross: filtered(&acc.cross, sc), pairs: acc.pairs - acc.before }
}

/// Normalised A and C of `sums` (`A[S, S] = 1`, C scaled alike), each shift first made an
/// average over the pixels that have data there (`overlap`, [`overlap_factor`]), with the
/// pixel-noise spike ([`pixel_noise_spike`], at most [`incoherent_bound`]) removed when
/// `spike` (the filtered unit spike of [`spike_image`]) is given; also C's peak over A(0)
/// as measured (the quality), the share of A(0) removed as the spike, and the share the
/// frames leave incoherent where a spike was found.
pub(super) fn normalise(
    plan: &CorrelationPlan,
    mut sums: Sums,
    spike: Option<&Array2<f64>>,
    overlap: Option<&Array2<f64>>,
) -> (Array2<f64>, Array2<f64>, f64, f64, Option<f64>) {
    if let Some(k) = overlap {
        sums.auto *= k;
        sums.cross *= k;
        if let Some(raw) = sums.raw_auto.as_mut() {
            *raw *= k;
        }
    }
    let c0 = (plan.s, plan.s);
    let noise = sums.raw_auto.as_ref().map(|raw| (pixel_noise_spike(raw.view()), raw[c0]));
    let (mut auto, mut cross) = (sums.auto, sums.cross);
    // The quality is C's peak relative to A(0) as measured, noise included.
    let a0 = auto[c0].max(1e-300);
    let quality = cross.iter().cloned().fold(f64::NEG_INFINITY, f64::max) / a0;
    let mut pixel_noise = 0.0;
    // The frames' bound on the noise where a spike was found, in A's units: the Gaussian's
    // spike is held to it, since what stands above both is texture sharper than the
    // Gaussian, not noise (`pixel_noise_spike`, `incoherent_bound`).
    let bound = spike
        .zip(noise)
        .filter(|(_, (height, raw0))| *height > 0.0 && *raw0 > 0.0)
        .and_then(|(h, _)| incoherent_bound(auto.view(), cross.view(), h.view()));
    let noise = noise.map(|(height, raw0)| (bound.map_or(height, |b| height.min(b)), raw0));
    if let (Some(h), Some((height, raw0))) = (spike, noise)
        && height > 0.0
        && auto[c0] - height * h[c0] > 0.0
    {
        auto.scaled_add(-height, h);
        pixel_noise = height / raw0;
    }
    // Keep A(0) = 1 after averaging and filtering (C scaled alike).
    let k = 1.0 / auto[c0].max(1e-300);
    auto *= k;
    cross *= k;
    let bound = noise.zip(bound).map(|((_, raw0), b)| b / raw0);
    (auto, cross, quality, pixel_noise, bound)
}

/// The averaged, filtered and normalised correlations of one window. `gains` is the
/// high-pass of [`highpass_gains`] (none: no filter); `spike` the filtered unit spike of
/// [`spike_image`] when the pixel-noise spike is to be removed; `before` the sums of the
/// earlier blocks of the pairs, `acc` reset after each ([`Accumulator::split`]); `acc`
/// holds the last.
pub(super) fn finish(
    plan: &CorrelationPlan,
    acc: &Accumulator,
    sc: &mut Scratch,
    gains: Option<&[f32]>,
    spike: Option<&Array2<f64>>,
    before: Vec<Sums>,
) -> WindowCorrelation {
    let n = 2 * plan.s + 1;
    if acc.pairs == 0 {
        return WindowCorrelation {
            auto: Array2::zeros((n, n)),
            cross: Array2::zeros((n, n)),
            pairs: 0,
            flat_pairs: acc.flat,
            quality: 0.0,
            pixel_noise: 0.0,
            pixel_noise_bound: None,
            static_fraction: None,
            blocks: Vec::new(),
            centroid: None,
        };
    }
    let (mut still, mut total) = (0.0f64, 0.0f64);
    for (i, (st, &pw)) in acc.still.iter().zip(&acc.power).enumerate() {
        let g2 = gains.map_or(1.0, |g| (g[i] as f64).powi(2));
        still += g2 * st.norm_sqr() as f64;
        total += g2 * pw as f64;
    }
    let p = acc.pairs as f64;
    let (still, total) = (still / (p * p), total / p);
    let last = sums(plan, acc, sc, gains, spike.is_some());
    let (all, blocks) = if before.is_empty() {
        (last, Vec::new())
    } else {
        let all = before.iter().skip(1).fold(before[0].plus(&last), |a, b| a.plus(b));
        let blocks = before
            .into_iter()
            .chain([last])
            .filter(|b| b.pairs > 0)
            .map(|b| {
                let pairs = b.pairs;
                let (auto, cross, ..) = normalise(plan, b, spike, acc.overlap.as_ref());
                BlockCorrelation { auto, cross, pairs }
            })
            .collect();
        (all, blocks)
    };
    let (auto, cross, quality, pixel_noise, pixel_noise_bound) = normalise(plan, all, spike, acc.overlap.as_ref());
    let static_fraction = (acc.pairs > 1 && total > 0.0).then(|| still / total);
    WindowCorrelation {
        auto,
        cross,
        pairs: acc.pairs,
        flat_pairs: acc.flat,
        quality,
        pixel_noise,
        pixel_noise_bound,
        static_fraction,
        blocks,
        centroid: Some((acc.centroid.0 / p, acc.centroid.1 / p)),
    }
}

pub(super) fn plan_for(windows: &[Window], s: usize) -> CorrelationPlan {
    let (h, w) =
        windows.iter().fold((1, 1), |(h, w), win| (h.max(win.rows.1 - win.rows.0), w.max(win.cols.1 - win.cols.0)));
    CorrelationPlan::new(h, w, s)
}
