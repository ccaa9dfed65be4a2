//! Measures the worst errors of the property tests over many random cases, for
//! docs/verification.md. Ignored by default (it takes a few minutes):
//!
//! `cargo test --release --test verification_stats -- --ignored --nocapture`
//!
//! `RCSA_STATS_CASES` sets the case count (default 2000).

mod common;

use common::*;
use proptest::strategy::{Strategy, ValueTree};
use proptest::test_runner::{Config, RngSeed, TestRunner};

#[test]
#[ignore]
fn worst_errors_over_random_systems() {
    let cases: usize = std::env::var("RCSA_STATS_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2000);
    let mut runner = TestRunner::new(Config {
        rng_seed: RngSeed::Fixed(2026),
        ..Config::default()
    });
    let fractions = proptest::collection::vec(0.0f64..1.0, 3..7);
    let (mut full, mut asym, mut passive) = (0.0f64, 0.0f64, f64::NEG_INFINITY);
    let (mut worst_rcond, mut dofs) = (1.0f64, 0usize);
    for _ in 0..cases {
        let sys = toy_system().new_tree(&mut runner).unwrap().current();
        let fr = fractions.new_tree(&mut runner).unwrap().current();
        let grid = lines_for(&sys, &fr);
        let c = fbs(&sys, &full_modes(&sys), false, &grid);
        let d = direct(&sys, &grid);
        full = full.max(rel_error(&c.receptance, &d));
        worst_rcond = worst_rcond.min(c.rcond.iter().copied().fold(1.0, f64::min));
        dofs = dofs.max(sys.modal.iter().map(|m| m.nmodes()).sum());
        for f in 0..grid.len() {
            let y = c.receptance.at(f);
            let scale = (0..y.nrows())
                .flat_map(|i| (0..y.ncols()).map(move |j| (i, j)))
                .map(|(i, j)| y[(i, j)].norm())
                .fold(0.0, f64::max);
            for i in 0..y.nrows() {
                passive = passive.max(y[(i, i)].im / y[(i, i)].norm());
                for j in 0..i {
                    asym = asym.max((y[(i, j)] - y[(j, i)]).norm() / scale);
                }
            }
        }
    }
    println!("cases: {cases} random systems (up to {dofs} modes in total)");
    println!("full-basis FBS vs direct assembly, worst relative error: {full:.2e}");
    println!("reciprocity, worst relative asymmetry: {asym:.2e}");
    println!("passivity, largest Im(Y_ii)/|Y_ii| (must be <= 0): {passive:.2e}");
    println!("smallest interface rcond seen: {worst_rcond:.2e}");
}
