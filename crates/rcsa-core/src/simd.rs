//! Run-time choice of vector instructions for the lane kernels ([`crate::batch_lu`], the
//! coupling kernel), and a safe prefetch hint for them.
//!
//! The kernels are plain loops over `[f64; LANES]` arrays, which the compiler vectorises: 2-wide
//! SSE2 for the baseline x86-64 target. [`dispatch_fused`] runs a closure inside
//! pulp's `#[target_feature]` wrapper (AVX-512 when the CPU has it, else AVX2 and FMA, detected
//! once; `RCSA_ISA` can lower the choice, see [`InstructionSet`]), so every `#[inline(always)]`
//! function the closure reaches is compiled for 8- or 4-wide vectors as well.
//!
//! Kernels that multiply and add come in two builds selected by a `FUSED` const parameter
//! ([`mul_sub`], [`mul_add`]). [`dispatch_fused`] runs the fused build where the CPU has FMA
//! (x86-64-v3 and up, every aarch64) and the unfused build elsewhere, where a fused multiply–add
//! would be a slow library call. Within one build the results are bit-identical whatever the
//! vector width (kernels size their register tiles by [`narrow`] without changing any sum's
//! order): the same IEEE operations run in the same order, `f64::mul_add` rounds once on
//! every path, and Rust never contracts a·b + c into an FMA. The two builds differ in rounding
//! only.

use faer::traits::pulp;

/// One value per line of a batch (see [`crate::batch_lu::LANES`]).
pub(crate) type Lanes = [f64; crate::batch_lu::LANES];

/// The instruction sets rcsa's lane kernels run with, widest first.
///
/// The kernels pick the widest one the CPU has. The environment variable `RCSA_ISA` lowers the
/// choice (`avx512`, `avx2`, `baseline`, or `native`, the default), read once per process, so
/// that one machine can run the tests of every level below its own (`.ci/run` does). A level
/// the CPU lacks falls back to the widest it has: [`instruction_set`] says which runs. Only
/// rcsa's own kernels follow the variable; faer's matrix kernels detect the CPU themselves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum InstructionSet {
    /// SSE2 without fused multiply–add (every x86-64 CPU): the unfused build, 2-wide vectors.
    Baseline,
    /// AVX2 with FMA (x86-64-v3): the fused build, 16 registers of 256 bits.
    Avx2Fma,
    /// AVX-512 (x86-64-v4): the fused build, 32 registers of 512 bits.
    Avx512,
}

impl InstructionSet {
    /// The name `RCSA_ISA` takes for this level.
    pub fn name(self) -> &'static str {
        match self {
            InstructionSet::Baseline => "baseline",
            InstructionSet::Avx2Fma => "avx2",
            InstructionSet::Avx512 => "avx512",
        }
    }

    /// The widest level this CPU has.
    pub fn detected() -> InstructionSet {
        #[cfg(target_arch = "x86_64")]
        {
            if pulp::x86::V4::try_new().is_some() {
                InstructionSet::Avx512
            } else if pulp::x86::V3::try_new().is_some() {
                InstructionSet::Avx2Fma
            } else {
                InstructionSet::Baseline
            }
        }
        #[cfg(target_arch = "aarch64")]
        {
            // NEON with fused multiply–add is part of every aarch64 CPU; 128-bit registers
            // make it a narrow fused level.
            InstructionSet::Avx2Fma
        }
        #[cfg(not(any(target_arch = "x86_64", target_arch = "aarch64")))]
        {
            InstructionSet::Baseline
        }
    }

    /// The level `RCSA_ISA` asks for: `None` when unset, empty or `native`, an error naming the
    /// value when it is none of the names.
    pub fn requested() -> Result<Option<InstructionSet>, crate::CoreError> {
        let Some(value) = std::env::var_os("RCSA_ISA") else {
            return Ok(None);
        };
        let text = value.to_string_lossy();
        match text.trim() {
            "" | "native" => Ok(None),
            "avx512" => Ok(Some(InstructionSet::Avx512)),
            "avx2" => Ok(Some(InstructionSet::Avx2Fma)),
            "baseline" => Ok(Some(InstructionSet::Baseline)),
            other => Err(crate::CoreError::InvalidEnvironment {
                variable: "RCSA_ISA",
                value: other.to_string(),
                expected: "native, avx512, avx2 or baseline",
            }),
        }
    }
}

impl std::fmt::Display for InstructionSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The level the lane kernels run with in this process: the CPU's widest, lowered by `RCSA_ISA`
/// (an unreadable value counts as `native`; callers that read input check
/// [`InstructionSet::requested`] first and report it). Decided once.
pub fn instruction_set() -> InstructionSet {
    static ACTIVE: std::sync::OnceLock<InstructionSet> = std::sync::OnceLock::new();
    *ACTIVE.get_or_init(|| {
        let detected = InstructionSet::detected();
        match InstructionSet::requested() {
            Ok(Some(asked)) => asked.min(detected),
            _ => detected,
        }
    })
}

/// Runs `fused(state)` under the widest instruction set [`instruction_set`] allows when it has
/// fused multiply–add, and `unfused(state)` on the baseline otherwise. The two closures are the
/// `FUSED = true` and `FUSED = false` builds of one kernel.
#[inline(always)]
pub(crate) fn dispatch_fused<S, R>(state: S, fused: impl FnOnce(S) -> R, unfused: impl FnOnce(S) -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        let level = instruction_set();
        if level == InstructionSet::Avx512 {
            if let Some(simd) = pulp::x86::V4::try_new() {
                return simd.vectorize(
                    #[inline(always)]
                    move || fused(state),
                );
            }
        }
        if level >= InstructionSet::Avx2Fma {
            if let Some(simd) = pulp::x86::V3::try_new() {
                return simd.vectorize(
                    #[inline(always)]
                    move || fused(state),
                );
            }
        }
        unfused(state)
    }
    #[cfg(target_arch = "aarch64")]
    {
        let _ = unfused;
        pulp::Arch::new().dispatch(
            #[inline(always)]
            move || fused(state),
        )
    }
    #[cfg(not(any(target_arch = "x86_64", target_arch = "aarch64")))]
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
/// the bits do not change.
#[inline(always)]
pub(crate) fn narrow() -> bool {
    instruction_set() != InstructionSet::Avx512
}

/// f applied lane by lane, as a plain loop (the kernels' rules: docs/performance.md, "How the
/// kernels are written").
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_active_level_is_the_requested_one_where_the_cpu_has_it() {
        let detected = InstructionSet::detected();
        let expected = match InstructionSet::requested().unwrap() {
            Some(asked) => asked.min(detected),
            None => detected,
        };
        assert_eq!(instruction_set(), expected);
        assert_eq!(narrow(), expected != InstructionSet::Avx512);
    }

    #[test]
    fn the_dispatcher_runs_the_unfused_build_exactly_at_the_baseline() {
        let fused = dispatch_fused((), |_| true, |_| false);
        assert_eq!(fused, instruction_set() != InstructionSet::Baseline);
    }
}
