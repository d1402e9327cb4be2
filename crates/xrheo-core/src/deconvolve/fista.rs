//! The fast solver: FISTA with adaptive restart, simplex projection and Newton steps on the free set.

use super::Status;
use super::certificate::pcg;
use super::operator::{Conv, POWER_ITER, POWER_MARGIN, hess_into, power_norm};
use super::problem::Problem;
use super::simplex::project_simplex;
use ndarray::Array2;

/// The fast solver: FISTA, with [`newton_step`]s when `newton` (the Clarabel path's
/// screening runs without them: it wants the support, not the optimum).
///
/// Measured (2026-12-13, one process, medians of 3): the bench case 99 → 30–36 ms,
/// its objective 3.5e-7 above Clarabel's → 5.3e-7 below; over eight bench-like problems
/// (both models, α = 1e-3…0.1, one noisy) 1215 → 665–747 ms in all, every one at or below
/// Clarabel's objective but α = 1e-3 (within 1.7e-6).
pub(super) fn solve_fast(
    p: &Problem,
    op: &mut Conv,
    max_iter: usize,
    tol: f64,
    newton: bool,
) -> (Array2<f64>, Status, usize) {
    solve_fast_near(p, op, max_iter, tol, newton, None)
}

/// [`solve_fast`] starting from `init` (a PDF on the same support) instead of the uniform
/// PDF: a solve near a known one ends as soon as its certificate does.
pub(super) fn solve_fast_near(
    p: &Problem,
    op: &mut Conv,
    max_iter: usize,
    tol: f64,
    newton: bool,
    init: Option<&Array2<f64>>,
) -> (Array2<f64>, Status, usize) {
    let start = POWER_MARGIN * power_norm(p, op, POWER_ITER);
    solve_fast_from(p, op, max_iter, tol, start, newton, init)
}

/// A Newton step on the free set of `f`, safeguarded: the new point and its objective if
/// it lowers `F(f) = fval`, `None` otherwise.
///
/// Why: FISTA finds the support within a few hundred iterations, then crawls: on the
/// bench case it needs ~3000 more on the ill-conditioned kernel (α|D̂|² is all that lifts
/// the smallest eigenvalues of `H`). With the support known the QP is the linear system
/// `H_SS f_S = b_S + λ 1` on `Σ f = 1`. The free set `S` is `f > 0` plus the points whose
/// gradient `w = H f − b` is below the multiplier `λ = Σ f w` (they want mass); the step
/// `g` solves `P H P g = −P w` by conjugate gradients ([`face_cg`]). The path
/// `Π(f + t g)`, `t = 1, ½, …` (`Π` the simplex projection) drops the points the step would
/// make negative; the first `t` that lowers `F` is taken.
pub(super) fn newton_step(
    p: &Problem,
    op: &mut Conv,
    f: &Array2<f64>,
    w: &Array2<f64>,
    (ktc, cc, fval): (&Array2<f64>, f64, f64),
) -> Option<(Array2<f64>, f64)> {
    let lam = (w * f).sum();
    let free = ndarray::Zip::from(f).and(w).map_collect(|&fv, &wv| fv > 0.0 || wv < lam);
    if free.iter().filter(|&&x| x).count() < 2 {
        return None;
    }
    let g = face_cg(p, op, &free, w);
    let (mut res, mut dtd, mut q) = (Array2::zeros(p.c.dim()), Array2::zeros(f.dim()), Array2::zeros(f.dim()));
    let mut t = 1.0;
    for _ in 0..NEWTON_PATH {
        let mut cand = f + &(&g * t);
        if let Some(sl) = cand.as_slice_mut() {
            project_simplex(sl);
        }
        hess_into(p, op, &cand, &mut res, &mut dtd, &mut q);
        let fc = (&cand * &q).sum() - 2.0 * (&cand * ktc).sum() + cc;
        if fc < fval {
            return Some((cand, fc));
        }
        t *= 0.5;
    }
    None
}

/// The step `g` on the face `free` that solves `P H P g = −P w` by [`pcg`], at most
/// [`NEWTON_CG`] iterations; `P` projects onto the face's tangent space (zero outside,
/// mean removed inside).
pub(super) fn face_cg(p: &Problem, op: &mut Conv, free: &Array2<bool>, w: &Array2<f64>) -> Array2<f64> {
    let nf = free.iter().filter(|&&x| x).count().max(1);
    let tangent = |v: &mut Array2<f64>| {
        let mean = ndarray::Zip::from(&*v).and(free).fold(0.0, |a, &x, &m| if m { a + x } else { a }) / nf as f64;
        ndarray::Zip::from(v).and(free).for_each(|x, &m| *x = if m { *x - mean } else { 0.0 });
    };
    pcg(p, op, w.mapv(|v| -v), &tangent, NEWTON_CG, &mut |_, _, _| false)
}

