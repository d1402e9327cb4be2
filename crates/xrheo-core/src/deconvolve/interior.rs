//! The interior-point solver: Clarabel on a certified working set, or on the whole support in residual form.

use super::Status;
use super::certificate::{CERT_GAP, dual_bound};
use super::fista::solve_fast;
use super::operator::{Conv, hess};
use super::problem::Problem;
use ndarray::Array2;

/// FISTA iterations that screen the support before the working-set QP.
pub(super) const SCREEN_ITER: usize = 300;
/// The working set may grow this many times before the full QP takes over.
pub(super) const SET_ROUNDS: usize = 3;
/// Largest working set, as a fraction of the support, worth solving with a dense Hessian.
pub(super) const SET_FRACTION: f64 = 0.8;
/// Certified relative gap below which a working-set answer that missed [`CERT_GAP`] is
/// still returned, as [`Status::AlmostSolved`], instead of solving the full QP. At
/// α = 1e-4 on the bench case the working set certified 1.4e-3 while its objective was
/// 5.8e-5 *below* the full QP's: that QP is no more accurate there, and takes seconds.
pub(super) const ALMOST_GAP: f64 = 2e-3;
/// Largest working set for the dense Hessian: its upper triangle takes ~40 MB at 2500.
pub(super) const MAX_SET: usize = 2500;

/// The QP by Clarabel, on a working set when one can be certified.
///
/// Why: whatever the formulation, `KᵀK` fills Clarabel's factor in densely over the
/// variables it couples, so the cost is the cube of the variables, ~14 times over. The
/// optimum is zero on a good part of the support (on the bench case 608 of 1681
/// points carry mass after screening, 745 with their neighbours), so: screen with [`SCREEN_ITER`] FISTA
/// iterations, take the points with mass and their 8 neighbours, and solve the QP on them
/// with the dense Hessian `H_SS` (built column by column with the FFT operator). The
/// answer is then *certified for the whole support* by the Lagrangian dual bound
/// ([`dual_bound`]); if its gap exceeds [`CERT_GAP`] the set takes in every point whose
/// gradient is below the multiplier and the QP is solved again, and after
/// [`SET_ROUNDS`] rounds (or once the set holds [`SET_FRACTION`] of the support, or more
/// than [`MAX_SET`] points) the best answer is returned as [`Status::AlmostSolved`] if it
/// is certified within [`ALMOST_GAP`], and the full residual-form QP is solved otherwise.
///
/// Measured (2026-12-13): the bench case 2.75–3.29 s → 0.375–0.463 s (criterion medians),
/// objective 8.2e-7 above the best seen against the full form's 1.1e-6, certified to 7.4e-6;
/// the rendered rigid translation (9 windows, 25² support) 1.3 s for the whole view (fast:
/// 7.9 s; the whole-support QP 152 s), moments equal to 5 decimals, certified to ~1e-10.
/// With `H_SS` cut to the pairs within the kernel's reach: bench case
/// 0.293–0.345 s (criterion medians of four rounds).
///
/// `fallback = Some((max_iter, tol))` ([`super::Solver::Auto`]): where the working set does
/// not certify, the fast solver with those limits, started from the working set's best,
/// instead of the full residual-form QP.
pub(super) fn solve_clarabel(
    p: &Problem,
    op: &mut Conv,
    fallback: Option<(usize, f64)>,
) -> (Array2<f64>, Status, usize) {
    let n = p.n();
    let all = n[0] * n[1];
    let (f0, _, _) = solve_fast(p, op, SCREEN_ITER, 0.0, false);
    let mut set = dilate(&f0.mapv(|v| v > 0.0));
    let mut iterations = 0;
    // The lowest objective found, and the highest dual bound: every bound holds for all.
    let mut best: Option<(Array2<f64>, f64)> = None;
    let mut bound = f64::NEG_INFINITY;
    for _ in 0..SET_ROUNDS {
        let idx: Vec<usize> = set.iter().enumerate().filter_map(|(i, &b)| b.then_some(i)).collect();
        if idx.len() as f64 > SET_FRACTION * all as f64 || idx.len() > MAX_SET {
            break;
        }
        let Some((f, status, it)) = solve_clarabel_set(p, op, &idx, &f0) else { break };
        iterations += it;
        if !status.usable() {
            break;
        }
        let cert = dual_bound(p, op, &f);
        let (fval, _) = p.objective_by(op, &f);
        bound = bound.max(fval * (1.0 - cert.gap));
        if best.as_ref().is_none_or(|b| fval < b.1) {
            best = Some((f, fval));
        }
        if let Some((bf, bv)) = &best
            && (bv - bound) / bv <= CERT_GAP
        {
            return (bf.clone(), Status::Solved, iterations);
        }
        // Points that want mass: gradient below the multiplier Σ f w.
        let grow = cert.w.mapv(|v| v < cert.multiplier);
        let before = idx.len();
        ndarray::Zip::from(&mut set).and(&grow).for_each(|s, &g| *s |= g);
        if set.iter().filter(|&&b| b).count() == before {
            break;
        }
    }
    if let Some((f, fval)) = &best
        && (fval - bound) / fval <= ALMOST_GAP
    {
        return (f.clone(), Status::AlmostSolved, iterations);
    }
    let (f, status, it) = match fallback {
        Some((max_iter, tol)) => {
            super::fista::solve_fast_near(p, op, max_iter, tol, true, Some(best.as_ref().map_or(&f0, |b| &b.0)))
        }
        None => solve_clarabel_full(p),
    };
    (f, status, iterations + it)
}

