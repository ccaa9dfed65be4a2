//! The batched interface kernel alone ([`batch_lu::BatchLu`]): one batch of 8 frequency lines,
//! factored with its condition estimate, and solved for 3 right-hand sides, at the sizes of
//! the per-position benchmark's interface systems (8 constraints with 3-DOF points, 20 with
//! 6-DOF points). The buffers are reused, so the data stay in L1 or L2 and the figures measure
//! the arithmetic, not memory (loading the entries is timed alone too, to subtract); set
//! against the operation counts they give the kernel's share of the core's peak rate
//! (docs/performance.md, "Where the 6-DOF time goes").
//!
//! Run: `cargo bench --bench batch_lu`.

#![allow(missing_docs)] // criterion_group! generates an undocumented public function.

use criterion::{criterion_group, criterion_main, Criterion};
use rcsa::core::batch_lu::{BatchLu, LANES};
use rcsa::core::{ComplexLanes, SplitLanesMut};

/// Deterministic pseudo-random numbers in [-1, 1).
fn lcg(seed: &mut u64) -> f64 {
    *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

/// One entry (i, j) of every lane's matrix: its real and imaginary parts.
type Entry = (usize, usize, [f64; LANES], [f64; LANES]);

/// A complex-symmetric system per lane like an interface matrix Z: a dominant diagonal
/// (joint compliance plus driving-point receptances) and smaller cross terms, varying
/// slightly from lane to lane as neighbouring lines do.
fn entries(n: usize) -> Vec<Entry> {
    let mut seed = 11;
    let mut out = Vec::new();
    for i in 0..n {
        for j in i..n {
            let (re0, im0) = (if i == j { 4.0 } else { 0.0 } + lcg(&mut seed), 0.5 * lcg(&mut seed));
            let (re, im): ([f64; LANES], [f64; LANES]) = (
                std::array::from_fn(|l| re0 * (1.0 + 1e-3 * l as f64)),
                std::array::from_fn(|l| im0 * (1.0 - 1e-3 * l as f64)),
            );
            out.push((i, j, re, im));
            if i != j {
                out.push((j, i, re, im));
            }
        }
    }
    out
}

/// Writes the systems into `lu`'s existing buffers, as the coupling kernel does per batch. (A
/// fresh clone per iteration made the figures mostly page faults: perf put 16 % of the samples
/// in the kernel's page-fault handler.)
fn load(lu: &mut BatchLu, entries: &[Entry]) {
    for &(i, j, re, im) in entries {
        lu.set_lanes(i, j, ComplexLanes { re, im });
    }
}

fn bench(c: &mut Criterion) {
    for n in [8, 20] {
        let systems = entries(n);
        let mut lu = BatchLu::new(n);
        load(&mut lu, &systems);
        let rc = lu.factor();
        assert!(
            rc.iter().all(|&r| r > 1e-3),
            "n = {n}: test systems must be well conditioned"
        );
        c.bench_function(&format!("load, n = {n}"), |b| b.iter(|| load(&mut lu, &systems)));
        c.bench_function(&format!("load, factor and rcond, n = {n}"), |b| {
            b.iter(|| {
                load(&mut lu, &systems);
                lu.factor()
            })
        });
        c.bench_function(&format!("load, factor_symmetric and rcond, n = {n}"), |b| {
            b.iter(|| {
                load(&mut lu, &systems);
                lu.factor_symmetric()
            })
        });
        load(&mut lu, &systems);
        lu.factor();
        let rhs: (Vec<[f64; LANES]>, Vec<[f64; LANES]>) = (
            (0..3 * n).map(|k| [1.0 + k as f64; LANES]).collect(),
            (0..3 * n).map(|k| [0.5 - k as f64; LANES]).collect(),
        );
        let (mut re, mut im) = rhs.clone();
        c.bench_function(&format!("solve 3 right-hand sides, n = {n}"), |b| {
            b.iter(|| {
                re.copy_from_slice(&rhs.0);
                im.copy_from_slice(&rhs.1);
                lu.solve_in_place(SplitLanesMut::new(&mut re, &mut im), 3)
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
