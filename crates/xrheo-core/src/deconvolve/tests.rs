//! Tests of the deconvolution: oracles, both solvers against each other, the certificate.

use super::certificate::{CERT_GAP, dual_bound};
use super::fista::{solve_fast, solve_fast_from};
use super::interior::{SCREEN_ITER, dilate, solve_clarabel_full, solve_clarabel_set};
use super::operator::{POWER_ITER, POWER_MARGIN, hess, power_norm};
use super::problem::Problem;
use super::simplex::project_simplex;
use super::*;
use ndarray::s;

fn gauss_kernel(s: usize, w: f64) -> Array2<f64> {
    let n = 2 * s + 1;
    Array2::from_shape_fn((n, n), |(i, j)| {
        let (r, c) = (i as f64 - s as f64, j as f64 - s as f64);
        (-(r * r + c * c) / (2.0 * w * w)).exp()
    })
}

/// C = A * f_true on the full grid (2S+1)², A truncated to radius k.
pub(super) fn synth(f_true: &Array2<f64>, s: usize, k: usize, w: f64) -> (Array2<f64>, Array2<f64>) {
    let a_full = gauss_kernel(s, w);
    let mut a = Array2::zeros(a_full.dim());
    a.slice_mut(s![s - k..=s + k, s - k..=s + k]).assign(&a_full.slice(s![s - k..=s + k, s - k..=s + k]));
    let m = f_true.nrows() / 2;
    let mut c = Array2::zeros(a.dim());
    for ((i, j), &fv) in f_true.indexed_iter() {
        let (di, dj) = (i as isize - m as isize, j as isize - m as isize);
        for ((u, v), &av) in a.indexed_iter() {
            let (x, y) = (u as isize + di, v as isize + dj);
            if x >= 0 && y >= 0 && (x as usize) < c.nrows() && (y as usize) < c.ncols() {
                c[[x as usize, y as usize]] += fv * av;
            }
        }
    }
    (a, c)
}

fn cases() -> Vec<(&'static str, Array2<f64>)> {
    let m = 6;
    let n = 2 * m + 1;
    let norm = |mut f: Array2<f64>| {
        let s = f.sum();
        f /= s;
        f
    };
    let gauss = norm(Array2::from_shape_fn((n, n), |(i, j)| {
        let (r, c) = (i as f64 - 7.0, j as f64 - 5.0);
        (-(r * r + c * c) / (2.0 * 1.5 * 1.5)).exp()
    }));
    let bimodal = norm(Array2::from_shape_fn((n, n), |(i, j)| {
        let g = |r: f64, c: f64| (-(r * r + c * c) / 2.0).exp();
        g(i as f64 - 3.5, j as f64 - 6.0) + g(i as f64 - 9.0, j as f64 - 6.0)
    }));
    let strip =
        norm(Array2::from_shape_fn(
            (n, n),
            |(i, j)| if (2..=10).contains(&i) && (5..=7).contains(&j) { 1.0 } else { 0.0 },
        ));
    vec![("gaussian", gauss), ("bimodal", bimodal), ("strip", strip)]
}

#[test]
fn exact_cases_recovered_by_both_solvers() {
    for (name, f_true) in cases() {
        let (a, c) = synth(&f_true, 11, 5, 1.2);
        let mut set =
            DeconvolveSettings { support: Support::Fixed(6), kernel: Some(5), alpha: 1e-4, ..Default::default() };
        let fast = deconvolve(a.view(), c.view(), &set).unwrap();
        set.solver = Solver::Clarabel;
        let qp = deconvolve(a.view(), c.view(), &set).unwrap();
        for d in [&fast, &qp] {
            let l1: f64 = (&d.f - &f_true).iter().map(|v| v.abs()).sum();
            assert!(d.status.usable(), "{name}: {:?}", d.status);
            assert!(l1 < 0.02, "{name}: L1 {l1} ({:?})", d.status);
        }
        let rel = (fast.objective - qp.objective).abs() / qp.objective.abs().max(1e-12);
        assert!(
            rel < 1e-4 || (fast.objective - qp.objective).abs() < 1e-9,
            "{name}: objectives {} vs {}",
            fast.objective,
            qp.objective
        );
    }
}

