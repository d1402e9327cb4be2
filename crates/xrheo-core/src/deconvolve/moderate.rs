//! The blocks' error of each window moderated by the errors of the view's other windows
//! (empirical Bayes, Smyth 2004, *Stat. Appl. Genet. Mol. Biol.* 3(1), art. 3).
//!
//! Why: a window's blocks' error comes from a handful of blocks ([`crate::correlate::BLOCKS`]
//! at most, `d = B − 1` degrees of freedom), so on its own it scatters by about
//! `1/√(2d)` ≈ 27 % at eight blocks, and a window whose estimate came out low by chance
//! misses its own error. The other windows of the view, from the same stack, say how large
//! such errors are. Taken as `s² ~ s₀² · χ²_d / d` under a scaled inverse-χ² prior with
//! `d₀` degrees of freedom around `s₀²`, the posterior mean of a window's variance is
//!
//! `s̃² = (d₀ s₀² + d s²) / (d₀ + d)`,
//!
//! with `d₀` and `s₀²` estimated from the windows' `ln s²` by its first two moments:
//! `e = ln s² − ψ(d/2) + ln(d/2)`, `ψ′(d₀/2) = var(e) − ψ′(d/2)`,
//! `s₀² = exp(ē + ψ(d₀/2) − ln(d₀/2))`. Where the windows scatter no more than `d` degrees
//! of freedom would make them, `d₀ = ∞` and every window takes `s₀²`; where they differ
//! widely (windows of different motion or texture), `d₀` is small and each keeps its own.
//! It redistributes the errors over the windows more than it scales them (`ē` corrects
//! the mean log of a χ² variance, which is low by `ψ(d/2) − ln(d/2)`, 16 % at `d = 7`;
//! on the streamed scenes below the reported RMS fell by 3–5 %).
//!
//! Measured on the streamed scenes of `tests/velocimetry.rs` (44 frames, 20 pairs, nine
//! windows a view, docs/results.md): the share of the means' errors within twice the
//! reported error rose from 91.1 to 93.1 % (layered shear) and from 90.6 to 94.7 %
//! (rotation), over seeds 1–20.

/// The prior fitted to a view's variances: `d₀` degrees of freedom (possibly infinite)
/// around the variance `s₀²`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prior {
    /// Degrees of freedom of the prior, `d₀`; `f64::INFINITY` where the windows' variances
    /// scatter no more than sampling alone would make them.
    pub dof: f64,
    /// The prior's variance `s₀²`.
    pub variance: f64,
}

/// Fewest positive variances from which a prior is fitted: the variance of their logs
/// needs at least two degrees of freedom.
const FEWEST: usize = 3;

impl Prior {
    /// The prior of the positive, finite variances among `s2`, each with `d` degrees of
    /// freedom; `None` with fewer than three of them or `d ≤ 0`.
    pub fn fit(s2: &[f64], d: f64) -> Option<Prior> {
        let logs: Vec<f64> = s2.iter().filter(|v| v.is_finite() && **v > 0.0).map(|v| v.ln()).collect();
        if logs.len() < FEWEST || d <= 0.0 || !d.is_finite() {
            return None;
        }
        let n = logs.len() as f64;
        let shift = digamma(d / 2.0) - (d / 2.0).ln();
        let mean = logs.iter().sum::<f64>() / n - shift;
        let var = logs.iter().map(|l| (l - shift - mean).powi(2)).sum::<f64>() / (n - 1.0) - trigamma(d / 2.0);
        if var <= 0.0 {
            return Some(Prior { dof: f64::INFINITY, variance: mean.exp() });
        }
        let dof = 2.0 * trigamma_inverse(var);
        Some(Prior { dof, variance: (mean + digamma(dof / 2.0) - (dof / 2.0).ln()).exp() })
    }
    /// The posterior variance of a window whose own is `s2` with `d` degrees of freedom:
    /// `(d₀ s₀² + d s²) / (d₀ + d)`.
    pub fn moderate(&self, s2: f64, d: f64) -> f64 {
        if self.dof.is_infinite() { self.variance } else { (self.dof * self.variance + d * s2) / (self.dof + d) }
    }
}

/// Where the asymptotic series of the polygamma functions start; below it the recurrence
/// `ψ⁽ⁿ⁾(x) = ψ⁽ⁿ⁾(x + 1) − (−1)ⁿ n! / xⁿ⁺¹` climbs there. At 10 the series' first omitted
/// term is below 1e-12.
const SERIES: f64 = 10.0;