/// `set` grown by its 8 neighbours.
pub(super) fn dilate(set: &Array2<bool>) -> Array2<bool> {
    let (h, w) = set.dim();
    Array2::from_shape_fn((h, w), |(i, j)| {
        (i.saturating_sub(1)..(i + 2).min(h)).any(|a| (j.saturating_sub(1)..(j + 2).min(w)).any(|b| set[[a, b]]))
    })
}

/// Clarabel on the whole support in the residual form: variables `[f, r]`, `K f − r = c`,
/// `Σ f = 1`, `f ≥ 0`, so P stays diagonal plus the banded `2α DᵀD`. The
/// fallback when the working set cannot be certified, and the reference in tests.
pub(super) fn solve_clarabel_full(p: &Problem) -> (Array2<f64>, Status, usize) {
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{DefaultSolver, IPSolver, NonnegativeConeT, ZeroConeT};
    let n = p.n();
    let nf = n[0] * n[1];
    let (ch, cw) = p.c.dim();
    let nr = ch * cw;
    // Variables x = [f (nf), r (nr)]; rows: K f − r = c (nr), Σ f = 1 (1), −f ≤ 0 (nf).
    let mut a_col = vec![0usize];
    let (mut a_row, mut a_val) = (Vec::new(), Vec::new());
    let mut p_col = vec![0usize];
    let (mut p_row, mut p_val) = (Vec::new(), Vec::new());
    for i in 0..n[0] {
        for j in 0..n[1] {
            let col = i * n[1] + j;
            for u in 0..ch {
                let Some(tu) = p.tap(0, u, i) else { continue };
                for v in 0..cw {
                    if let Some(tv) = p.tap(1, v, j) {
                        let val = p.a[[tu, tv]];
                        if val != 0.0 {
                            a_row.push(u * cw + v);
                            a_val.push(val);
                        }
                    }
                }
            }
            a_row.push(nr);
            a_val.push(1.0);
            a_row.push(nr + 1 + col);
            a_val.push(-1.0);
            a_col.push(a_row.len());
            // Upper triangle of 2α DᵀD: neighbours with smaller index, then the diagonal.
            let mut deg = 0.0;
            for (di, dj) in [(-1isize, 0isize), (0, -1), (0, 1), (1, 0)] {
                let (ii, jj) = (i as isize + di, j as isize + dj);
                if ii >= 0 && jj >= 0 && (ii as usize) < n[0] && (jj as usize) < n[1] {
                    deg += 1.0;
                    let other = ii as usize * n[1] + jj as usize;
                    if other < col {
                        p_row.push(other);
                        p_val.push(-2.0 * p.alpha);
                    }
                }
            }
            p_row.push(col);
            p_val.push(2.0 * p.alpha * deg + 1e-12);
            p_col.push(p_row.len());
        }
    }
    for m in 0..nr {
        a_row.push(m);
        a_val.push(-1.0);
        a_col.push(a_row.len());
        p_row.push(nf + m);
        p_val.push(2.0);
        p_col.push(p_row.len());
    }
    let nx = nf + nr;
    let pm = CscMatrix::new(nx, nx, p_col, p_row, p_val);
    let am = CscMatrix::new(nr + 1 + nf, nx, a_col, a_row, a_val);
    let mut b: Vec<f64> = p.c.iter().copied().collect();
    b.push(1.0);
    b.extend(std::iter::repeat_n(0.0, nf));
    let q = vec![0.0; nx];
    let cones = [ZeroConeT(nr + 1), NonnegativeConeT(nf)];
    // The objective can be ~1e-6 of ‖C‖² on clean data: Clarabel's default absolute gap
    // (1e-8) would then be a 1e-2 relative error, so tighten the gaps.
    let settings = clarabel_settings(1e-12, 1e-10);
    let mut solver = match DefaultSolver::new(&pm, &q, &am, &b, &cones, settings) {
        Ok(s) => s,
        Err(e) => return (Array2::from_elem((n[0], n[1]), 1.0 / nf as f64), Status::Failed(format!("{e:?}")), 0),
    };
    solver.solve();
    let status = clarabel_status(solver.solution.status);
    let mut f = Array2::from_shape_fn((n[0], n[1]), |(i, j)| solver.solution.x[i * n[1] + j].max(0.0));
    let s = f.sum();
    if s > 0.0 {
        f /= s;
    }
    (f, status, solver.solution.iterations as usize)
}

