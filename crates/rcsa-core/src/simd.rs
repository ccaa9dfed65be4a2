//! Run-time choice of vector instructions for the lane kernels ([`crate::batch_lu`], the
//! coupling kernel), and a safe prefetch hint for them.
//!
//! The kernels are plain loops over `[f64; LANES]` arrays that LLVM vectorises. Compiled for the
//! baseline x86-64 target they get 2-wide SSE2 vectors. [`dispatch_fused`] runs a closure inside
//! pulp's `#[target_feature]` wrapper (AVX-512 when the CPU has it, else AVX2 and FMA, detected
//! once and cached by std), so every `#[inline(always)]` function the closure reaches is
//! compiled for 8- or 4-wide vectors as well.
//!
//! Kernels that multiply and add come in two builds selected by a `FUSED` const parameter
//! ([`mul_sub`], [`mul_add`]). [`dispatch_fused`] runs the fused build where the CPU has FMA
//! (x86-64-v3 and up, every aarch64) and the unfused build elsewhere, where a fused multiply–add
//! would be a slow library call. Within one build the results are bit-identical whatever the
//! vector width (kernels size their register tiles by [`narrow`] without changing any sum's
//! order): the same IEEE operations run in the same order, `f64::mul_add` rounds once on
//! every path, and LLVM never contracts a·b + c into an FMA unless fast-math flags allow it,
//! which Rust does not set. The two builds differ in rounding only.

use faer::traits::pulp;

/// One value per line of a batch (see [`crate::batch_lu::LANES`]).
pub(crate) type Lanes = [f64; crate::batch_lu::LANES];

/// Runs `fused(state)` under the widest instruction set when the CPU has fused multiply–add, and
/// `unfused(state)` on the baseline otherwise. The two closures are the `FUSED = true` and
/// `FUSED = false` builds of one kernel.
#[inline(always)]
pub(crate) fn dispatch_fused<S, R>(state: S, fused: impl FnOnce(S) -> R, unfused: impl FnOnce(S) -> R) -> R {
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    {
        match pulp::Arch::new() {
            pulp::Arch::V4(simd) => simd.vectorize(
                #[inline(always)]
                move || fused(state),
            ),
            pulp::Arch::V3(simd) => simd.vectorize(
                #[inline(always)]
                move || fused(state),
            ),
            _ => unfused(state),
        }
    }
    #[cfg(target_arch = "aarch64")]
    {
        let _ = unfused;
        pulp::Arch::new().dispatch(
            #[inline(always)]
            move || fused(state),
        )
    }
    #[cfg(not(any(target_arch = "x86", target_arch = "x86_64", target_arch = "aarch64")))]
    {
        let _ = fused;
        unfused(state)
    }
}

/// Whether the fused build runs with 16 vector registers of 256 bits (AVX2, and every path
/// but AVX-512's) rather than AVX-512's 32 of 512 bits. A `[f64; LANES]` then takes two
/// registers, so kernels that keep many lane sums in registers take fewer at a time: as many
/// as AVX-512 holds spill on AVX2, and each spilled sum costs a load and a store per term.
/// Kernels split their tiles so that every sum sees the same operations in the same order, and
/// the bits do not change. Detected once, as [`dispatch_fused`] detects it; then one load.
#[inline(always)]
pub(crate) fn narrow() -> bool {
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    {
        static NARROW: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
        *NARROW.get_or_init(|| !matches!(pulp::Arch::new(), pulp::Arch::V4(_)))
    }
    #[cfg(not(any(target_arch = "x86", target_arch = "x86_64")))]
    {
        true
    }
}

/// f applied lane by lane. A plain loop rather than `std::array::from_fn`: inside the large
/// dispatched kernels LLVM stopped inlining `from_fn`'s machinery, leaving calls in the loops.
#[inline(always)]
pub(crate) fn lanewise(a: Lanes, f: impl Fn(f64) -> f64) -> Lanes {
    let mut r = a;
    for v in &mut r {
        *v = f(*v);
    }
    r
}

/// f applied lane by lane to two arguments.
#[inline(always)]
pub(crate) fn lanewise2(a: Lanes, b: Lanes, f: impl Fn(f64, f64) -> f64) -> Lanes {
    let mut r = a;
    for l in 0..r.len() {
        r[l] = f(a[l], b[l]);
    }
    r
}

/// f applied lane by lane to three arguments.
#[inline(always)]
pub(crate) fn lanewise3(a: Lanes, b: Lanes, c: Lanes, f: impl Fn(f64, f64, f64) -> f64) -> Lanes {
    let mut r = a;
    for l in 0..r.len() {
        r[l] = f(a[l], b[l], c[l]);
    }
    r
}

/// c − a · b per lane: one rounding when `FUSED`, two otherwise.
#[inline(always)]
pub(crate) fn mul_sub<const FUSED: bool>(a: Lanes, b: Lanes, c: Lanes) -> Lanes {
    if FUSED {
        lanewise3(a, b, c, |a, b, c| (-a).mul_add(b, c))
    } else {
        lanewise3(a, b, c, |a, b, c| c - a * b)
    }
}

/// c + a · b per lane: one rounding when `FUSED`, two otherwise.
#[inline(always)]
pub(crate) fn mul_add<const FUSED: bool>(a: Lanes, b: Lanes, c: Lanes) -> Lanes {
    if FUSED {
        lanewise3(a, b, c, |a, b, c| a.mul_add(b, c))
    } else {
        lanewise3(a, b, c, |a, b, c| c + a * b)
    }
}

/// Hints that the cache line at `p` will be read soon, into L2. A prefetch never faults, so `p`
/// may point past any allocation (it is made with `wrapping_add`, never dereferenced). Safe code:
/// pulp's SSE token wraps the intrinsic, and SSE is part of every x86-64 CPU. A no-op elsewhere.
#[inline(always)]
pub(crate) fn prefetch_l2<T>(p: *const T) {
    #[cfg(target_arch = "x86_64")]
    if let Some(sse) = pulp::core_arch::x86::Sse::try_new() {
        sse._mm_prefetch::<{ core::arch::x86_64::_MM_HINT_T1 }>(p.cast());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}
