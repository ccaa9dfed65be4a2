use super::*;
use crate::c64;
use faer::Mat;

/// A different well-conditioned matrix per lane, so lane mix-ups show.
fn test_matrix(n: usize, lane: usize) -> Mat<c64> {
    Mat::<c64>::from_fn(n, n, |i, j| {
        c64::new(
            if i == j {
                4.0 + lane as f64
            } else {
                1.0 / (1.0 + i as f64 + j as f64 + lane as f64)
            },
            0.3 * (i as f64 - j as f64) * (1.0 + 0.1 * lane as f64),
        )
    })
}

/// Deterministic pseudo-random numbers in [−0.5, 0.5).
fn uniform(seed: &mut u64) -> f64 {
    *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    (*seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
}

fn load(lu: &mut BatchLu, lane: usize, a: &Mat<c64>) {
    for i in 0..a.nrows() {
        for j in 0..a.ncols() {
            lu.set(lane, i, j, a[(i, j)]);
        }
    }
}

/// The 1-norm of m as a real 2n × 2n operator (the norm `factor` reports in).
fn real_norm1(m: &Mat<c64>) -> f64 {
    (0..m.ncols())
        .map(|j| {
            (0..m.nrows())
                .map(|i| m[(i, j)].re.abs() + m[(i, j)].im.abs())
                .sum::<f64>()
        })
        .fold(0.0, f64::max)
}

#[test]
fn solves_and_estimates_condition_per_lane() {
    use faer::linalg::solvers::DenseSolveCore;
    for n in [1, 2, 4, 9] {
        let mats: Vec<Mat<c64>> = (0..LANES).map(|l| test_matrix(n, l)).collect();
        let mut lu = BatchLu::new(n);
        for (l, a) in mats.iter().enumerate() {
            load(&mut lu, l, a);
        }
        let rcond = lu.factor();
        let x_true = Mat::<c64>::from_fn(n, 2, |i, j| c64::new(i as f64 + 1.0, j as f64 - 0.5));
        let (mut br, mut bi) = (vec![ZERO; n * 2], vec![ZERO; n * 2]);
        for (l, a) in mats.iter().enumerate() {
            let b = a * &x_true;
            for i in 0..n {
                for c in 0..2 {
                    br[i * 2 + c][l] = b[(i, c)].re;
                    bi[i * 2 + c][l] = b[(i, c)].im;
                }
            }
        }
        lu.solve_in_place(SplitLanesMut::new(&mut br, &mut bi), 2);
        for (l, a) in mats.iter().enumerate() {
            for i in 0..n {
                for c in 0..2 {
                    let x = c64::new(br[i * 2 + c][l], bi[i * 2 + c][l]);
                    assert!((x - x_true[(i, c)]).norm() < 1e-13, "n={n} lane {l}");
                }
            }
            // The true condition from an explicit inverse (test only).
            let exact = 1.0 / (real_norm1(a) * real_norm1(&a.partial_piv_lu().inverse()));
            // The estimator never overestimates ‖A⁻¹‖ and is rarely off by more than a few ×.
            assert!(
                rcond[l] >= exact * 0.999 && rcond[l] <= exact * 10.0,
                "n={n} lane {l}: {} vs {exact}",
                rcond[l]
            );
        }
    }
}

mod condition;

#[test]
fn unfused_build_matches_the_fused_one_to_rounding() {
    // CPUs without FMA run the `FUSED = false` build; it differs from the fused one only in
    // rounding (the same operations, each product rounded before its sum).
    let n = 12;
    let mut seed = 7_u64;
    let mut fused = random_batch(n, &mut seed);
    let mut unfused = fused.clone();
    let (mut br, mut bi) = (random_lanes(n, &mut seed), random_lanes(n, &mut seed));
    let (mut cr, mut ci) = (br.clone(), bi.clone());
    let rc_fused = fused.factor_inline::<true>(false);
    fused.solve_in_place_inline::<true>(&mut br, &mut bi, 1);
    let rc_unfused = unfused.factor_inline::<false>(false);
    unfused.solve_in_place_inline::<false>(&mut cr, &mut ci, 1);
    for l in 0..LANES {
        assert!(
            (rc_fused[l] - rc_unfused[l]).abs() <= 1e-10 * rc_fused[l],
            "rcond of lane {l}"
        );
        let norm: f64 = (0..n).map(|e| br[e][l].hypot(bi[e][l])).fold(0.0, f64::max);
        for e in 0..n {
            let d = (br[e][l] - cr[e][l]).hypot(bi[e][l] - ci[e][l]);
            // Random 12 × 12 systems have condition numbers of about 10²: 1e-12 is
            // thousands of unit roundoffs of slack, and a wrong operation would be O(1).
            assert!(d <= 1e-12 * norm, "lane {l}, entry {e}: {d}");
        }
    }
}

/// A batch of random dense n × n systems, a different one per lane.
fn random_batch(n: usize, seed: &mut u64) -> BatchLu {
    let mut lu = BatchLu::new(n);
    for l in 0..LANES {
        let a = Mat::<c64>::from_fn(n, n, |_, _| c64::new(uniform(seed), uniform(seed)));
        load(&mut lu, l, &a);
    }
    lu
}

/// `len` random lane vectors.
fn random_lanes(len: usize, seed: &mut u64) -> Vec<Lanes> {
    (0..len).map(|_| std::array::from_fn(|_| uniform(seed))).collect()
}

/// Bits of a lane's results, with every NaN alike (its payload is not a result).
fn bits(v: f64) -> u64 {
    if v.is_nan() {
        f64::NAN.to_bits()
    } else {
        v.to_bits()
    }
}

#[test]
fn one_entry_at_a_time_gives_a_tiles_bits() {
    // With 256-bit vectors `dot_tile` sums a tile's entries one at a time; every entry must
    // keep its bits, in both builds and conjugated or not.
    let (len, mut seed) = (11, 0xd07_u64);
    let line = |seed: &mut u64| Line(std::array::from_fn(|_| uniform(seed)));
    let vec = |seed: &mut u64| (0..len).map(|_| line(seed)).collect::<Vec<_>>();
    let (br, bi) = (vec(&mut seed), vec(&mut seed));
    let a: Vec<(Vec<Line>, Vec<Line>)> = (0..TILE).map(|_| (vec(&mut seed), vec(&mut seed))).collect();
    let z: ([Lanes; TILE], [Lanes; TILE]) = (
        std::array::from_fn(|_| line(&mut seed).0),
        std::array::from_fn(|_| line(&mut seed).0),
    );
    let tile: [(&[Line], &[Line]); TILE] = std::array::from_fn(|t| (&a[t].0[..], &a[t].1[..]));
    let bits = |v: Lanes| v.map(f64::to_bits);
    type Kernel<const T: usize> =
        fn(([Lanes; T], [Lanes; T]), (&[Line], &[Line]), [(&[Line], &[Line]); T]) -> ([Lanes; T], [Lanes; T]);
    let builds: [(Kernel<TILE>, Kernel<1>); 4] = [
        (dot_entries::<TILE, true, false>, dot_entries::<1, true, false>),
        (dot_entries::<TILE, true, true>, dot_entries::<1, true, true>),
        (dot_entries::<TILE, false, false>, dot_entries::<1, false, false>),
        (dot_entries::<TILE, false, true>, dot_entries::<1, false, true>),
    ];
    for (b, (whole, single)) in builds.iter().enumerate() {
        let (wr, wi) = whole(z, (&br, &bi), tile);
        for t in 0..TILE {
            let ([r], [i]) = single(([z.0[t]], [z.1[t]]), (&br, &bi), [tile[t]]);
            assert_eq!((bits(r), bits(i)), (bits(wr[t]), bits(wi[t])), "build {b}, entry {t}");
        }
    }
    // And the value: entry 2, lane 5 of z − Σ a b (unconjugated), summed apart.
    let (mut want_re, l) = (z.0[2][5], 5);
    for p in 0..len {
        want_re -= a[2].0[p].0[l] * br[p].0[l] - a[2].1[p].0[l] * bi[p].0[l];
    }
    let got = builds[0].0(z, (&br, &bi), tile).0[2][l];
    assert!((got - want_re).abs() <= 1e-14 * len as f64, "{got} vs {want_re}");
}

/// The estimator's probes skip the tiles of leading zeros in L⁻¹: every value must equal
/// the full sweep's (`==`, so that only the sign of a zero may differ).
#[test]
fn skipping_leading_zero_tiles_changes_no_value() {
    let mut seed = 23;
    for n in [5, 9, 20] {
        let mut lu = random_batch(n, &mut seed);
        lu.factor();
        for first in 0..n {
            // Each lane's unit vector at or below row `first`, real or imaginary.
            for (r, m) in lu.x_re.iter_mut().zip(lu.x_im.iter_mut()) {
                (r.0, m.0) = (ZERO, ZERO);
            }
            for l in 0..LANES {
                let at = first + (l * 7) % (n - first);
                let part = if l % 2 == 0 { &mut lu.x_re } else { &mut lu.x_im };
                part[at].0[l] = 1.0;
            }
            let (x_re, x_im) = (lu.x_re.clone(), lu.x_im.clone());
            lu.substitute::<true>(0);
            let full = (lu.x_re.clone(), lu.x_im.clone());
            (lu.x_re, lu.x_im) = (x_re, x_im);
            lu.substitute::<true>(first / TILE * TILE);
            assert!(
                lu.x_re == full.0 && lu.x_im == full.1,
                "n = {n}, first non-zero row {first}"
            );
        }
    }
}

#[test]
fn each_lane_gets_what_it_would_get_alone() {
    // Random dense matrices pivot differently per lane (the per-lane row swaps); each one
    // factored alone in all lanes pivots alike (the whole-row swaps). Both must give the
    // same bits, also for a singular lane and a NaN lane.
    let n = 7;
    let mut seed = 0x5eed_u64;
    let mut rnd = || uniform(&mut seed);
    let mut mats: Vec<Mat<c64>> = (0..LANES)
        .map(|_| Mat::<c64>::from_fn(n, n, |_, _| c64::new(rnd(), rnd())))
        .collect();
    for i in 0..n {
        mats[3][(i, 2)] = c64::new(0.0, 0.0);
    }
    mats[5][(4, 6)] = c64::new(f64::NAN, 0.0);
    let rhs = Mat::<c64>::from_fn(n, 2, |i, j| c64::new(1.0 + i as f64, j as f64 - 0.5));
    let run = |lanes: &[&Mat<c64>]| {
        let mut lu = BatchLu::new(n);
        for (l, a) in lanes.iter().enumerate() {
            load(&mut lu, l, a);
        }
        let rcond = lu.factor();
        let (mut br, mut bi) = (vec![ZERO; n * 2], vec![ZERO; n * 2]);
        for i in 0..n {
            for c in 0..2 {
                br[i * 2 + c] = [rhs[(i, c)].re; LANES];
                bi[i * 2 + c] = [rhs[(i, c)].im; LANES];
            }
        }
        lu.solve_in_place(SplitLanesMut::new(&mut br, &mut bi), 2);
        let uniform = lu.perm.iter().all(|p| p.iter().all(|&q| q == p[0]));
        (rcond, br, bi, uniform)
    };
    let (rcond, br, bi, uniform) = run(&mats.iter().collect::<Vec<_>>());
    assert!(!uniform, "the batch should pivot differently per lane");
    assert_eq!(rcond[3], 0.0);
    assert_eq!(rcond[5], 0.0);
    for (l, a) in mats.iter().enumerate() {
        let (rc_alone, br_alone, bi_alone, uniform) = run(&[a; LANES]);
        assert!(uniform);
        assert_eq!(bits(rcond[l]), bits(rc_alone[0]), "rcond of lane {l}");
        if rcond[l] == 0.0 {
            // A singular lane's solution is undefined: whether NaN from its zero pivot
            // spreads depends on the other lanes (rows zero in every lane are skipped).
            continue;
        }
        for e in 0..n * 2 {
            assert_eq!(bits(br[e][l]), bits(br_alone[e][0]), "lane {l}, entry {e} (re)");
            assert_eq!(bits(bi[e][l]), bits(bi_alone[e][0]), "lane {l}, entry {e} (im)");
        }
    }
}

/// Solves each lane's system for `rhs` after `factor` (or `factor_symmetric`), one
/// solution per lane.
fn solve_lanes(lu: &mut BatchLu, rhs: &Mat<c64>) -> Vec<Mat<c64>> {
    let n = lu.size();
    let mut br: Vec<Lanes> = (0..n).map(|i| [rhs[(i, 0)].re; LANES]).collect();
    let mut bi: Vec<Lanes> = (0..n).map(|i| [rhs[(i, 0)].im; LANES]).collect();
    lu.solve_in_place(SplitLanesMut::new(&mut br, &mut bi), 1);
    (0..LANES)
        .map(|l| Mat::<c64>::from_fn(n, 1, |i, _| c64::new(br[i][l], bi[i][l])))
        .collect()
}

/// A random complex symmetric matrix: "random" (with a zero first diagonal entry, so that
/// rows move from the first column on), "dominant" (diagonally dominant, so no row moves)
/// or "late exchange" (dominant but for row and column n/2, zero except where they meet
/// n/2 + 1: its reduced diagonal stays zero, so every lane exchanges there).
fn symmetric_matrix(n: usize, kind: &str, seed: &mut u64) -> Mat<c64> {
    let mut a = Mat::<c64>::zeros(n, n);
    for i in 0..n {
        for j in 0..=i {
            let v = c64::new(uniform(seed), uniform(seed));
            (a[(i, j)], a[(j, i)]) = (v, v);
        }
    }
    if kind != "random" {
        for i in 0..n {
            a[(i, i)] += c64::new(2.0 * n as f64, -(n as f64));
        }
    }
    if kind == "random" && n > 1 {
        a[(0, 0)] = c64::new(0.0, 0.0);
    }
    if kind == "late exchange" && n > 2 {
        let k = n / 2;
        for j in 0..n {
            (a[(k, j)], a[(j, k)]) = (c64::new(0.0, 0.0), c64::new(0.0, 0.0));
        }
        let c = c64::new(n as f64, 0.5);
        (a[(k, k + 1)], a[(k + 1, k)]) = (c, c);
    }
    a
}

#[test]
fn symmetric_factorisation_pivots_alike_and_agrees_to_rounding() {
    // Three kinds of complex symmetric lanes: diagonally dominant (no row ever moves, every
    // row of U is mirrored), dominant but with a tiny diagonal entry half-way down (every
    // lane exchanges rows there, so mirroring stops mid-way), and random (lanes exchange
    // rows differently, from the first column on).
    let mut seed = 0x51_u64;
    for n in [1, 2, 5, 8, 20] {
        for kind in ["dominant", "late exchange", "random"] {
            let mats: Vec<Mat<c64>> = (0..LANES).map(|_| symmetric_matrix(n, kind, &mut seed)).collect();
            let mut general = BatchLu::new(n);
            for (l, a) in mats.iter().enumerate() {
                load(&mut general, l, a);
            }
            let mut symmetric = general.clone();
            let rc_general = general.factor();
            let rc_symmetric = symmetric.factor_symmetric();
            let what = format!("n = {n}, {kind}");
            assert_eq!(general.perm, symmetric.perm, "{what}: pivots");
            if kind == "late exchange" && n > 2 {
                assert!(symmetric.perm[n / 2].iter().all(|&p| p != n / 2), "{what}: no exchange");
            }
            let rhs = Mat::<c64>::from_fn(n, 1, |i, _| c64::new(1.0 + i as f64, 0.5 - i as f64));
            let (x_general, x_symmetric) = (solve_lanes(&mut general, &rhs), solve_lanes(&mut symmetric, &rhs));
            for (l, a) in mats.iter().enumerate() {
                // The residual against the matrix itself, relative to ‖A‖ ‖x‖: backward
                // stable to a few hundred ulps at n = 20.
                let x = &x_symmetric[l];
                let residual = (a * x - &rhs).norm_max();
                let scale = real_norm1(a) * x.norm_max();
                assert!(residual <= 1e-13 * scale, "{what}, lane {l}: residual {residual:e}");
                let gap = (x - &x_general[l]).norm_max() / x.norm_max();
                // Both solve the same system; they differ by rounding amplified by κ.
                let kappa = 1.0 / rc_general[l];
                assert!(
                    gap <= 1e-14 * kappa.max(1.0),
                    "{what}, lane {l}: gap {gap:e}, κ {kappa:e}"
                );
                let rc_gap = (rc_symmetric[l] - rc_general[l]).abs() / rc_general[l];
                assert!(
                    rc_gap <= 1e-9,
                    "{what}, lane {l}: rcond {} vs {}",
                    rc_symmetric[l],
                    rc_general[l]
                );
            }
        }
    }
}

#[test]
fn the_diagonal_stays_the_pivot_down_to_the_threshold() {
    // A = [a 1; 1 1]: weighted, the diagonal counts |a|²/|a| = |a| against 1²/1 = 1 below
    // it, so it stays while |a| ≥ τ² = 0.01 (the equilibrated matrix [1 1/√a; 1/√a 1]
    // keeps its pivot 1 while 1/√a ≤ 1/τ). Strict partial pivoting would exchange for
    // every |a| < 1. One batch, one a per lane, each decided alone.
    let tau2 = PIVOT_THRESHOLD * PIVOT_THRESHOLD;
    let diagonals = [0.9, 0.5, 2.0 * tau2, 1.01 * tau2, 0.99 * tau2, 0.5 * tau2, 0.0, 1e-9];
    let mut lu = BatchLu::new(2);
    let mats: Vec<Mat<c64>> = diagonals
        .iter()
        .map(|&a| Mat::from_fn(2, 2, |i, j| c64::new(if i + j == 0 { a } else { 1.0 }, 0.0)))
        .collect();
    for (l, a) in mats.iter().enumerate() {
        load(&mut lu, l, a);
    }
    let rcond = lu.factor_symmetric();
    let rhs = Mat::<c64>::from_fn(2, 1, |i, _| c64::new(1.0 + i as f64, -1.0));
    let x = solve_lanes(&mut lu, &rhs);
    for (l, &a) in diagonals.iter().enumerate() {
        let kept = a >= tau2;
        assert_eq!(lu.perm[0][l], if kept { 0 } else { 1 }, "a = {a:e}");
        let residual = (&mats[l] * &x[l] - &rhs).norm_max();
        // Kept at a = 2τ², the multiplier is 1/a = 50 (10 in the equilibrated matrix).
        assert!(residual <= 1e-14 * real_norm1(&mats[l]) * x[l].norm_max(), "a = {a:e}");
        assert!(rcond[l] > 0.0, "a = {a:e}: A is not singular");
    }
}

#[test]
fn pivots_do_not_depend_on_the_units_of_the_dofs() {
    // D A D with D a diagonal of powers of two (exact: metres against millimetres, newtons
    // against kilonewtons, up to 2^±20) pivots as A does, and its solution is D⁻¹ x, bit for
    // bit: every term of an entry scales by the same d_i d_j. Strict partial pivoting on
    // these scaled matrices picks other rows. (A zero diagonal has no scale to undo: such
    // a row is weighted 1, so these matrices have none.)
    let n = 12;
    let mut seed = 0x5ca1e_u64;
    let mut lu = BatchLu::new(n);
    let mut scaled = BatchLu::new(n);
    let mut scales = Vec::new();
    for l in 0..LANES {
        let mut a = symmetric_matrix(n, if l % 2 == 0 { "random" } else { "dominant" }, &mut seed);
        a[(0, 0)] = c64::new(0.1, uniform(&mut seed));
        let d: Vec<f64> = (0..n).map(|_| 2f64.powi((40.0 * uniform(&mut seed)) as i32)).collect();
        load(&mut lu, l, &a);
        load(&mut scaled, l, &Mat::from_fn(n, n, |i, j| a[(i, j)] * (d[i] * d[j])));
        scales.push(d);
    }
    lu.factor();
    scaled.factor();
    assert_eq!(lu.perm, scaled.perm);
    assert!(
        lu.perm.iter().enumerate().any(|(k, p)| p.iter().any(|&q| q != k)),
        "rows should move"
    );
    let rhs = Mat::<c64>::from_fn(n, 1, |i, _| c64::new(1.0, i as f64));
    let x = solve_lanes(&mut lu, &rhs);
    // D A D y = D b in each lane (lanes are independent), so D y is x.
    let mut yr: Vec<Lanes> = (0..n)
        .map(|i| std::array::from_fn(|l| rhs[(i, 0)].re * scales[l][i]))
        .collect();
    let mut yi: Vec<Lanes> = (0..n)
        .map(|i| std::array::from_fn(|l| rhs[(i, 0)].im * scales[l][i]))
        .collect();
    scaled.solve_in_place(SplitLanesMut::new(&mut yr, &mut yi), 1);
    for (l, d) in scales.iter().enumerate() {
        for i in 0..n {
            let back = c64::new(yr[i][l], yi[i][l]) * d[i];
            assert_eq!(back.re.to_bits(), x[l][(i, 0)].re.to_bits(), "lane {l}, entry {i}");
            assert_eq!(back.im.to_bits(), x[l][(i, 0)].im.to_bits(), "lane {l}, entry {i}");
        }
    }
}

#[test]
fn pivots_at_the_threshold_stay_backward_stable() {
    // Near the threshold's worst case: every diagonal of modulus 1.05 τ times the largest
    // off-diagonal one, so the first pivot is kept with multipliers up to 1/(1.05 τ) ≈ 9.5
    // where strict partial pivoting would exchange. Random complex symmetric and
    // non-symmetric matrices, n up to 24: the residual stays at rounding relative to
    // ‖A‖ ‖x‖.
    let mut seed = 0x7a0_u64;
    let (mut worst, mut kept, mut lanes): (f64, usize, usize) = (0.0, 0, 0);
    for n in [4, 8, 16, 20, 24] {
        for symmetric in [true, false] {
            let mut lu = BatchLu::new(n);
            let mut mats = Vec::new();
            for l in 0..LANES {
                let mut a = Mat::<c64>::from_fn(n, n, |_, _| c64::new(uniform(&mut seed), uniform(&mut seed)));
                if symmetric {
                    a = Mat::from_fn(n, n, |i, j| if i <= j { a[(i, j)] } else { a[(j, i)] });
                }
                let off = (0..n * n)
                    .filter(|e| e / n != e % n)
                    .map(|e| a[(e / n, e % n)].norm())
                    .fold(0.0, f64::max);
                for i in 0..n {
                    a[(i, i)] = a[(i, i)] * (1.05 * PIVOT_THRESHOLD * off / a[(i, i)].norm());
                }
                load(&mut lu, l, &a);
                mats.push(a);
            }
            if symmetric {
                lu.factor_symmetric();
            } else {
                lu.factor();
            }
            let rhs = Mat::<c64>::from_fn(n, 1, |i, _| c64::new(0.5 - i as f64, 1.0));
            let x = solve_lanes(&mut lu, &rhs);
            kept += (0..LANES).filter(|&l| lu.perm[0][l] == 0).count();
            lanes += LANES;
            for (a, x) in mats.iter().zip(&x) {
                let backward = (a * x - &rhs).norm_max() / (real_norm1(a) * x.norm_max());
                worst = worst.max(backward);
            }
        }
    }
    assert_eq!(kept, lanes, "every lane should keep its first pivot");
    // 8.7e-16 measured: a few ulps, as partial pivoting typically gives.
    assert!(worst <= 1e-13, "worst backward error {worst:e}");
}

/// A batch mixing `symmetric_matrix`'s three kinds of lane.
const MIXED_KINDS: [&str; LANES] = [
    "dominant",
    "late exchange",
    "random",
    "dominant",
    "random",
    "late exchange",
    "dominant",
    "random",
];

#[test]
fn symmetric_lanes_get_what_they_would_get_alone() {
    // Lanes that never move rows (mirrored throughout), move them half-way, or from the
    // start, in one batch: the mixed steps select per lane, so every lane's bits match the
    // lane factored alone.
    let n = 9;
    let mut seed = 0xa11_u64;
    let kinds = MIXED_KINDS;
    let mats: Vec<Mat<c64>> = kinds.iter().map(|k| symmetric_matrix(n, k, &mut seed)).collect();
    let rhs: Vec<Lanes> = (0..n).map(|i| [1.0 + i as f64; LANES]).collect();
    let run = |lanes: &[&Mat<c64>]| {
        let mut lu = BatchLu::new(n);
        for (l, a) in lanes.iter().enumerate() {
            load(&mut lu, l, a);
        }
        let rcond = lu.factor_symmetric();
        let (mut br, mut bi) = (rhs.clone(), vec![ZERO; n]);
        lu.solve_in_place(SplitLanesMut::new(&mut br, &mut bi), 1);
        (rcond, br, bi, lu.perm.clone())
    };
    let (rcond, br, bi, perm) = run(&mats.iter().collect::<Vec<_>>());
    let moved_at = |l: usize| (0..n).find(|&k| perm[k][l] != k);
    assert_eq!(moved_at(0), None, "a dominant lane should keep its rows");
    assert_eq!(moved_at(1), Some(n / 2), "the late lane should exchange half-way");
    assert!(
        moved_at(2).is_some_and(|k| k < n / 2),
        "a random lane should exchange early"
    );
    for (l, a) in mats.iter().enumerate() {
        let (rc_alone, br_alone, bi_alone, _) = run(&[a; LANES]);
        assert_eq!(bits(rcond[l]), bits(rc_alone[0]), "rcond of lane {l} ({})", kinds[l]);
        for e in 0..n {
            assert_eq!(bits(br[e][l]), bits(br_alone[e][0]), "lane {l}, entry {e} (re)");
            assert_eq!(bits(bi[e][l]), bits(bi_alone[e][0]), "lane {l}, entry {e} (im)");
        }
    }
}

#[test]
fn symmetric_factorisation_reads_the_upper_triangle_only() {
    // NaN below the diagonal changes no bit of the factors' use, whether the lanes keep
    // their rows, exchange them half-way or from the start, or mix all three.
    let mut seed = 0x0ff_u64;
    for n in [1, 2, 5, 9, 20] {
        for kinds in [
            ["dominant"; LANES],
            ["late exchange"; LANES],
            ["random"; LANES],
            MIXED_KINDS,
        ] {
            let mut full = BatchLu::new(n);
            for (l, kind) in kinds.iter().enumerate() {
                load(&mut full, l, &symmetric_matrix(n, kind, &mut seed));
            }
            let mut upper = full.clone();
            for i in 0..n {
                for j in 0..i {
                    upper.set_lanes(i, j, ComplexLanes::splat(c64::new(f64::NAN, f64::NAN)));
                }
            }
            let what = format!("n = {n}, {}", if kinds == MIXED_KINDS { "mixed" } else { kinds[0] });
            let (rc_full, rc_upper) = (full.factor_symmetric(), upper.factor_symmetric());
            assert_eq!(rc_full.map(bits), rc_upper.map(bits), "{what}: rcond");
            assert_eq!(full.perm, upper.perm, "{what}: pivots");
            assert!(rc_upper.iter().all(|&r| r > 0.0), "{what}: rcond {rc_upper:?}");
            let rhs: Vec<Lanes> = (0..n).map(|i| [1.0 + i as f64; LANES]).collect();
            let solve = |lu: &mut BatchLu| {
                let (mut br, mut bi) = (rhs.clone(), vec![ZERO; n]);
                lu.solve_in_place(SplitLanesMut::new(&mut br, &mut bi), 1);
                (br, bi)
            };
            let (x_full, x_upper) = (solve(&mut full), solve(&mut upper));
            for e in 0..n {
                assert_eq!(x_full.0[e].map(bits), x_upper.0[e].map(bits), "{what}, entry {e} (re)");
                assert_eq!(x_full.1[e].map(bits), x_upper.1[e].map(bits), "{what}, entry {e} (im)");
            }
        }
    }
}

#[test]
fn adjoint_solve_inverts_the_conjugate_transpose() {
    use faer::linalg::solvers::Solve;
    let n = 6;
    let mut seed = 11_u64;
    let mut rnd = || uniform(&mut seed);
    let mats: Vec<Mat<c64>> = (0..LANES)
        .map(|_| Mat::<c64>::from_fn(n, n, |_, _| c64::new(rnd(), rnd())))
        .collect();
    let b = Mat::<c64>::from_fn(n, 1, |i, _| c64::new(i as f64 - 2.0, 0.5 * i as f64));
    // Complex symmetric systems through `factor_symmetric`: every lane L D Lᵀ (the
    // conjugated solve only), and mixed with lanes that exchange rows (both solves).
    let mut sym_seed = 5_u64;
    let dominant: Vec<Mat<c64>> = (0..LANES)
        .map(|_| symmetric_matrix(n, "dominant", &mut sym_seed))
        .collect();
    let mixed: Vec<Mat<c64>> = (0..LANES)
        .map(|l| symmetric_matrix(n, if l % 3 == 1 { "random" } else { "dominant" }, &mut sym_seed))
        .collect();
    // Uniform and per-lane permutations both: all lanes alike, then all different.
    // With `factor_symmetric`, how many lanes factor as L D Lᵀ.
    let cases: [(Vec<&Mat<c64>>, Option<usize>); 4] = [
        (vec![&mats[0]; LANES], None),
        (mats.iter().collect(), None),
        (dominant.iter().collect(), Some(LANES)),
        (mixed.iter().collect(), Some(LANES - 3)),
    ];
    for (lanes, ldlt_count) in cases {
        let mut lu = BatchLu::new(n);
        for (l, a) in lanes.iter().enumerate() {
            load(&mut lu, l, a);
        }
        if let Some(expected) = ldlt_count {
            lu.factor_symmetric();
            let ldlt = lu.ldlt_lanes();
            assert_eq!(ldlt.iter().filter(|&&l| l).count(), expected, "{ldlt:?}");
        } else {
            lu.factor();
        }
        for i in 0..n {
            lu.x_re[i] = Line([b[(i, 0)].re; LANES]);
            lu.x_im[i] = Line([b[(i, 0)].im; LANES]);
        }
        lu.solve_adjoint::<true>();
        for (l, a) in lanes.iter().enumerate() {
            let x = a.adjoint().partial_piv_lu().solve(&b);
            for i in 0..n {
                let got = c64::new(lu.x_re[i].0[l], lu.x_im[i].0[l]);
                assert!((got - x[(i, 0)]).norm() < 1e-12 * x.norm_l2(), "lane {l}, entry {i}");
            }
        }
    }
}

#[test]
fn dispatched_and_baseline_code_give_the_same_bits() {
    // `factor` and `solve_in_place` run under `simd::dispatch_fused` (the fused build with
    // AVX-512 or AVX2 on CPUs that have them); the `_inline` bodies called from here
    // compile for the baseline target (SSE2, `mul_add` as a correctly rounded library call).
    let n = 9;
    let mut seed = 99_u64;
    let mut lu = random_batch(n, &mut seed);
    let (mut br, mut bi) = (random_lanes(n * 3, &mut seed), random_lanes(n * 3, &mut seed));
    let mut baseline = lu.clone();
    let (mut cr, mut ci) = (br.clone(), bi.clone());
    let rc = lu.factor();
    lu.solve_in_place(SplitLanesMut::new(&mut br, &mut bi), 3);
    // The build the dispatcher runs: the unfused one at the baseline level (`RCSA_ISA`).
    let rc_base = if crate::instruction_set() == crate::InstructionSet::Baseline {
        let rc = baseline.factor_inline::<false>(false);
        baseline.solve_in_place_inline::<false>(&mut cr, &mut ci, 3);
        rc
    } else {
        let rc = baseline.factor_inline::<true>(false);
        baseline.solve_in_place_inline::<true>(&mut cr, &mut ci, 3);
        rc
    };
    assert_eq!(rc.map(f64::to_bits), rc_base.map(f64::to_bits));
    let same = |x: &[Lanes], y: &[Lanes]| x.iter().zip(y).all(|(a, b)| a.map(f64::to_bits) == b.map(f64::to_bits));
    assert!(same(&br, &cr) && same(&bi, &ci));
}

#[test]
fn factors_that_overflow_give_zero_rcond() {
    // Wilkinson's growth matrix scaled so that ‖A‖₁ is finite (3s) but U's last entry,
    // 4s, overflows to inf: that lane is flagged, the identity lanes are not.
    let s = 5e307;
    let w = [[1.0, 0.0, 1.0], [-1.0, 1.0, 1.0], [-1.0, -1.0, 1.0]];
    let mut lu = BatchLu::new(3);
    for l in 0..LANES {
        lu.set_identity(l);
    }
    for (i, row) in w.iter().enumerate() {
        for (j, &v) in row.iter().enumerate() {
            lu.set(2, i, j, c64::new(s * v, 0.0));
        }
    }
    let rcond = lu.factor();
    assert_eq!(rcond[2], 0.0);
    assert!(rcond.iter().enumerate().all(|(l, &r)| l == 2 || r == 1.0), "{rcond:?}");
}

#[test]
fn symmetric_factors_that_overflow_give_zero_rcond() {
    // [a b b; b 1 1; b 1 1] with a = 1e190, b = 1e250: ‖A‖₁ is finite, every squared
    // modulus of the first column overflows (so no weight applies and the diagonal, first,
    // stays the pivot), and the reduced column 1 − b²/a is −inf: flagged on both paths,
    // identity lanes are not.
    let (a, b) = (1e190, 1e250);
    let m = [[a, b, b], [b, 1.0, 1.0], [b, 1.0, 1.0]];
    for symmetric in [false, true] {
        let mut lu = BatchLu::new(3);
        for l in 0..LANES {
            lu.set_identity(l);
        }
        for (i, row) in m.iter().enumerate() {
            for (j, &v) in row.iter().enumerate() {
                lu.set(4, i, j, c64::new(v, 0.0));
            }
        }
        let rcond = if symmetric { lu.factor_symmetric() } else { lu.factor() };
        assert_eq!(lu.ldlt_lanes()[4], symmetric, "the diagonal stays the pivot");
        assert_eq!(rcond[4], 0.0, "symmetric: {symmetric}");
        assert!(rcond.iter().enumerate().all(|(l, &r)| l == 4 || r == 1.0), "{rcond:?}");
    }
}

#[test]
fn pivots_per_lane() {
    // Lane 0 needs a row swap ([0 1; 2 0]), lane 1 does not: x = [1; 1] in both.
    let mut lu = BatchLu::new(2);
    for l in 0..LANES {
        lu.set_identity(l);
    }
    lu.set(0, 0, 0, c64::new(0.0, 0.0));
    lu.set(0, 0, 1, c64::new(1.0, 0.0));
    lu.set(0, 1, 0, c64::new(2.0, 0.0));
    lu.set(0, 1, 1, c64::new(0.0, 0.0));
    lu.set(1, 0, 0, c64::new(3.0, 0.0));
    lu.set(1, 1, 1, c64::new(0.0, 1.0));
    let rcond = lu.factor();
    assert!(rcond[0] > 0.1 && rcond[1] > 0.1 && rcond[2] == 1.0);
    let (mut br, mut bi) = (vec![ZERO; 2], vec![ZERO; 2]);
    br[0][0] = 1.0;
    br[1][0] = 2.0;
    br[0][1] = 3.0;
    bi[1][1] = 1.0;
    lu.solve_in_place(SplitLanesMut::new(&mut br, &mut bi), 1);
    for l in 0..2 {
        for i in 0..2 {
            assert!((br[i][l] - 1.0).abs() < 1e-15 && bi[i][l].abs() < 1e-15, "lane {l}");
        }
    }
}

#[test]
fn singular_lane_gives_zero_and_leaves_the_others_alone() {
    let mut lu = BatchLu::new(2);
    for l in 0..LANES {
        lu.set_identity(l);
    }
    for (i, j) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
        lu.set(3, i, j, c64::new(1.0, 0.0));
    }
    lu.set(5, 1, 1, c64::new(f64::NAN, 0.0));
    let rcond = lu.factor();
    assert_eq!(rcond[3], 0.0);
    assert_eq!(rcond[5], 0.0);
    for l in [0, 1, 2, 4, 6, 7] {
        assert_eq!(rcond[l], 1.0, "lane {l}");
    }
}
