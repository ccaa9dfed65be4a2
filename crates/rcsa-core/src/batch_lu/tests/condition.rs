//! The condition estimate against exact inverses, and the first-probe variant.

use super::*;

/// Each lane's rcond over its exact value, the lanes factored together (`symmetric`: by
/// `factor_symmetric`). Asserts every estimate is a lower bound on ‖A⁻¹‖: rcond never
/// below the exact value.
fn rcond_over_exact(mats: &[Mat<c64>], symmetric: bool) -> Vec<f64> {
    use faer::linalg::solvers::DenseSolveCore;
    let mut lu = BatchLu::new(mats[0].nrows());
    for (l, a) in mats.iter().enumerate() {
        load(&mut lu, l, a);
    }
    let rcond = if symmetric { lu.factor_symmetric() } else { lu.factor() };
    let exact = mats
        .iter()
        .map(|a| 1.0 / (real_norm1(a) * real_norm1(&a.partial_piv_lu().inverse())));
    let ratios: Vec<f64> = rcond.iter().zip(exact).map(|(r, e)| r / e).collect();
    for (l, ratio) in ratios.iter().enumerate() {
        assert!(*ratio >= 1.0 - 1e-12, "lane {l}: rcond {ratio}× the exact value");
    }
    ratios
}

#[test]
fn estimate_is_close_for_random_dense_systems() {
    // The estimate is a lower bound on ‖A⁻¹‖, so rcond never falls below the exact value.
    // On 320 random systems per size (n = 4 … 40) the worst estimate came within 4× of the
    // exact ‖A⁻¹‖ (from e/2n, as LAPACK starts, within 2.1×).
    let n = 20;
    let mut seed = 2024_u64;
    let mut rnd = || uniform(&mut seed);
    let mut worst = 1.0_f64;
    for _ in 0..4 {
        let mats: Vec<Mat<c64>> = (0..LANES)
            .map(|_| Mat::<c64>::from_fn(n, n, |_, _| c64::new(rnd(), rnd())))
            .collect();
        for ratio in rcond_over_exact(&mats, false) {
            worst = worst.max(ratio);
        }
    }
    assert!(worst < 5.0, "worst overestimate of rcond: {worst}×");
}

/// A complex symmetric system like an interface matrix Z = B Y Bᵀ + K_j⁻¹: receptances of
/// `3n` modes with 2 % damping at ω, plus a joint compliance on the diagonal.
fn interface_like(n: usize, omega: f64, seed: &mut u64) -> Mat<c64> {
    let modes = 3 * n;
    let shapes = Mat::<f64>::from_fn(n, modes, |_, _| uniform(seed));
    let mut z = Mat::<c64>::zeros(n, n);
    for r in 0..modes {
        let wr = 100.0 * (1.0 + r as f64) * (1.0 + 0.3 * uniform(seed));
        let h = c64::new(wr * wr - omega * omega, 0.04 * omega * wr).inv();
        for i in 0..n {
            for j in 0..n {
                z[(i, j)] += h * shapes[(i, r)] * shapes[(j, r)];
            }
        }
    }
    // A joint about 10⁴ times stiffer than the first mode (unit modal masses).
    for i in 0..n {
        z[(i, i)] += c64::new(1e-8 * (1.5 + uniform(seed)), 1e-9 * uniform(seed));
    }
    z
}

/// Eight batches of 20 × 20 interface-like systems on lines between, near and at the
/// modes' frequencies.
fn interface_batches() -> Vec<Vec<Mat<c64>>> {
    let mut seed = 77_u64;
    (0..8)
        .map(|batch| {
            (0..LANES)
                .map(|l| {
                    let omega = 100.0 * (1.0 + (batch * LANES + l) as f64 * 0.9);
                    interface_like(20, omega, &mut seed)
                })
                .collect()
        })
        .collect()
}

#[test]
fn estimate_is_close_for_interface_like_systems() {
    // Lines between, near and at the modes' frequencies. These 64 come within 2.05× of the
    // exact ‖A⁻¹‖ (geometric mean 1.11×); the bounds are the worst and mean seen on 320 such
    // systems per size, n = 4 … 40 (2.9×, 1.20×), rounded up.
    let (mut worst, mut log_sum, mut count) = (1.0_f64, 0.0, 0);
    for mats in interface_batches() {
        for ratio in rcond_over_exact(&mats, true) {
            worst = worst.max(ratio);
            log_sum += ratio.ln();
            count += 1;
        }
    }
    let mean = (log_sum / count as f64).exp();
    assert!(
        worst <= 3.0 && mean <= 1.25,
        "rcond over the exact: worst {worst}×, mean {mean}×"
    );
}