#[test]
fn solvers_agree_at_the_default_alpha() {
    let (_, f_true) = &cases()[1];
    let (a, c) = synth(f_true, 11, 5, 1.2);
    let mut set = DeconvolveSettings { support: Support::Fixed(6), kernel: Some(5), ..Default::default() };
    set.solver = Solver::Clarabel;
    let qp = deconvolve(a.view(), c.view(), &set).unwrap();
    for solver in [Solver::Fast, Solver::Auto] {
        set.solver = solver;
        let d = deconvolve(a.view(), c.view(), &set).unwrap();
        let rel = (d.objective - qp.objective) / qp.objective;
        assert!(rel.abs() < 1e-4, "{solver:?} {} vs clarabel {}", d.objective, qp.objective);
    }
}

#[test]
fn auto_falls_back_to_the_fast_solver_where_the_working_set_is_the_whole_support() {
    // A PDF spread over the whole support: the working set would be all of it, so Auto
    // runs the fast solver (iterations counted) where Clarabel solves the whole-support
    // QP; both reach the same optimum.
    let wide = Array2::from_shape_fn((13, 13), |(i, j)| {
        (-((i as f64 - 6.0).powi(2) + (j as f64 - 6.0).powi(2)) / (2.0 * 5.0 * 5.0)).exp()
    });
    let wide = &wide / wide.sum();
    let (a, c) = synth(&wide, 12, 5, 1.2);
    let set = |solver| DeconvolveSettings { solver, support: Support::Fixed(6), kernel: Some(5), ..Default::default() };
    let (qp, auto) = (
        deconvolve(a.view(), c.view(), &set(Solver::Clarabel)).unwrap(),
        deconvolve(a.view(), c.view(), &set(Solver::Auto)).unwrap(),
    );
    assert!(auto.status.usable(), "{:?}", auto.status);
    let rel = (auto.objective - qp.objective) / qp.objective;
    assert!(rel.abs() < 1e-4, "auto {} vs clarabel {}", auto.objective, qp.objective);
    assert!(auto.iterations > qp.iterations, "auto {} iterations, clarabel {}", auto.iterations, qp.iterations);
}

#[test]
fn estimated_step_reaches_the_optimum_on_the_valid_model() {
    // The valid model, where ‖K‖² is well below the bound max|Â|²: the estimate is close
    // to λ_max from below, and the fast solver meets Clarabel's optimum from it — and
    // also from an estimate 1000× too small, which the rising objective corrects.
    let (_, f_true) = &cases()[1];
    let (a, c) = synth(f_true, 11, 5, 1.2);
    let set = DeconvolveSettings { support: Support::Fixed(4), ..Default::default() };
    let p = problem(a.view(), c.view(), &set).unwrap();
    let mut op = Conv::new(&p);
    let est = power_norm(&p, &mut op, POWER_ITER);
    let exact = power_norm(&p, &mut op, 2000);
    assert!(est <= exact * (1.0 + 1e-9) && est * POWER_MARGIN >= exact, "estimate {est}, λ_max {exact}");
    assert!(exact < 0.9 * op.lmax, "λ_max {exact} against the bound {}", op.lmax);
    let qp = deconvolve(a.view(), c.view(), &DeconvolveSettings { solver: Solver::Clarabel, ..set }).unwrap();
    for start in [POWER_MARGIN * est, 1e-3 * est] {
        let (f, status, _) = solve_fast_from(&p, &mut Conv::new(&p), set.max_iter, set.tol, start, true, None);
        let (obj, _) = p.objective(&f);
        let rel = (obj - qp.objective) / qp.objective;
        assert!(
            status.usable() && rel.abs() < 1e-4,
            "start {start}: {status:?}, fast {obj} vs clarabel {}",
            qp.objective
        );
    }
}