/// Digamma `ψ(x) = d ln Γ(x) / dx` for `x > 0`: `ln x − 1/(2x) − Σ B₂ₖ / (2k x²ᵏ)`.
fn digamma(mut x: f64) -> f64 {
    let mut r = 0.0;
    while x < SERIES {
        r -= 1.0 / x;
        x += 1.0;
    }
    let y = 1.0 / (x * x);
    r + x.ln() - 0.5 / x - y * (1.0 / 12.0 - y * (1.0 / 120.0 - y * (1.0 / 252.0 - y * (1.0 / 240.0))))
}

/// Trigamma `ψ′(x)` for `x > 0`: `1/x + 1/(2x²) + Σ B₂ₖ / x²ᵏ⁺¹`.
fn trigamma(mut x: f64) -> f64 {
    let mut r = 0.0;
    while x < SERIES {
        r += 1.0 / (x * x);
        x += 1.0;
    }
    let y = 1.0 / (x * x);
    r + 1.0 / x + 0.5 * y + y / x * (1.0 / 6.0 - y * (1.0 / 30.0 - y * (1.0 / 42.0 - y * (1.0 / 30.0))))
}

/// Tetragamma `ψ″(x)` for `x > 0`: `−1/x² − 1/x³ − Σ (2k + 1) B₂ₖ / x²ᵏ⁺²`.
fn tetragamma(mut x: f64) -> f64 {
    let mut r = 0.0;
    while x < SERIES {
        r -= 2.0 / (x * x * x);
        x += 1.0;
    }
    let y = 1.0 / (x * x);
    r - y - y / x - y * y * (0.5 - y * (1.0 / 6.0 - y * (1.0 / 6.0 - y * (3.0 / 10.0))))
}

/// The `x > 0` with `ψ′(x) = y` for `y > 0`, by Newton's method on `1/ψ′` from
/// `x = ½ + 1/y` (Smyth 2004, as in limma's `trigammaInverse`: monotone and quadratic).
fn trigamma_inverse(y: f64) -> f64 {
    if y > 1e7 {
        return 1.0 / y.sqrt();
    }
    if y < 1e-6 {
        return 1.0 / y;
    }
    let mut x = 0.5 + 1.0 / y;
    for _ in 0..50 {
        let t = trigamma(x);
        let step = t * (1.0 - t / y) / tetragamma(x);
        x += step;
        if -step / x < 1e-8 {
            break;
        }
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand::rngs::StdRng;
    use rand_distr::{ChiSquared, Distribution};
    use std::f64::consts::PI;

    #[test]
    fn the_polygamma_functions_meet_their_closed_forms() {
        const EULER: f64 = 0.577_215_664_901_532_9;
        assert!((digamma(1.0) + EULER).abs() < 1e-11);
        assert!((digamma(0.5) + EULER + 2.0 * 2f64.ln()).abs() < 1e-11);
        assert!((trigamma(1.0) - PI * PI / 6.0).abs() < 1e-11);
        assert!((trigamma(0.5) - PI * PI / 2.0).abs() < 1e-11);
        // ψ″(1) = −2 ζ(3).
        assert!((tetragamma(1.0) + 2.0 * 1.202_056_903_159_594_2).abs() < 1e-11);
        for y in [1e-4, 0.01, 0.3, 1.0, 10.0, 1e3] {
            let x = trigamma_inverse(y);
            assert!((trigamma(x) / y - 1.0).abs() < 1e-7, "{y}: {x}");
        }
    }

    /// Variances drawn as `σ² χ²_d / d` about one σ² give an infinite or large `d₀` and a
    /// prior variance near σ²; drawn about σ² that differ by factors of 100, a small `d₀`
    /// that leaves each nearly its own.
    #[test]
    fn the_prior_pools_alike_variances_and_keeps_unlike_ones() {
        let mut rng = StdRng::seed_from_u64(3);
        let chi = ChiSquared::new(7.0).unwrap();
        let alike: Vec<f64> = (0..200).map(|_| 0.01 * chi.sample(&mut rng) / 7.0).collect();
        let p = Prior::fit(&alike, 7.0).unwrap();
        assert!(p.dof > 50.0 && (p.variance / 0.01 - 1.0).abs() < 0.1, "{p:?}");
        let unlike: Vec<f64> = (0..200).map(|i| 10f64.powi(i % 3 * 2 - 4) * chi.sample(&mut rng) / 7.0).collect();
        let q = Prior::fit(&unlike, 7.0).unwrap();
        assert!(q.dof < 2.0, "{q:?}");
        assert!((q.moderate(1.0, 7.0) - 1.0).abs() < 0.3, "{q:?}");
        assert_eq!(Prior::fit(&[0.01, 0.0, f64::NAN], 7.0), None);
    }
}