/// Clarabel on the working set `set` (flat support indices) with the dense Hessian
/// `2 H_SS`, `f = 0` elsewhere; `None` if Clarabel rejects the problem.
///
/// Solved for the step `g = f − f0` from the screened `f0`: in `f` the objective
/// `fᵀHf − 2bᵀf` is `F − ‖c‖²`, and `F` can be ~1e-6 of `‖c‖²`, so Clarabel's relative gap
/// would be taken against the larger number (at 1e-10 the bench case came out 7.6e-6 above
/// the optimum, and needed 1e-13 and 18 iterations for 5.4e-7). In `g` it is the size of
/// the remaining improvement: 14 iterations, 8.2e-7.
pub(super) fn solve_clarabel_set(
    p: &Problem,
    op: &mut Conv,
    set: &[usize],
    f0: &Array2<f64>,
) -> Option<(Array2<f64>, Status, usize)> {
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{DefaultSolver, IPSolver, NonnegativeConeT, ZeroConeT};
    let n = p.n();
    let ns = set.len();
    let at = |i: usize| (i / n[1], i % n[1]);
    let mut res = Array2::zeros(p.c.dim());
    let mut b = Array2::zeros((n[0], n[1]));
    op.adjoint(&p.c, &mut b);
    let mut unit = Array2::<f64>::zeros((n[0], n[1]));
    // Upper triangle of 2 H_SS, one column (one H e_j) at a time. `H` couples only points
    // within twice the kernel radius per axis (both A's in `Σ_u A(u − i) A(u − j)` must
    // be non-zero; `DᵀD` reaches one point): the other entries are zero but for FFT
    // rounding, and are left out. With the full model's compact kernel that keeps 202 713 of
    // the bench case's 277 885 pairs (73 %), and Clarabel's products with P (a symmetric
    // product and three quadratic forms per KKT solve, plus iterative refinement; 42 % of
    // its time before) shrink alike: 0.38 → 0.30 s, the same 14 iterations and objective.
    let reach = [2 * p.k[0], 2 * p.k[1]];
    let near = |i: usize, j: usize| {
        let ((ri, ci), (rj, cj)) = (at(i), at(j));
        ri.abs_diff(rj) <= reach[0] && ci.abs_diff(cj) <= reach[1]
    };
    let (mut pc, mut pr, mut pv) = (vec![0usize], Vec::new(), Vec::new());
    for (cj, &j) in set.iter().enumerate() {
        unit[at(j)] = 1.0;
        let h = hess(p, op, &unit, &mut res);
        unit[at(j)] = 0.0;
        for (ci, &i) in set.iter().enumerate().take(cj + 1) {
            if near(i, j) {
                pr.push(ci);
                pv.push(2.0 * h[at(i)]);
            }
        }
        pc.push(pr.len());
    }
    let pm = CscMatrix::new(ns, ns, pc, pr, pv);
    // In the step g = f − f0 from the screened f0: the objective F(f0 + g) − F(f0) =
    // gᵀHg + 2 w0ᵀg is of the size of the remaining improvement, not of ‖c‖².
    let w0 = &hess(p, op, f0, &mut res) - &b;
    let q: Vec<f64> = set.iter().map(|&i| 2.0 * w0[at(i)]).collect();
    // Rows: Σ g = 0, then −g ≤ f0.
    let (mut ac, mut ar, mut av) = (vec![0usize], Vec::new(), Vec::new());
    for k in 0..ns {
        ar.extend([0, 1 + k]);
        av.extend([1.0, -1.0]);
        ac.push(ar.len());
    }
    let am = CscMatrix::new(ns + 1, ns, ac, ar, av);
    let mut rhs = vec![0.0; ns + 1];
    for (k, &i) in set.iter().enumerate() {
        rhs[1 + k] = f0[at(i)];
    }
    let cones = [ZeroConeT(1), NonnegativeConeT(ns)];
    // Gaps: relative to the step's objective (see above), absolute far below F.
    let settings = clarabel_settings(1e-14, 1e-10);
    let mut solver = DefaultSolver::new(&pm, &q, &am, &rhs, &cones, settings).ok()?;
    solver.solve();
    let mut f = Array2::zeros((n[0], n[1]));
    for (k, &i) in set.iter().enumerate() {
        f[at(i)] = (f0[at(i)] + solver.solution.x[k]).max(0.0);
    }
    let mass = f.sum();
    if mass > 0.0 {
        f /= mass;
    }
    Some((f, clarabel_status(solver.solution.status), solver.solution.iterations as usize))
}