#[test]
fn fft_operator_matches_the_direct_convolution_and_its_adjoint() {
    // Valid and full models, square and oblong supports, and the 1-D problem.
    let mut seed = 7u64;
    let mut rnd = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for (shape, support, kernel) in
        [((25, 25), 4, None), ((25, 25), 6, Some(5)), ((31, 21), 5, Some(3)), ((1, 41), 7, Some(9)), ((1, 41), 9, None)]
    {
        let a = Array2::from_shape_fn(shape, |_| rnd());
        let c = Array2::from_shape_fn(shape, |_| rnd());
        let set = DeconvolveSettings { support: Support::Fixed(support), kernel, ..Default::default() };
        let p = problem(a.view(), c.view(), &set).unwrap();
        let n = p.n();
        let f = Array2::from_shape_fn((n[0], n[1]), |_| rnd());
        let r = Array2::from_shape_fn(p.c.dim(), |_| rnd());
        let mut op = Conv::new(&p);
        let (mut kf, mut ktr) = (Array2::zeros(p.c.dim()), Array2::zeros((n[0], n[1])));
        op.apply(&f, &mut kf);
        op.adjoint(&r, &mut ktr);
        let direct = p.apply(&f);
        let err = (&kf - &direct).iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(err < 1e-12, "{shape:?} M {support} K {kernel:?}: K f off by {err}");
        let (lhs, rhs) = ((&kf * &r).sum(), (&f * &ktr).sum());
        assert!((lhs - rhs).abs() < 1e-11 * lhs.abs().max(1.0), "{shape:?}: <Kf, r> {lhs} vs <f, Kᵀr> {rhs}");
        // KᵀK f: one product by |Â|² for the full model, K then Kᵀ for the valid one.
        assert_eq!(op.full, kernel.is_some(), "{shape:?} M {support} K {kernel:?}");
        let (mut gram, mut scratch, mut ktkf) =
            (Array2::zeros((n[0], n[1])), Array2::zeros(p.c.dim()), Array2::zeros((n[0], n[1])));
        op.gram(&f, &mut scratch, &mut gram);
        op.adjoint(&direct, &mut ktkf);
        let err = (&gram - &ktkf).iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(err < 1e-11, "{shape:?} M {support} K {kernel:?}: KᵀK f off by {err}");
    }
}

/// A bench-like problem: a Gaussian PDF off centre on a (2M+1)² support, a Gaussian
/// kernel of radius k, the full model (`kernel: Some(k)`) or the valid one.
fn bench_like(m: usize, k: usize, full: bool) -> (Problem, Array2<f64>) {
    let n = 2 * m + 1;
    let f_true = Array2::from_shape_fn((n, n), |(i, j)| {
        let (r, c) = (i as f64 - m as f64 - 4.0, j as f64 - m as f64 + 3.0);
        (-(r * r + c * c) / 8.0).exp()
    });
    let f_true = &f_true / f_true.sum();
    let s = if full { m + k } else { m + k + 6 };
    let (a, c) = synth(&f_true, s, k, 3.0);
    let set = DeconvolveSettings { support: Support::Fixed(m), kernel: full.then_some(k), ..Default::default() };
    (problem(a.view(), c.view(), &set).unwrap(), f_true)
}

#[test]
fn working_set_qp_is_certified_for_the_whole_support() {
    // The working set (screened support + neighbours) holds well under the whole support;
    // its QP reaches the full residual-form QP's objective, the dual bound certifies it
    // for the whole support within CERT_GAP, and the PDFs' moments agree.
    for full in [true, false] {
        let (p, _) = bench_like(14, 6, full);
        let n = p.n();
        let mut op = Conv::new(&p);
        let (fq, sq, _) = solve_clarabel_full(&p);
        assert_eq!(sq, Status::Solved);
        let (fq_obj, _) = p.objective(&fq);
        let (f0, _, _) = solve_fast(&p, &mut op, SCREEN_ITER, 0.0, false);
        let set = dilate(&f0.mapv(|v| v > 0.0));
        let idx: Vec<usize> = set.iter().enumerate().filter_map(|(i, &b)| b.then_some(i)).collect();
        assert!((idx.len() as f64) < 0.7 * (n[0] * n[1]) as f64, "full {full}: set {} of {}", idx.len(), n[0] * n[1]);
        let (fw, sw, _) = solve_clarabel_set(&p, &mut op, &idx, &f0).unwrap();
        assert!(sw.usable(), "{sw:?}");
        let (fw_obj, _) = p.objective(&fw);
        let cert = dual_bound(&p, &mut op, &fw);
        let bound = fw_obj * (1.0 - cert.gap);
        eprintln!(
            "full model {full}: set {} of {}, F {fw_obj:.9e} (full QP {fq_obj:.9e}), certified gap {:.2e}",
            idx.len(),
            n[0] * n[1],
            cert.gap
        );
        assert!(cert.gap <= CERT_GAP, "full {full}: gap {}", cert.gap);
        assert!(fw_obj <= fq_obj * (1.0 + CERT_GAP), "full {full}: {fw_obj} against {fq_obj}");
        // Soundness: the bound never exceeds an objective any feasible point reaches.
        assert!(bound <= fq_obj * (1.0 + 1e-9), "full {full}: bound {bound} above {fq_obj}");
        let mean =
            |f: &Array2<f64>, axis: usize| f.indexed_iter().map(|(ij, v)| [ij.0, ij.1][axis] as f64 * v).sum::<f64>();
        for axis in 0..2 {
            let d = (mean(&fw, axis) - mean(&fq, axis)).abs();
            assert!(d < 1e-3, "full {full}: mean along {axis} differs by {d} px");
        }
        // The entry point takes this path and certifies what it returns.
        let (fe, se, _) = solve_clarabel(&p, &mut op, None);
        assert!(se.usable() && dual_bound(&p, &mut op, &fe).gap <= CERT_GAP);
    }
}

