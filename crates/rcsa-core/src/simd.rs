//! Run-time choice of vector instructions for the lane kernels ([`crate::batch_lu`], the
//! coupling kernel).
//!
//! The kernels are plain loops over `[f64; LANES]` arrays that LLVM vectorises. Compiled for the
//! baseline x86-64 target they get 2-wide SSE2 vectors. [`dispatch`] runs a closure inside pulp's
//! `#[target_feature]` wrapper (AVX2 and FMA when the CPU has them, detected once and cached by
//! std), so every `#[inline(always)]` function the closure reaches is compiled for 4-wide
//! vectors as well. Results are bit-identical on either path: the same IEEE operations run in
//! the same order, and LLVM never contracts a·b + c into an FMA unless fast-math flags allow it,
//! which Rust does not set.

use faer::traits::pulp;

/// Runs `op` with the widest instruction set pulp detects (AVX2 + FMA on x86-64, else the
/// baseline). Only what `op` inlines gets the wider instructions: mark the kernel's functions
/// `#[inline(always)]` and the closure too.
#[inline(always)]
pub(crate) fn dispatch<R>(op: impl FnOnce() -> R) -> R {
    pulp::Arch::new().dispatch(op)
}
