//! Random-path matching against fields whose answer is known.

use super::*;
use rand::{RngExt, SeedableRng};

fn problem_from_field(v: &Array2<f64>) -> SliceProblem {
    let (np, nq) = v.dim();
    SliceProblem {
        shape: [np, nq],
        a: (0..nq).map(|q| (0..np).map(|p| v[[p, q]]).collect()).collect(),
        b: (0..np).map(|p| (0..nq).map(|q| v[[p, q]]).collect()).collect(),
        cells: (0..np).flat_map(|p| (0..nq).map(move |q| (p, q))).collect(),
        offsets: Vec::new(),
    }
}

#[test]
fn distinct_values_are_placed_exactly() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
    let v = Array2::from_shape_fn((6, 7), |_| rng.random_range(-1.0..1.0));
    let m =
        match_slice(&problem_from_field(&v), &MatchSettings { paths: 50, best: 5, ..Default::default() }, 0).unwrap();
    assert_eq!(m.best_errors[0], 0.0);
    assert!((&m.value - &v).iter().all(|d| d.abs() < 1e-15));
}

/// Brute force over every assignment of a 2×3 slice (the oracle).
fn brute_force(prob: &SliceProblem) -> f64 {
    fn perms(n: usize) -> Vec<Vec<usize>> {
        if n == 1 {
            return vec![vec![0]];
        }
        let mut out = Vec::new();
        for p in perms(n - 1) {
            for i in 0..n {
                let mut q = p.clone();
                q.insert(i, n - 1);
                out.push(q);
            }
        }
        out
    }
    let [np, nq] = prob.shape;
    let (pa, pb) = (perms(np), perms(nq));
    let mut best = f64::INFINITY;
    let na = pa.len().pow(nq as u32);
    let nb = pb.len().pow(np as u32);
    for ia in 0..na {
        for ib in 0..nb {
            let (mut x, mut y) = (ia, ib);
            let col: Vec<&Vec<usize>> = (0..nq)
                .map(|_| {
                    let r = &pa[x % pa.len()];
                    x /= pa.len();
                    r
                })
                .collect();
            let row: Vec<&Vec<usize>> = (0..np)
                .map(|_| {
                    let r = &pb[y % pb.len()];
                    y /= pb.len();
                    r
                })
                .collect();
            let e: f64 = (0..np)
                .flat_map(|p| (0..nq).map(move |q| (p, q)))
                .map(|(p, q)| (prob.a[q][col[q][p]] - prob.b[p][row[p][q]]).abs())
                .sum();
            best = best.min(e);
        }
    }
    best
}

#[test]
fn best_path_is_never_below_and_usually_at_the_brute_force_optimum() {
    let mut hits = 0;
    for seed in 0..20 {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let prob = SliceProblem {
            shape: [2, 3],
            a: (0..3).map(|_| (0..2).map(|_| rng.random_range(0.0..1.0)).collect()).collect(),
            b: (0..2).map(|_| (0..3).map(|_| rng.random_range(0.0..1.0)).collect()).collect(),
            cells: (0..2).flat_map(|p| (0..3).map(move |q| (p, q))).collect(),
            offsets: Vec::new(),
        };
        let opt = brute_force(&prob);
        let m = match_slice(&prob, &MatchSettings { paths: 200, best: 1, ..Default::default() }, seed).unwrap();
        assert!(m.best_errors[0] >= opt - 1e-12);
        if m.best_errors[0] <= opt + 1e-12 {
            hits += 1;
        }
    }
    assert!(hits >= 12, "greedy reached the optimum in {hits}/20");
}

#[test]
fn dispatched_and_baseline_paths_agree_bit_for_bit() {
    // `run_path` takes the AVX2 build where the CPU has it; `path_body` called here is
    // the baseline build. Window sizes up to 60 exercise all pairs and the merge.
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    for n in [3usize, 17, 21, 60] {
        let v = Array2::from_shape_fn((n, n), |_| (rng.random_range(-400..400) as f64) / 64.0);
        let prob = problem_from_field(&v);
        let (fa, fb) = (Flat::new(&prob.a), Flat::new(&prob.b));
        for seed in 0..5 {
            let (mut o1, mut o2) = (vec![(0.0, 0.0); n * n], vec![(0.0, 0.0); n * n]);
            let t1 = run_path(&prob, &fa, &fb, seed, Some(&mut o1));
            let t2 = path_body(&prob, &fa, &fb, seed, Some(&mut o2));
            assert_eq!(t1.to_bits(), t2.to_bits(), "n {n} seed {seed}");
            assert!(o1.iter().zip(&o2).all(|(x, y)| x.0.to_bits() == y.0.to_bits() && x.1.to_bits() == y.1.to_bits()));
        }
    }
}

