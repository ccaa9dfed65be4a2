//! Shared support for the machine tests: comparing two coupled results over the named points.
#![allow(dead_code)]

use faer::MatRef;
use rcsa_core::{Dof, FrfArray};

/// Largest |a − b| over every pair of `labels`, relative to b's largest entry on each line.
pub fn worst_difference_at(a: &FrfArray, b: &FrfArray, labels: &[Dof]) -> f64 {
    let mut worst = 0.0f64;
    for f in 0..b.grid().len() {
        let scale = b.at(f).norm_max();
        for p in labels {
            for q in labels {
                let d = a.get_by_label(f, p, q).unwrap() - b.get_by_label(f, p, q).unwrap();
                worst = worst.max(d.norm() / scale);
            }
        }
    }
    worst
}

/// Largest |a − b| over the entries of two square matrices, and b's largest diagonal entry
/// (the scale a flexibility's error is judged against).
pub fn worst_entry_difference(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> (f64, f64) {
    let n = b.nrows();
    let scale = (0..n).fold(0.0f64, |s, i| s.max(b[(i, i)].abs()));
    let worst = (0..n)
        .flat_map(|i| (0..n).map(move |j| (i, j)))
        .fold(0.0f64, |w, (i, j)| w.max((a[(i, j)] - b[(i, j)]).abs()));
    (worst, scale)
}
