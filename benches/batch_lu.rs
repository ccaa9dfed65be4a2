//! The batched interface kernel alone ([`batch_lu::BatchLu`]): one batch of 8 frequency lines,
//! factored with its condition estimate, and solved for 3 right-hand sides, at the sizes of
//! the per-position benchmark's interface systems (8 constraints with 3-DOF points, 20 with
//! 6-DOF points). The data stay in L1, so the figures measure the arithmetic, not memory; set
//! against the operation counts they give the kernel's share of the core's peak rate
//! (docs/performance.md, "What the 6-DOF target needs").
//!
//! Run: `cargo bench --bench batch_lu`.

#![allow(missing_docs)] // criterion_group! generates an undocumented public function.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use rcsa::core::batch_lu::{BatchLu, LANES};

/// Deterministic pseudo-random numbers in [-1, 1).
fn lcg(seed: &mut u64) -> f64 {
    *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

/// A complex-symmetric system per lane like an interface matrix Z: a dominant diagonal
/// (joint compliance plus driving-point receptances) and smaller cross terms, varying
/// slightly from lane to lane as neighbouring lines do.
fn loaded(n: usize) -> BatchLu {
    let mut seed = 11;
    let mut lu = BatchLu::new(n);
    for i in 0..n {
        for j in i..n {
            let (re0, im0) = (if i == j { 4.0 } else { 0.0 } + lcg(&mut seed), 0.5 * lcg(&mut seed));
            let (re, im): ([f64; LANES], [f64; LANES]) = (
                std::array::from_fn(|l| re0 * (1.0 + 1e-3 * l as f64)),
                std::array::from_fn(|l| im0 * (1.0 - 1e-3 * l as f64)),
            );
            lu.set_lanes(i, j, re, im);
            lu.set_lanes(j, i, re, im);
        }
    }
    lu
}

fn bench(c: &mut Criterion) {
    for n in [8, 20] {
        let fresh = loaded(n);
        let rc = fresh.clone().factor();
        assert!(
            rc.iter().all(|&r| r > 1e-3),
            "n = {n}: test systems must be well conditioned"
        );
        c.bench_function(&format!("factor and rcond, n = {n}"), |b| {
            b.iter_batched_ref(|| fresh.clone(), |lu| lu.factor(), BatchSize::SmallInput)
        });
        let mut factored = fresh.clone();
        factored.factor();
        let rhs: (Vec<[f64; LANES]>, Vec<[f64; LANES]>) = (
            (0..3 * n).map(|k| [1.0 + k as f64; LANES]).collect(),
            (0..3 * n).map(|k| [0.5 - k as f64; LANES]).collect(),
        );
        c.bench_function(&format!("solve 3 right-hand sides, n = {n}"), |b| {
            b.iter_batched_ref(
                || rhs.clone(),
                |(re, im)| factored.solve_in_place(re, im, 3),
                BatchSize::SmallInput,
            )
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
