//! Shared support for the machine tests: comparing two coupled results over the named points.
#![allow(dead_code)]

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
