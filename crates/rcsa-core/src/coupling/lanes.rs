//! Lane-wise helpers of the coupling kernel: complex products split into real and imaginary
//! lanes, direct sums over receptance entries, joint compliances per lane.

use super::*;

pub(super) const ZERO: Lanes = [0.0; LANES];

// Lane helpers take and return arrays by value, so that no two `&mut` lanes can alias.
#[inline(always)]
pub(super) fn axpy(acc: Lanes, x: Lanes, a: f64) -> Lanes {
    std::array::from_fn(|l| acc[l] + a * x[l])
}

/// dst += a · src over whole lane-minor slices.
#[inline(always)]
pub(super) fn flat_axpy(dst: &mut [Lanes], src: &[Lanes], a: f64) {
    for (d, s) in dst.as_flattened_mut().iter_mut().zip(src.as_flattened()) {
        *d += a * s;
    }
}

#[inline(always)]
pub(super) fn neg(x: Lanes) -> Lanes {
    std::array::from_fn(|l| -x[l])
}

/// Σ coef · Y over a direct sum's terms, each block read as `layouts` says.
/// A function, not a closure, so that it is compiled inside the dispatched kernel.
///
/// Each term also prefetches its entry one block further on. [`LaneBlocks`] and the lanes
/// `synthesize_lanes` writes for consecutive batches lie one after another in memory, so that
/// is the entry the next batch reads. A position-invariant side's blocks for every line do not
/// fit in L2 (8.8 MB packed for the 6-DOF benchmark), and without the hint these loads stall
/// the kernel. Where the next block is not there (per-batch gathers) the hint costs two
/// instructions per term and changes no result.
#[inline(always)]
pub(super) fn sum_terms(blocks: &[LaneBlock<'_>], layouts: &[Layout], terms: &[Term]) -> (Lanes, Lanes) {
    let (mut zr, mut zi) = (ZERO, ZERO);
    for t in terms {
        let b = &blocks[t.component];
        let at = match layouts[t.component] {
            Layout::Full => t.at,
            Layout::Upper => t.upper,
            Layout::Packed => t.packed,
        };
        zr = axpy(zr, b.re[at], t.coef);
        zi = axpy(zi, b.im[at], t.coef);
        prefetch_l2(b.re.as_ptr().wrapping_add(b.re.len() + at));
        prefetch_l2(b.im.as_ptr().wrapping_add(b.im.len() + at));
    }
    (zr, zi)
}

/// Adds `law`'s compliance at each of `omegas` (one per lane) to z. Spare lanes of a partial
/// batch get the static compliance; callers replace them by an identity system.
#[inline(always)]
pub(super) fn add_compliance_lanes(law: JointDirection, omegas: &[f64], zr: &mut Lanes, zi: &mut Lanes) {
    // Rigid rows add nothing and free directions have no row.
    if let JointDirection::Flexible { stiffness, damping } = law {
        let mut omega = ZERO;
        omega[..omegas.len()].copy_from_slice(omegas);
        // c64::inv's arithmetic, by value across lanes so it vectorises.
        let wc: Lanes = std::array::from_fn(|l| omega[l] * damping);
        let d: Lanes = std::array::from_fn(|l| stiffness * stiffness + wc[l] * wc[l]);
        *zr = std::array::from_fn(|l| zr[l] + stiffness / d[l]);
        *zi = std::array::from_fn(|l| zi[l] + (0.0 - wc[l] / d[l]));
    }
}
