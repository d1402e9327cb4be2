//! Euclidean projection onto the probability simplex (the constraint `f ≥ 0`, `Σ f = 1`).

/// Euclidean projection onto the probability simplex: `v ← max(v − τ, 0)` with `τ` the
/// root of `φ(τ) = Σ max(v − τ, 0) − 1`.
///
/// Michelot's iteration (1986) `τ ← (Σ_{v > τ} v − 1) / |{v > τ}|` is Newton's method on
/// the convex, decreasing, piecewise-linear `φ`; from `τ₀ = (Σ v − 1)/n ≤ τ*` it rises
/// monotonically and stops, exactly, once the set `{v > τ}` no longer changes. Each step
/// here is one branch-free pass over all entries (a sum and a count under a mask), with
/// no index list to filter and no allocation (the index-list version took 18 % of the
/// fast solver's time on the bench case).
pub(super) fn project_simplex(v: &mut [f64]) {
    if v.is_empty() {
        return;
    }
    let mut tau = (v.iter().sum::<f64>() - 1.0) / v.len() as f64;
    let mut count = v.len();
    // Monotone and finite (at most n distinct sets); the cap only guards rounding.
    for _ in 0..v.len() {
        let (sum, n) = above(v, tau);
        if n == count || n == 0 {
            break;
        }
        count = n;
        tau = (sum - 1.0) / n as f64;
    }
    for x in v.iter_mut() {
        *x = (*x - tau).max(0.0);
    }
}

/// `(Σ_{x > τ} x, |{x > τ}|)`, in four lanes that the compiler vectorises.
pub(super) fn above(v: &[f64], tau: f64) -> (f64, usize) {
    let (mut s, mut k) = ([0.0f64; 4], [0.0f64; 4]);
    let chunks = v.chunks_exact(4);
    let rest = chunks.remainder();
    for c in chunks {
        for l in 0..4 {
            let m = if c[l] > tau { 1.0 } else { 0.0 };
            s[l] += m * c[l];
            k[l] += m;
        }
    }
    for &x in rest {
        if x > tau {
            s[0] += x;
            k[0] += 1.0;
        }
    }
    (s.iter().sum(), k.iter().sum::<f64>() as usize)
}