#[test]
fn newton_steps_reach_the_optimum_in_far_fewer_iterations() {
    // The same FISTA with and without the free-set Newton steps, on both models: with
    // them it must stop in at most a third of the iterations, at an objective no worse,
    // and within 1e-6 of Clarabel's (measured: 500 against 4060 iterations on the full
    // model, 750 against 3530 on the valid one, both 1e-8 below Clarabel).
    let set = DeconvolveSettings::default();
    for full in [true, false] {
        let (p, _) = bench_like(14, 6, full);
        let (fc, sc, _) = solve_clarabel(&p, &mut Conv::new(&p), None);
        assert!(sc.usable(), "{sc:?}");
        let fref = p.objective(&fc).0;
        let (f0, s0, it0) = solve_fast(&p, &mut Conv::new(&p), set.max_iter, set.tol, false);
        let (f1, s1, it1) = solve_fast(&p, &mut Conv::new(&p), set.max_iter, set.tol, true);
        let (o0, o1) = (p.objective(&f0).0, p.objective(&f1).0);
        eprintln!(
            "full {full}: FISTA {it0} iterations {o0:.9e} {s0:?}; Newton {it1} {o1:.9e} {s1:?}; Clarabel {fref:.9e}"
        );
        assert!(s1.usable(), "full {full}: {s1:?}");
        assert!(3 * it1 <= it0, "full {full}: {it1} iterations against {it0}");
        assert!(o1 <= o0 * (1.0 + 1e-7), "full {full}: {o1} against {o0}");
        assert!(o1 <= fref * (1.0 + 1e-6), "full {full}: {o1} against Clarabel's {fref}");
    }
}

#[test]
fn hessian_vanishes_beyond_twice_the_kernel_radius() {
    // What the working set's sparse H_SS relies on: H e_j is zero (to FFT rounding) at
    // points more than 2k away along either axis, and not at 2k, on both models.
    for full in [true, false] {
        let (p, _) = bench_like(14, 6, full);
        let n = p.n();
        let mut op = Conv::new(&p);
        let mut res = Array2::zeros(p.c.dim());
        for j in [(0, 0), (n[0] / 2, n[1] / 2), (3, n[1] - 4), (n[0] - 1, 9)] {
            let mut e = Array2::zeros((n[0], n[1]));
            e[j] = 1.0;
            let h = hess(&p, &mut op, &e, &mut res);
            let top = h.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for ((r, c), &v) in h.indexed_iter() {
                let (dr, dc) = (r.abs_diff(j.0), c.abs_diff(j.1));
                if dr > 2 * p.k[0] || dc > 2 * p.k[1] {
                    assert!(v.abs() <= 1e-12 * top, "full {full}, column {j:?}: {v} at ({r}, {c})");
                } else if (dr == 2 * p.k[0] && dc == 0) || (dr == 0 && dc == 2 * p.k[1]) {
                    assert!(v.abs() > 1e-6 * top, "full {full}, column {j:?}: nothing at reach ({r}, {c})");
                }
            }
        }
    }
}

#[test]
fn dual_bound_never_exceeds_the_optimum() {
    // For arbitrary feasible points, near and far, the bound stays below the optimum
    // (Clarabel's full QP), and it is tight only near the optimum.
    for full in [true, false] {
        let (p, f_true) = bench_like(8, 4, full);
        let mut op = Conv::new(&p);
        let (fq, _, _) = solve_clarabel_full(&p);
        let (fq_obj, _) = p.objective(&fq);
        let n = p.n();
        let mut seed = 11u64;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let random = Array2::from_shape_fn((n[0], n[1]), |_| rnd());
        let uniform = Array2::from_elem((n[0], n[1]), 1.0);
        let mut spike = Array2::zeros((n[0], n[1]));
        spike[[1, 2]] = 1.0;
        for (name, f) in
            [("random", random), ("uniform", uniform), ("spike", spike), ("truth", f_true), ("optimum", fq.clone())]
        {
            let f = &f / f.sum();
            let (fv, _) = p.objective(&f);
            let cert = dual_bound(&p, &mut op, &f);
            let bound = fv * (1.0 - cert.gap);
            assert!(bound <= fq_obj * (1.0 + 1e-9), "full {full}, {name}: bound {bound} above the optimum {fq_obj}");
            if name == "optimum" {
                assert!(cert.gap < 1e-4, "full {full}: the optimum certifies only to {}", cert.gap);
            } else if name != "truth" {
                assert!(cert.gap > 1e-2, "full {full}, {name}: far point certified to {}", cert.gap);
            }
        }
    }
}