/// Conjugate-gradient iterations of one [`newton_step`].
pub(super) const NEWTON_CG: usize = 100;
/// Halvings of the step length a [`newton_step`] tries before giving up.
pub(super) const NEWTON_PATH: usize = 12;
/// FISTA iterations before the first [`newton_step`], and between two of them
/// ([`NEWTON_EVERY`]). Measured on eight problems (the bench case at α = 1e-3, 1e-2,
/// 0.1 and bench-like ones of both models, one noisy): 300/50/100 CG iterations was the
/// best of the tried settings (start 200–400, every 30–100, 30–150 CG iterations).
pub(super) const NEWTON_START: usize = 300;
/// See [`NEWTON_START`].
pub(super) const NEWTON_EVERY: usize = 50;
/// A Newton step that lowers `F` by less than this fraction, [`NEWTON_STALLS`] times in a
/// row, ends the solve as [`Status::AlmostSolved`]: the support has settled and the face
/// solve has nothing left to give. Once (instead of twice) stopped α = 1e-3 at 1.9e-5 above
/// the Clarabel optimum, twice at 1.2e-6 *below* it.
pub(super) const NEWTON_STALL: f64 = 1e-7;
/// See [`NEWTON_STALL`].
pub(super) const NEWTON_STALLS: usize = 2;
/// A single Newton step that lowers `F` by less than this fraction ends the solve too: the
/// step solves the face QP, so the iterate is already at the face's optimum to about this
/// much. On the bench case at α = 0.01 the steps at iterations 400 and
/// 450 gained 2.1e-9 and 1.6e-9: the solve now ends at 400 (1134 instead of 1405 FFT
/// products, objective 4.95e-7 below Clarabel's instead of 5.32e-7). At α = 1e-3 and 1e-4
/// no step gains less than 2.6e-8, so nothing changes there.
pub(super) const NEWTON_SETTLED: f64 = 1e-8;