/// Clarabel's settings with the given gap tolerances (quiet; faer's LDL when built in).
///
/// `KᵀK` fills the factor in densely over the variables it couples, where faer's
/// supernodal LDL beats QDLDL (full residual form on the bench case: 4.7 s → 2.6 s). One
/// thread: windows already run in parallel, and faer's two workers spun against each other
/// (5.4 s, 29 s of system time).
pub(super) fn clarabel_settings(gap_abs: f64, gap_rel: f64) -> clarabel::solver::DefaultSettings<f64> {
    clarabel::solver::DefaultSettings {
        verbose: false,
        tol_gap_abs: gap_abs,
        tol_gap_rel: gap_rel,
        direct_solve_method: if cfg!(feature = "faer") { "faer" } else { "qdldl" }.into(),
        max_threads: 1,
        ..clarabel::solver::DefaultSettings::default()
    }
}

/// Clarabel's status in ours.
pub(super) fn clarabel_status(s: clarabel::solver::SolverStatus) -> Status {
    use clarabel::solver::SolverStatus;
    match s {
        SolverStatus::Solved => Status::Solved,
        SolverStatus::AlmostSolved => Status::AlmostSolved,
        SolverStatus::MaxIterations | SolverStatus::MaxTime => Status::MaxIterations,
        other => Status::Failed(format!("{other:?}")),
    }
}
