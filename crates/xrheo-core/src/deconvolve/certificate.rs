//! The Lagrangian dual bound that certifies a solution for the whole support, and the preconditioned CG it uses.

use super::operator::{Conv, hess, hess_into};
use super::problem::Problem;
use ndarray::Array2;

/// Certified relative optimality gap a working-set solution must reach, `(F − D)/F`, with
/// `D` the dual bound of [`dual_bound`]. The full residual-form solve certifies 5.2e-6 on
/// the bench case.
pub(super) const CERT_GAP: f64 = 1e-5;

/// Conjugate-gradient iterations for the dual bound's correction.
pub(super) const CERT_CG: usize = 500;

/// A lower bound on the optimum and what it says about a candidate `f`.
pub(super) struct Certificate {
    /// `(F(f) − D) / F(f)`: an upper bound on `f`'s relative suboptimality.
    pub(super) gap: f64,
    /// `H f − b`, half the gradient at `f`.
    pub(super) w: Array2<f64>,
    /// `Σ f w`: the simplex multiplier at `f`.
    pub(super) multiplier: f64,
}

/// Certifies `f` for the whole support by weak Lagrangian duality.
///
/// With `F(f) = fᵀHf − 2bᵀf + ‖c‖²` (`b = Kᵀc`), the Lagrangian of `f ≥ 0`, `Σ f = 1` has,
/// for *any* `f̂`, the dual-feasible point `λ = H f̂ − b − ν ≥ 0` with `ν = min (H f̂ − b)`,
/// hence `F* ≥ D(f̂) = ‖c‖² − f̂ᵀHf̂ + 2 min_i (H f̂ − b)_i`. At `f̂ = f` the gap `F(f) − D`
/// is the Frank–Wolfe gap, which stays large while points outside the support have a
/// gradient a little below the multiplier. The correction `f̂ = f + tδ`, `H δ = e` with
/// `e = (Σ f w − w)₊` by preconditioned CG (circulant `|Â|² + α|D̂|²`), lifts those points
/// to the multiplier; the bound holds for any `δ` and `t` (only its tightness depends on
/// them), so `t` is the best of a few.
pub(super) fn dual_bound(p: &Problem, op: &mut Conv, f: &Array2<f64>) -> Certificate {
    let mut res = Array2::zeros(p.c.dim());
    let mut b = Array2::zeros(f.dim());
    op.adjoint(&p.c, &mut b);
    let cc: f64 = p.c.iter().map(|v| v * v).sum();
    let hf = hess(p, op, f, &mut res);
    let w = &hf - &b;
    let (fval, _) = p.objective_by(op, f);
    let multiplier = (&w * f).sum();
    let fhf = (f * &hf).sum();
    let r = w.mapv(|v| (multiplier - v).max(0.0));
    // The bound from the correction `delta`, best over a few step lengths t.
    let gap_of = |delta: &Array2<f64>, op: &mut Conv, res: &mut Array2<f64>| {
        let hd = hess(p, op, delta, res);
        let (fhd, dhd) = ((f * &hd).sum(), (delta * &hd).sum());
        let bound = [0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5]
            .into_iter()
            .map(|t| {
                let low = ndarray::Zip::from(&w).and(&hd).fold(f64::INFINITY, |m, &wv, &hv| m.min(wv + t * hv));
                cc - (fhf + 2.0 * t * fhd + t * t * dhd) + 2.0 * low
            })
            .fold(f64::NEG_INFINITY, f64::max);
        let gap = ((fval - bound) / fval.max(1e-300)).max(0.0);
        if gap.is_finite() { gap } else { f64::INFINITY }
    };
    // Every 50 iterations: stop once certified, or once the bound stops improving.
    let mut gap = f64::INFINITY;
    let delta = pcg(p, op, r, &|_| {}, CERT_CG, &mut |k, delta, op| {
        if k % 50 != 0 {
            return false;
        }
        let g = gap_of(delta, op, &mut res);
        let stop = g <= CERT_GAP || g > 0.9 * gap;
        gap = gap.min(g);
        stop
    });
    let gap = gap.min(gap_of(&delta, op, &mut res));
    Certificate { gap, w, multiplier }
}

/// Preconditioned conjugate gradients for `H x = r` on the subspace `project` maps onto
/// (`H` as in [`hess`], the preconditioner `project ∘ M⁻¹ ∘ project` with the circulant
/// `M` of [`Conv::precondition`], SPD on that subspace, so CG stays valid there): at most
/// `iters` iterations, until `rᵀz` falls by 1e-20 or `stop(k, x)` says so.
pub(super) fn pcg(
    p: &Problem,
    op: &mut Conv,
    mut r: Array2<f64>,
    project: &dyn Fn(&mut Array2<f64>),
    iters: usize,
    stop: &mut dyn FnMut(usize, &Array2<f64>, &mut Conv) -> bool,
) -> Array2<f64> {
    let shape = r.dim();
    let (mut res, mut dtd) = (Array2::zeros(p.c.dim()), Array2::zeros(shape));
    let (mut z, mut q, mut x) = (Array2::zeros(shape), Array2::zeros(shape), Array2::zeros(shape));
    project(&mut r);
    op.precondition(&r, &mut z);
    project(&mut z);
    let mut d = z.clone();
    let mut rz = (&r * &z).sum();
    let rz0 = rz;
    for k in 1..=iters {
        if rz <= 1e-20 * rz0 || rz <= 0.0 {
            break;
        }
        hess_into(p, op, &d, &mut res, &mut dtd, &mut q);
        project(&mut q);
        let dq = (&d * &q).sum();
        if dq <= 0.0 {
            break;
        }
        let a = rz / dq;
        x.scaled_add(a, &d);
        r.scaled_add(-a, &q);
        op.precondition(&r, &mut z);
        project(&mut z);
        let rz1 = (&r * &z).sum();
        d *= rz1 / rz;
        d += &z;
        rz = rz1;
        if stop(k, &x, op) {
            break;
        }
    }
    x
}