#[test]
fn simplex_projection_is_exact() {
    let mut v = vec![0.5, 0.9, -0.2, 0.3];
    project_simplex(&mut v);
    assert!((v.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    assert!(v.iter().all(|&x| x >= 0.0));
    // KKT: the positive entries share v_i - x_i = θ = (0.5 + 0.9 + 0.3 - 1) / 3.
    let th = 0.7 / 3.0;
    assert!((v[0] - (0.5 - th)).abs() < 1e-12 && (v[1] - (0.9 - th)).abs() < 1e-12 && v[2] == 0.0);
    assert!((v[3] - (0.3 - th)).abs() < 1e-12);
    // Against the sort-based projection (Held, Wolfe & Crowder 1974) on random vectors
    // of several sizes and scales, with ties and all-negative inputs among them.
    let mut seed = 0x2545_F491_4F6C_DD1Du64;
    let mut rand = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for trial in 0..300 {
        let n = 1 + trial % 97;
        let scale = [1e-3, 0.1, 1.0, 30.0][trial % 4];
        let shift = [-1.0, 0.0, 0.5][trial % 3];
        let mut v: Vec<f64> =
            (0..n).map(|k| if trial % 5 == 0 && k % 3 == 0 { 0.25 } else { scale * (rand() + shift) }).collect();
        let mut u = v.clone();
        u.sort_by(|a, b| b.total_cmp(a));
        let (mut sum, mut tau) = (0.0, 0.0);
        for (k, &uk) in u.iter().enumerate() {
            sum += uk;
            let t = (sum - 1.0) / (k + 1) as f64;
            if uk > t {
                tau = t;
            }
        }
        let want: Vec<f64> = v.iter().map(|&x| (x - tau).max(0.0)).collect();
        project_simplex(&mut v);
        for (got, want) in v.iter().zip(&want) {
            assert!((got - want).abs() < 1e-12 * (1.0 + scale), "trial {trial}: {got} against {want}");
        }
    }
}

#[test]
fn zero_correlations_give_no_data_not_nan() {
    let z = Array2::<f64>::zeros((11, 11));
    let d = deconvolve(z.view(), z.view(), &DeconvolveSettings::default()).unwrap();
    assert_eq!(d.status, Status::NoData);
    assert!(d.f.iter().all(|v| v.is_finite()));
}

#[test]
fn one_dimensional_variant() {
    let s = 12;
    let a = Array2::from_shape_fn((1, 2 * s + 1), |(_, j)| (-((j as f64 - s as f64).powi(2)) / 3.0).exp());
    let c = Array2::from_shape_fn((1, 2 * s + 1), |(_, j)| {
        0.5 * (-((j as f64 - s as f64 - 2.0).powi(2)) / 3.0).exp()
            + 0.5 * (-((j as f64 - s as f64 + 3.0).powi(2)) / 3.0).exp()
    });
    let set = DeconvolveSettings { support: Support::Fixed(5), kernel: Some(6), alpha: 1e-5, ..Default::default() };
    let d = deconvolve(a.view(), c.view(), &set).unwrap();
    assert_eq!(d.f.dim(), (1, 11));
    assert!((d.f[[0, 7]] - 0.5).abs() < 0.05 && (d.f[[0, 2]] - 0.5).abs() < 0.05, "{:?}", d.f);
}

#[test]
fn mass_beyond_the_support_piles_on_the_edge() {
    let n = 13;
    let mut f_true = Array2::zeros((n + 8, n + 8));
    f_true[[10, 19]] = 1.0; // displacement (0, +9): beyond a support of half-width 6
    let (a, c) = synth(&f_true, 16, 4, 1.2);
    let set = DeconvolveSettings { support: Support::Fixed(6), kernel: Some(4), ..Default::default() };
    let d = deconvolve(a.view(), c.view(), &set).unwrap();
    assert!(d.edge_mass > set.edge_mass, "edge mass {}", d.edge_mass);
    assert!(d.edge_peak >= PILE_UP, "edge peak {}", d.edge_peak);
    // The same motion inside the support: no pile-up.
    let mut f_in = Array2::zeros((n + 8, n + 8));
    f_in[[10, 13]] = 1.0;
    let (a, c) = synth(&f_in, 16, 4, 1.2);
    let d = deconvolve(a.view(), c.view(), &set).unwrap();
    assert!(d.edge_peak < PILE_UP, "edge peak {}", d.edge_peak);
}

#[test]
fn an_isolated_edge_point_is_not_a_pile_up() {
    // A PDF with its peak inside and 3 % in one edge point (the demo's noise spikes), and
    // one whose peak density sits on the edge (truncated motion); and 1-D alike.
    let mut f = Array2::zeros((9, 9));
    f[[4, 4]] = 0.5;
    f[[4, 5]] = 0.47;
    f[[0, 7]] = 0.03;
    assert!(edge(&f) > 0.02);
    approx::assert_abs_diff_eq!(edge_peak(&f), 0.06, epsilon = 1e-12);
    f[[4, 8]] = 0.4;
    assert!(edge_peak(&f) >= PILE_UP, "{}", edge_peak(&f));
    let line = Array2::from_shape_vec((1, 5), vec![0.0, 0.1, 0.2, 0.3, 0.4]).unwrap();
    approx::assert_abs_diff_eq!(edge_peak(&line), 1.0);
    approx::assert_abs_diff_eq!(edge_peak(&Array2::zeros((3, 3))), 0.0);
}

/// C = A * f for a Gaussian A (width 1.6 px) on ±12 shifts and a PDF `f` on ±6
/// ([`synth`]), plus white noise of `noise` × A(0) from a fixed linear congruential
/// sequence.
fn rigid_window(f: &Array2<f64>, noise: f64) -> (Array2<f64>, Array2<f64>) {
    let (a, c) = synth(f, 12, 12, 1.6);
    (a, noisy(&c, noise, 12345))
}

/// `c` plus white noise of standard deviation `noise` from the linear congruential
/// sequence started at `seed`.
pub(super) fn noisy(c: &Array2<f64>, noise: f64, seed: u64) -> Array2<f64> {
    let mut state = seed;
    c.mapv(|v| {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        v + noise * ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 12f64.sqrt()
    })
}

pub(super) fn pdf_mean(f: &Array2<f64>) -> [f64; 2] {
    let m = [(f.nrows() / 2) as f64, (f.ncols() / 2) as f64];
    std::array::from_fn(|k| f.indexed_iter().map(|(ij, v)| ([ij.0, ij.1][k] as f64 - m[k]) * v).sum::<f64>())
}

/// The standard deviation of `f` per axis, support points.
pub(super) fn pdf_width(f: &Array2<f64>) -> [f64; 2] {
    let m = pdf_mean(f);
    let c = [(f.nrows() / 2) as f64, (f.ncols() / 2) as f64];
    std::array::from_fn(|k| {
        f.indexed_iter().map(|(ij, v)| ([ij.0, ij.1][k] as f64 - c[k] - m[k]).powi(2) * v).sum::<f64>().sqrt()
    })
}

fn solve_model(a: &Array2<f64>, c: &Array2<f64>, model: Model) -> Deconvolution {
    let set = DeconvolveSettings { model, support: Support::Fixed(6), ..Default::default() };
    deconvolve(a.view(), c.view(), &set).unwrap()
}

/// The one-point model on a rigid window, without a QP: exact without noise; under white
/// noise on C within 0.05 px RMS over twelve draws, and within 0.01 px of the full PDF. At
/// 3 %: the point 0.042 px (0.040 on all the shifts, not the peak's), the full PDF 0.065.
#[test]
fn a_rigid_window_gets_its_sub_pixel_shift_from_the_point_without_a_qp() {
    for (d, noise) in [([2.3, -1.6], 0.0), ([-3.7, 0.45], 0.01), ([0.2, 4.05], 0.03)] {
        let draws = if noise > 0.0 { 12 } else { 1 };
        let (mut point, mut qp) = (0.0, 0.0);
        for seed in 0..draws {
            let (a, c) = synth(&rigid::point_pdf([6, 6], d), 12, 12, 1.6);
            let c = noisy(&c, noise, 12345 + seed);
            let (rigid, full) = (solve_model(&a, &c, Model::Rigid), solve_model(&a, &c, Model::Full));
            assert_eq!(rigid.model, Model::Rigid);
            assert!(rigid.status.usable() && rigid.iterations == 0, "no QP is solved: {:?}", rigid.status);
            let err = |m: [f64; 2]| (m[0] - d[0]).hypot(m[1] - d[1]);
            // The point's mean is its fitted displacement.
            assert!((err(pdf_mean(&rigid.f)) - err(rigid.rigid.unwrap().displacement)).abs() < 1e-9);
            point += err(pdf_mean(&rigid.f)).powi(2) / draws as f64;
            qp += err(pdf_mean(&full.f)).powi(2) / draws as f64;
        }
        let (er, ef) = (point.sqrt(), qp.sqrt());
        assert!(er < 0.05, "{d:?} at noise {noise}: the point's mean is {er:.4} px off (RMS)");
        // As good as the full PDF here, to a hundredth of a pixel (the point wins where
        // the full PDF spreads mass onto the edge: one pair of a real image).
        assert!(er <= ef + 0.01, "{d:?} at noise {noise}: point {er:.4} px, full PDF {ef:.4} px");
    }
}

#[test]
fn a_spread_window_forced_to_a_point_shows_it_in_the_residual() {
    // Two bodies 4 px apart in one window (a mixed window), and a wide Gaussian spread.
    let mut two = Array2::zeros((13, 13));
    two[[6, 4]] = 0.5;
    two[[6, 8]] = 0.5;
    let wide = Array2::from_shape_fn((13, 13), |(i, j)| {
        (-((i as f64 - 6.0).powi(2) + (j as f64 - 7.0).powi(2)) / (2.0 * 1.5 * 1.5)).exp()
    });
    let wide = &wide / wide.sum();
    for (name, f) in [("two bodies", two), ("spread", wide)] {
        let (a, c) = rigid_window(&f, 0.0);
        let (rigid, full) = (solve_model(&a, &c, Model::Rigid), solve_model(&a, &c, Model::Full));
        assert!(
            rigid.residual > 5.0 * full.residual && rigid.residual > 0.1,
            "{name}: the point's residual {:.4} against the full PDF's {:.4}",
            rigid.residual,
            full.residual
        );
    }
}

/// Standard deviation over draws of the means, and the RMS of the reported errors, per axis.
pub(super) fn spread_and_reported(means: &[[f64; 2]], reported: &[[f64; 2]]) -> [(f64, f64); 2] {
    let n = means.len() as f64;
    std::array::from_fn(|k| {
        let mu = means.iter().map(|m| m[k]).sum::<f64>() / n;
        let sd = (means.iter().map(|m| (m[k] - mu).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        (sd, (reported.iter().map(|e| e[k] * e[k]).sum::<f64>() / n).sqrt())
    })
}

#[test]
fn the_residual_error_matches_the_spread_of_the_mean_and_width_over_noise_draws() {
    // 40 draws of white noise (1 % of A(0)) on C of a point and of a Gaussian spread: the
    // residual's first-order error of the mean against the standard deviation of the
    // means over the draws, for the one-point model and the full PDF.
    let wide = Array2::from_shape_fn((13, 13), |(i, j)| {
        (-((i as f64 - 7.0).powi(2) + (j as f64 - 5.0).powi(2)) / (2.0 * 1.2 * 1.2)).exp()
    });
    let wide = &wide / wide.sum();
    for (name, f, model) in
        [("point", rigid::point_pdf([6, 6], [1.3, -2.6]), Model::Rigid), ("spread", wide, Model::Full)]
    {
        let (a, c0) = synth(&f, 12, 12, 1.6);
        let set = DeconvolveSettings { model, support: Support::Fixed(6), ..Default::default() };
        let (mut means, mut reported) = (Vec::new(), Vec::new());
        let (mut widths, mut width_reported) = (Vec::new(), Vec::new());
        for draw in 0..40u64 {
            let c = noisy(&c0, 0.01, 1000 + draw);
            let d = deconvolve(a.view(), c.view(), &set).unwrap();
            means.push(pdf_mean(&d.f));
            let e = mean_error(a.view(), c.view(), &[], &d, &set).unwrap().unwrap();
            reported.push(e.residual);
            // The one-point model fits no width; the full PDF's is reported.
            assert_eq!(e.width.is_some(), model == Model::Full, "{name}");
            if let Some(w) = e.width {
                widths.push(pdf_width(&d.f));
                width_reported.push(w.residual);
            }
        }
        for (k, (sd, rep)) in spread_and_reported(&means, &reported).into_iter().enumerate() {
            eprintln!("{name}, axis {k}: spread of the means {sd:.4} px, reported {rep:.4} px");
            assert!(rep > 0.6 * sd && rep < 1.6 * sd, "{name}, axis {k}: reported {rep} against a spread {sd}");
        }
        if !widths.is_empty() {
            for (k, (sd, rep)) in spread_and_reported(&widths, &width_reported).into_iter().enumerate() {
                eprintln!("{name}, axis {k}: spread of the widths {sd:.4} px, reported {rep:.4} px");
                assert!(
                    rep > 0.6 * sd && rep < 1.6 * sd,
                    "{name}, axis {k}: width reported {rep} against a spread {sd}"
                );
            }
        }
    }
}

#[test]
fn the_blocks_error_matches_the_spread_of_the_whole_mean_and_width() {
    // Eight blocks, each C with its own noise (3 % of A(0)), averaged into the whole: over
    // 30 repeats the blocks' error of the whole's mean against the standard deviation of
    // the whole's means; merged blocks estimate the same, and identical blocks give 0.
    let wide = Array2::from_shape_fn((13, 13), |(i, j)| {
        (-((i as f64 - 5.0).powi(2) + (j as f64 - 6.5).powi(2)) / (2.0 * 1.4 * 1.4)).exp()
    });
    let f = &wide / wide.sum();
    let (a, c0) = synth(&f, 12, 12, 1.6);
    let set = DeconvolveSettings { model: Model::Full, support: Support::Fixed(6), ..Default::default() };
    let (mut means, mut reported, mut merged) = (Vec::new(), Vec::new(), Vec::new());
    let (mut widths, mut width_reported) = (Vec::new(), Vec::new());
    for repeat in 0..30u64 {
        let blocks: Vec<Array2<f64>> = (0..8).map(|b| noisy(&c0, 0.03, 7 + 8 * repeat + b)).collect();
        let c = blocks.iter().fold(Array2::zeros(c0.dim()), |s, b| s + b) / 8.0;
        let d = deconvolve(a.view(), c.view(), &set).unwrap();
        let views: Vec<Block> = blocks.iter().map(|b| (a.view(), b.view(), 1)).collect();
        let e = mean_error(a.view(), c.view(), &views, &d, &set).unwrap().unwrap();
        assert_eq!(e.blocks.len(), 3, "8, 4 and 2 blocks");
        means.push(pdf_mean(&d.f));
        reported.push(e.blocks[0]);
        merged.push(e.blocks[1]);
        widths.push(pdf_width(&d.f));
        width_reported.push(e.width.as_ref().expect("the full PDF's width error").blocks[0]);
        if repeat == 0 {
            let small = Array2::<f64>::zeros((3, 3));
            assert!(mean_error(a.view(), c.view(), &[(small.view(), small.view(), 1)], &d, &set).is_err());
            let same: Vec<Block> = (0..8).map(|_| (a.view(), c.view(), 1)).collect();
            let z = mean_error(a.view(), c.view(), &same, &d, &set).unwrap().unwrap();
            assert!(z.blocks.iter().flatten().all(|&v| v < 1e-12), "{:?}", z.blocks);
        }
    }
    let spread = spread_and_reported(&means, &reported);
    let four = spread_and_reported(&means, &merged);
    for (k, (sd, rep)) in spread_and_reported(&widths, &width_reported).into_iter().enumerate() {
        eprintln!("axis {k}: spread of the whole's widths {sd:.4} px, blocks of 1/8 {rep:.4} px");
        assert!(rep > 0.6 * sd && rep < 1.6 * sd, "axis {k}: width reported {rep} against a spread {sd}");
    }
    for k in 0..2 {
        let ((sd, rep), (_, rep4)) = (spread[k], four[k]);
        eprintln!("axis {k}: spread of the whole's means {sd:.4} px, blocks of 1/8 {rep:.4} px, of 1/4 {rep4:.4} px");
        assert!(rep > 0.6 * sd && rep < 1.6 * sd, "axis {k}: reported {rep} against a spread {sd}");
        assert!(rep4 > 0.6 * sd && rep4 < 1.6 * sd, "axis {k}: merged {rep4} against a spread {sd}");
    }
}