/// Each lane's rcond, factored together by `factor_symmetric` with `estimate`.
fn rcond_by(mats: &[Mat<c64>], estimate: ConditionEstimate) -> [f64; LANES] {
    let mut lu = BatchLu::new(mats[0].nrows());
    lu.set_condition_estimate(estimate);
    for (l, a) in mats.iter().enumerate() {
        load(&mut lu, l, a);
    }
    lu.factor_symmetric()
}

#[test]
fn first_probe_is_hagers_first_step() {
    use faer::linalg::solvers::DenseSolveCore;
    // The first probe's estimate is the norm of one column of A⁻¹: a lower bound on
    // ‖A⁻¹‖ (rcond at least the exact value), never above Hager–Higham's (which only
    // climbs from it), and equal to it where that converges at its first vertex. On these
    // 64 interface-like lines it equals Hager–Higham's on 39 and comes within 4.1× of the
    // exact ‖A⁻¹‖ (geometric mean 1.39×; Hager–Higham's 2.05× and 1.11×, see above).
    let (mut worst, mut log_sum, mut count, mut equal) = (1.0_f64, 0.0, 0, 0);
    for (batch, mats) in interface_batches().into_iter().enumerate() {
        let first = rcond_by(&mats, ConditionEstimate::FirstProbe);
        let hager = rcond_by(&mats, ConditionEstimate::HagerHigham);
        for (l, a) in mats.iter().enumerate() {
            let exact = 1.0 / (real_norm1(a) * real_norm1(&a.partial_piv_lu().inverse()));
            assert!(
                first[l] >= hager[l],
                "batch {batch} lane {l}: {} < {}",
                first[l],
                hager[l]
            );
            assert!(
                first[l] >= exact * (1.0 - 1e-12),
                "batch {batch} lane {l}: below the exact"
            );
            equal += usize::from(first[l] == hager[l]);
            worst = worst.max(first[l] / exact);
            log_sum += (first[l] / exact).ln();
            count += 1;
        }
    }
    let mean = (log_sum / count as f64).exp();
    assert!(equal >= 32, "equal to Hager–Higham's on {equal} of {count} lines");
    assert!(
        worst <= 5.0 && mean <= 1.5,
        "first probe's rcond over the exact: worst {worst}×, mean {mean}×"
    );
}

#[test]
fn first_probe_changes_only_the_estimate() {
    // Same factors and solutions bit for bit; a singular lane is still flagged with 0.
    let n = 12;
    let mut seed = 5_u64;
    let mut hager = random_batch(n, &mut seed);
    for j in 0..n {
        // Lane 3 singular: its last row zero, so its last pivot is exactly zero.
        hager.re[(n - 1) * n + j].0[3] = 0.0;
        hager.im[(n - 1) * n + j].0[3] = 0.0;
    }
    let mut first = hager.clone();
    first.set_condition_estimate(ConditionEstimate::FirstProbe);
    assert_eq!(first.condition_estimate(), ConditionEstimate::FirstProbe);
    let (rc_hager, rc_first) = (hager.factor(), first.factor());
    assert_eq!(rc_first[3], 0.0, "the singular lane");
    assert_eq!(rc_hager[3], 0.0, "the singular lane");
    let (mut br, mut bi) = (random_lanes(n, &mut seed), random_lanes(n, &mut seed));
    let (mut cr, mut ci) = (br.clone(), bi.clone());
    hager.solve_in_place(SplitLanesMut::new(&mut br, &mut bi), 1);
    first.solve_in_place(SplitLanesMut::new(&mut cr, &mut ci), 1);
    for l in (0..LANES).filter(|&l| l != 3) {
        assert!(rc_first[l] >= rc_hager[l] && rc_first[l] > 0.0, "lane {l}");
        for e in 0..n {
            assert_eq!((br[e][l], bi[e][l]), (cr[e][l], ci[e][l]), "lane {l} entry {e}");
        }
    }
}
