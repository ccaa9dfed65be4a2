//! Modal analysis of hex8 meshes of a few thousand DOFs (issue 3: "seconds, not minutes"): the
//! sparse block-Lanczos solver for the lowest 150 modes of a free-free box, at three mesh sizes.
//! The dense QR solver is not timed here (docs/performance.md compares the two).
//!
//! Run: `cargo bench --bench modal_analysis`.

#![allow(missing_docs)] // criterion_group! generates an undocumented public function.

use criterion::{criterion_group, criterion_main, Criterion};
use rcsa::fe::*;

fn free_box(div: [usize; 3]) -> FeModel {
    let mut fe = FeModel::new("box");
    fe.add_box(&BoxMesh::new([0.0; 3], [0.6, 0.4, 1.2], div, 1), Material::cast_iron())
        .unwrap();
    fe.set_damping(Damping::Modal { zeta: 0.02 }).unwrap();
    fe
}

fn bench(c: &mut Criterion) {
    for div in [[8, 6, 18], [10, 8, 24], [14, 10, 32]] {
        let fe = free_box(div);
        let n = fe.assemble().unwrap().nfree();
        let options = ModalOptions {
            max_modes: Some(150),
            solver: EigenSolver::Sparse,
            ..Default::default()
        };
        c.bench_function(&format!("sparse lowest 150 modes, free box, {n} DOFs"), |b| {
            b.iter(|| modal_analysis(&fe, &options).unwrap())
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
}
criterion_main!(benches);