/// [`solve_fast_near`] from a given estimate of ‖K‖² (tests start it far too low).
pub(super) fn solve_fast_from(
    p: &Problem,
    op: &mut Conv,
    max_iter: usize,
    tol: f64,
    start: f64,
    newton: bool,
    init: Option<&Array2<f64>>,
) -> (Array2<f64>, Status, usize) {
    let n = p.n();
    let cc: f64 = p.c.iter().map(|v| v * v).sum();
    // Lipschitz constant of ∇F = 2Kᵀ(K f − c) + 2α DᵀD f; ‖DᵀD‖ ≤ 8 in 2-D (4 in 1-D).
    // ‖K‖² from power iteration with a margin (see [`power_norm`]), never above the bound
    // max|Â|²; doubled, up to that bound, if the objective ever rises.
    let dmax = if n[0] > 1 && n[1] > 1 { 8.0 } else { 4.0 };
    let bound = 1.05 * op.lmax;
    let mut knorm = start.min(bound);
    let lip = |knorm: f64| 2.0 * (knorm + p.alpha * dmax) + 1e-300;
    let mut step = 1.0 / lip(knorm);
    let shape = (n[0], n[1]);
    let mut f = match init {
        Some(x) if x.dim() == shape => x.clone(),
        _ => Array2::from_elem(shape, 1.0 / (n[0] * n[1]) as f64),
    };
    let mut y = f.clone();
    let mut next = f.clone();
    let mut res = Array2::zeros(p.c.dim());
    let (mut grad, mut dtd) = (Array2::zeros(shape), Array2::zeros(shape));
    let mut t = 1.0f64;
    let mut gap_rel = f64::INFINITY;
    let mut it = 0;
    // ∇F(x)/2 into `grad`; returns F(x).
    let gradient =
        |x: &Array2<f64>, op: &mut Conv, res: &mut Array2<f64>, grad: &mut Array2<f64>, dtd: &mut Array2<f64>| -> f64 {
            op.apply(x, res);
            *res -= &p.c;
            op.adjoint(res, grad);
            let sm = Problem::smooth_into(x, dtd);
            grad.scaled_add(p.alpha, dtd);
            res.iter().map(|v| v * v).sum::<f64>() + p.alpha * sm
        };
    // Certificate: the Frank–Wolfe gap ∇F(f)·f − min ∇F(f) ≥ F(f) − F*, relative to F(f).
    let certify = |f: &Array2<f64>,
                   op: &mut Conv,
                   res: &mut Array2<f64>,
                   grad: &mut Array2<f64>,
                   dtd: &mut Array2<f64>|
     -> (f64, f64) {
        let fval = gradient(f, op, res, grad, dtd);
        let gap = 2.0 * ((&*grad * f).sum() - grad.iter().cloned().fold(f64::INFINITY, f64::min));
        (gap.max(0.0) / fval.max(1e-14 * cc).max(1e-300), fval)
    };
    let mut history: Vec<f64> = Vec::new();
    // The lowest objective seen, and where.
    let mut best = (gradient(&f, op, &mut res, &mut grad, &mut dtd), f.clone());
    // Kᵀc, so that the iterations need only KᵀK y (one product for the full model).
    let mut ktc = Array2::zeros(shape);
    op.adjoint(&p.c, &mut ktc);
    let mut stalls = 0;
    while it < max_iter {
        it += 1;
        hess_into(p, op, &y, &mut res, &mut dtd, &mut grad);
        grad -= &ktc;
        ndarray::Zip::from(&mut next).and(&y).and(&grad).for_each(|x, &yv, &g| *x = yv - 2.0 * step * g);
        if let Some(sl) = next.as_slice_mut() {
            project_simplex(sl);
        }
        // Gradient-based adaptive restart (O'Donoghue & Candès 2015).
        let restart =
            ndarray::Zip::from(&y).and(&next).and(&f).fold(0.0, |acc, &yv, &x1, &x0| acc + (yv - x1) * (x1 - x0)) > 0.0;
        let t1 = if restart { 1.0 } else { 0.5 * (1.0 + (1.0 + 4.0 * t * t).sqrt()) };
        let beta = if restart { 0.0 } else { (t - 1.0) / t1 };
        ndarray::Zip::from(&mut y).and(&next).and(&f).for_each(|yv, &x1, &x0| *yv = x1 + beta * (x1 - x0));
        t = t1;
        std::mem::swap(&mut f, &mut next);
        if it % 10 == 0 {
            let (mut g, mut fval) = certify(&f, op, &mut res, &mut grad, &mut dtd);
            if newton && it >= NEWTON_START && it % NEWTON_EVERY == 0 && fval <= best.0 {
                // `grad` holds ∇F(f)/2 = H f − b after `certify`.
                if let Some((fnew, fnv)) = newton_step(p, op, &f, &grad, (&ktc, cc, fval)) {
                    let gain = fval - fnv;
                    stalls = if gain < NEWTON_SETTLED * fval {
                        NEWTON_STALLS
                    } else if gain < NEWTON_STALL * fval {
                        stalls + 1
                    } else {
                        0
                    };
                    f.assign(&fnew);
                    y.assign(&fnew);
                    t = 1.0;
                    (g, fval) = certify(&f, op, &mut res, &mut grad, &mut dtd);
                }
            }
            // A rise means the estimated step is too long: go back to the best iterate with
            // twice the estimate (at most the bound) and no momentum.
            if fval > best.0 * (1.0 + 1e-9) && knorm < bound {
                knorm = (2.0 * knorm).min(bound);
                step = 1.0 / lip(knorm);
                f.assign(&best.1);
                y.assign(&best.1);
                t = 1.0;
                continue;
            }
            if fval < best.0 {
                best.0 = fval;
                best.1.assign(&f);
            }
            gap_rel = g;
            if gap_rel <= tol {
                return (f, Status::Solved, it);
            }
            if stalls >= NEWTON_STALLS {
                return (f, Status::AlmostSolved, it);
            }
            // Stagnation: the objective fell by less than 1e-7 of itself over 100 iterations.
            history.push(fval);
            if history.len() > 10 && history[history.len() - 11] - fval <= 1e-7 * fval.abs() {
                return (f, Status::AlmostSolved, it);
            }
        }
    }
    gap_rel = gap_rel.min(certify(&f, op, &mut res, &mut grad, &mut dtd).0);
    let status = if gap_rel <= tol {
        Status::Solved
    } else if gap_rel <= 1e-2 {
        Status::AlmostSolved
    } else {
        Status::MaxIterations
    };
    (f, status, it)
}
