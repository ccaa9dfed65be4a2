//! Lane-wise complex arithmetic and the dot products of the factorisation and substitutions.

use super::*;

// Lane-wise kernels take and return arrays by value, so that no two `&mut` lanes can alias.

/// a + b per lane.
#[inline(always)]
pub(super) fn add(a: Lanes, b: Lanes) -> Lanes {
    lanewise2(a, b, |a, b| a + b)
}

/// 0 · Re z + 0 · Im z per lane: ±0 when z is finite, NaN otherwise.
#[inline(always)]
pub(super) fn zero_times(zr: Lanes, zi: Lanes) -> Lanes {
    lanewise2(zr, zi, |r, m| 0.0 * r + 0.0 * m)
}

/// |z|² per lane.
#[inline(always)]
pub(super) fn norm_sqr(zr: Lanes, zi: Lanes) -> Lanes {
    lanewise2(zr, zi, |r, i| r * r + i * i)
}

/// |z|² · w per lane: a pivot candidate's weighted magnitude.
#[inline(always)]
pub(super) fn weighted(mag: Lanes, w: Line) -> Lanes {
    lanewise2(mag, w.0, |m, w| m * w)
}

/// |Re z| + |Im z| per lane: the norm of z as a real 2-vector in the real 1-norm.
#[inline(always)]
pub(super) fn abs_sum(zr: Lanes, zi: Lanes) -> Lanes {
    lanewise2(zr, zi, |r, i| r.abs() + i.abs())
}

/// One step of a per-lane search for the first largest value: the running maximum and its
/// index (kept as f64 so that the selects vectorise) after looking at `v`, found at `at`.
#[inline(always)]
pub(super) fn first_max(best: Lanes, best_at: Lanes, v: Lanes, at: f64) -> (Lanes, Lanes) {
    (
        lanewise2(v, best, |v, best| if v > best { v } else { best }),
        lanewise3(v, best, best_at, |v, best, best_at| if v > best { at } else { best_at }),
    )
}

/// The estimator's sign of a real component: 1 for v ≥ 0, −1 otherwise (LAPACK's SIGN(1, v)).
#[inline(always)]
pub(super) fn sign(v: f64) -> f64 {
    if v >= 0.0 {
        1.0
    } else {
        -1.0
    }
}

/// z − a · x per lane, complex.
#[inline(always)]
pub(super) fn cmul_sub<const FUSED: bool>(
    zr: Lanes,
    zi: Lanes,
    ar: Lanes,
    ai: Lanes,
    xr: Lanes,
    xi: Lanes,
) -> (Lanes, Lanes) {
    (
        mul_add::<FUSED>(ai, xi, mul_sub::<FUSED>(ar, xr, zr)),
        mul_sub::<FUSED>(ai, xr, mul_sub::<FUSED>(ar, xi, zi)),
    )
}

/// a · b per lane, complex.
#[inline(always)]
pub(super) fn cmul<const FUSED: bool>(ar: Lanes, ai: Lanes, br: Lanes, bi: Lanes) -> (Lanes, Lanes) {
    let (rr, ii) = (lanewise2(ar, br, |a, b| a * b), lanewise2(ai, br, |a, b| a * b));
    (mul_sub::<FUSED>(ai, bi, rr), mul_add::<FUSED>(ar, bi, ii))
}

/// `len` consecutive entries from `start` of a split matrix: real and imaginary parts.
#[inline(always)]
pub(super) fn span<'a>(re: &'a [Line], im: &'a [Line], start: usize, len: usize) -> (&'a [Line], &'a [Line]) {
    (&re[start..start + len], &im[start..start + len])
}

/// The partial sums z_t − Σ_p a_t[p] · b[p] of `T` entries, with a_t conjugated when `CONJ`:
/// in one loop where the vector registers hold them all (AVX-512), one entry at a time where
/// they do not ([`crate::simd::narrow`]), with the same bits either way.
#[inline(always)]
pub(super) fn dot_tile<const T: usize, const FUSED: bool, const CONJ: bool>(
    z: ([Lanes; T], [Lanes; T]),
    b: (&[Line], &[Line]),
    a: [(&[Line], &[Line]); T],
) -> ([Lanes; T], [Lanes; T]) {
    if T > 1 && crate::simd::narrow() {
        // 4T sums of 8 lanes are 8T 256-bit registers: at T = 4 twice AVX2's 16, and the
        // spilled sums made every term a load and a store. One entry at a time needs 8.
        let (mut zr, mut zi) = z;
        for t in 0..T {
            let ([r], [i]) = dot_entries::<1, FUSED, CONJ>(([zr[t]], [zi[t]]), b, [a[t]]);
            (zr[t], zi[t]) = (r, i);
        }
        return (zr, zi);
    }
    dot_entries::<T, FUSED, CONJ>(z, b, a)
}

/// [`dot_tile`]'s sums, all `T` entries in one loop. Each complex product's four real products
/// go to four separate sums, so no sum waits on the latency of another: 4T independent chains.
/// The slices are cut to one length first, so the loop indexes them without bounds checks.
/// Each entry's sums run in the same order whatever T is, so a tile's entries get the same
/// bits one at a time.
#[inline(always)]
pub(super) fn dot_entries<const T: usize, const FUSED: bool, const CONJ: bool>(
    z: ([Lanes; T], [Lanes; T]),
    b: (&[Line], &[Line]),
    a: [(&[Line], &[Line]); T],
) -> ([Lanes; T], [Lanes; T]) {
    let len = b.0.len();
    let (br, bi) = (&b.0[..len], &b.1[..len]);
    // Plain loops, not `std::array::from_fn` (docs/performance.md, "How the kernels are written").
    let (mut ar, mut ai): ([&[Line]; T], [&[Line]; T]) = ([&[]; T], [&[]; T]);
    for t in 0..T {
        (ar[t], ai[t]) = (&a[t].0[..len], &a[t].1[..len]);
    }
    let mut rr = z.0; // z_re − Σ a_re b_re
    let mut ri = [ZERO; T]; // + Σ a_im b_im (− when conjugated)
    let mut ir = z.1; // z_im − Σ a_re b_im
    let mut ii = [ZERO; T]; // − Σ a_im b_re (+ when conjugated)
    for p in 0..len {
        let (br, bi) = (br[p].0, bi[p].0);
        for t in 0..T {
            let (ar, ai) = (ar[t][p].0, ai[t][p].0);
            rr[t] = mul_sub::<FUSED>(ar, br, rr[t]);
            ir[t] = mul_sub::<FUSED>(ar, bi, ir[t]);
            if CONJ {
                ri[t] = mul_sub::<FUSED>(ai, bi, ri[t]);
                ii[t] = mul_add::<FUSED>(ai, br, ii[t]);
            } else {
                ri[t] = mul_add::<FUSED>(ai, bi, ri[t]);
                ii[t] = mul_sub::<FUSED>(ai, br, ii[t]);
            }
        }
    }
    for t in 0..T {
        rr[t] = add(rr[t], ri[t]);
        ir[t] = add(ir[t], ii[t]);
    }
    (rr, ir)
}