#[test]
fn all_pairs_and_merge_find_the_same_closest_distance() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
    for _ in 0..500 {
        let list = |rng: &mut Xoshiro256PlusPlus| {
            let n = rng.random_range(1..60);
            let mut v: Vec<f64> = (0..n).map(|_| (rng.random_range(-20..20) as f64) / 4.0).collect();
            v.sort_by(f64::total_cmp);
            v
        };
        let (a, b) = (list(&mut rng), list(&mut rng));
        let truth = a.iter().flat_map(|x| b.iter().map(move |y| (x - y).abs())).fold(f64::INFINITY, f64::min);
        let (d, i, j) = closest_pair(&a, &b);
        let (dm, im, jm) = closest_by_merge(&a, &b);
        assert_eq!((d, dm), (truth, truth));
        assert_eq!(((a[i] - b[j]).abs(), (a[im] - b[jm]).abs()), (truth, truth));
    }
}

#[test]
fn identical_candidates_give_finite_values_and_zero_spread() {
    let v = Array2::from_elem((4, 4), 0.25);
    let m =
        match_slice(&problem_from_field(&v), &MatchSettings { paths: 20, best: 4, ..Default::default() }, 1).unwrap();
    assert!(m.value.iter().all(|x| (*x - 0.25).abs() < 1e-15) && m.spread.iter().all(|s| *s == 0.0));
    assert_eq!(m.spread_ratio, 0.0);
}

#[test]
fn same_seed_same_result_any_threads() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
    let prob = SliceProblem {
        shape: [5, 5],
        a: (0..5).map(|_| (0..5).map(|_| rng.random_range(0.0..1.0)).collect()).collect(),
        b: (0..5).map(|_| (0..5).map(|_| rng.random_range(0.0..1.0)).collect()).collect(),
        cells: (0..5).flat_map(|p| (0..5).map(move |q| (p, q))).collect(),
        offsets: Vec::new(),
    };
    let s = MatchSettings { paths: 300, best: 10, ..Default::default() };
    let one =
        rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(|| match_slice(&prob, &s, 3).unwrap());
    let two =
        rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap().install(|| match_slice(&prob, &s, 3).unwrap());
    assert_eq!(one.best_errors, two.best_errors);
    assert!(one.value.iter().zip(two.value.iter()).all(|(a, b)| a.to_bits() == b.to_bits()));
}

#[test]
fn miscounted_candidates_are_rejected() {
    let mut p = problem_from_field(&Array2::from_elem((3, 3), 1.0));
    p.a[1].pop();
    assert!(match_slice(&p, &MatchSettings::default(), 0).is_err());
}

/// Candidates each cell reads shifted by offsets of its own (as a point-source view's
/// cells read their motion along the beam): candidates that stand for a distinct field are
/// placed exactly, and the window means are kept in the candidates' terms.
#[test]
fn cells_that_shift_the_candidates_they_read_place_them_exactly() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
    let v = Array2::from_shape_fn((6, 7), |_| rng.random_range(-1.0..1.0));
    let mut prob = problem_from_field(&v);
    prob.offsets = prob.cells.iter().map(|_| [rng.random_range(-0.2..0.2), rng.random_range(-0.2..0.2)]).collect();
    for (&(p, q), [oa, ob]) in prob.cells.iter().zip(&prob.offsets) {
        prob.a[q][p] = v[[p, q]] - oa;
        prob.b[p][q] = v[[p, q]] - ob;
    }
    let set = MatchSettings { paths: 50, best: 5, ..Default::default() };
    let m = match_slice(&prob, &set, 0).unwrap();
    assert!(m.best_errors[0] < 1e-12, "E {}", m.best_errors[0]);
    assert!((&m.value - &v).iter().all(|d| d.abs() < 1e-12));
    // Read as they are, the same candidates do not fit together.
    let plain = SliceProblem { offsets: Vec::new(), ..prob.clone() };
    let p = match_slice(&plain, &set, 0).unwrap();
    assert!(p.best_errors[0] > 0.1, "E {}", p.best_errors[0]);
    assert!((&p.value - &v).iter().any(|d| d.abs() > 0.01));
}

#[test]
fn offsets_of_the_wrong_count_or_not_finite_are_refused() {
    let mut p = problem_from_field(&Array2::from_elem((3, 3), 1.0));
    p.offsets = vec![[0.0; 2]; 8];
    assert!(match_slice(&p, &MatchSettings::default(), 0).is_err());
    p.offsets = vec![[0.0; 2]; 9];
    p.offsets[2][0] = f64::NAN;
    assert!(match_slice(&p, &MatchSettings::default(), 0).is_err());
}
