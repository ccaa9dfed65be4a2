//! How this core's arithmetic rate, and the interface kernel's elimination loop, scale with the
//! instruction set: the rates behind docs/performance.md, "Where the 6-DOF time goes".
//!
//! Part 1 measures the core's peak rates with fixed `asm!` loops:
//! - the clock, from a chain of dependent `imul`s (3 cycles each);
//! - the flops per second of 256- and 512-bit multiplies and adds, with and without FMA.
//!
//! Part 2 runs the elimination loop of rcsa-core's `BatchLu::factor` (batch_lu.rs) on one batch
//! of 8 lines, without pivoting and with the data in L1. It is compiled four ways: 256 or 512
//! bits, with or without FMA. Each figure is cycles per complex multiply–add per batch, taken
//! at the measured clock. The loop body is the library's own arithmetic, restated here
//! because the library does not compile an FMA variant.
//!
//! x86-64 only. A row whose instructions the CPU lacks is skipped. Each figure is the median
//! of 5 repetitions.
//!
//! Run: `cargo run --release --manifest-path benches/instruction_sets/Cargo.toml`. It is its
//! own package, outside the rcsa workspace, because it needs unsafe code (`asm!` and calls
//! into `#[target_feature]` functions) and the workspace forbids it. It depends on nothing.

#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::asm;
    use std::time::Instant;

    const LANES: usize = 8;
    type Lanes = [f64; LANES];

    fn median(mut v: Vec<f64>) -> f64 {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    }

    /// Seconds per iteration of `run(iterations)`, median of 5.
    fn seconds_per_iteration(iterations: u64, mut run: impl FnMut(u64)) -> f64 {
        median(
            (0..5)
                .map(|_| {
                    let t = Instant::now();
                    run(iterations);
                    t.elapsed().as_secs_f64() / iterations as f64
                })
                .collect(),
        )
    }

    /// Four dependent `imul`s per iteration.
    fn imul_chain(n: u64) {
        let mut x: u64 = 3;
        // SAFETY: plain register arithmetic.
        unsafe {
            asm!("2:", "imul {x}, {x}", "imul {x}, {x}", "imul {x}, {x}", "imul {x}, {x}",
                 "dec {n}", "jnz 2b", x = inout(reg) x, n = inout(reg) n => _);
        }
        std::hint::black_box(x);
    }

    /// 8 independent 256-bit multiplies and adds per iteration: 32 flops.
    #[target_feature(enable = "avx")]
    unsafe fn ymm_mul_add(n: u64) {
        asm!("vxorpd ymm0, ymm0, ymm0", "2:",
             "vmulpd ymm1, ymm1, ymm0", "vaddpd ymm2, ymm2, ymm0", "vmulpd ymm3, ymm3, ymm0",
             "vaddpd ymm4, ymm4, ymm0", "vmulpd ymm5, ymm5, ymm0", "vaddpd ymm6, ymm6, ymm0",
             "vmulpd ymm7, ymm7, ymm0", "vaddpd ymm8, ymm8, ymm0",
             "dec {n}", "jnz 2b", n = inout(reg) n => _,
             out("ymm0") _, out("ymm1") _, out("ymm2") _, out("ymm3") _, out("ymm4") _,
             out("ymm5") _, out("ymm6") _, out("ymm7") _, out("ymm8") _);
    }

    /// 10 independent 256-bit FMAs per iteration: 80 flops.
    #[target_feature(enable = "avx,fma")]
    unsafe fn ymm_fma(n: u64) {
        asm!("vxorpd ymm0, ymm0, ymm0", "2:",
             "vfmadd231pd ymm1, ymm0, ymm0", "vfmadd231pd ymm2, ymm0, ymm0",
             "vfmadd231pd ymm3, ymm0, ymm0", "vfmadd231pd ymm4, ymm0, ymm0",
             "vfmadd231pd ymm5, ymm0, ymm0", "vfmadd231pd ymm6, ymm0, ymm0",
             "vfmadd231pd ymm7, ymm0, ymm0", "vfmadd231pd ymm8, ymm0, ymm0",
             "vfmadd231pd ymm9, ymm0, ymm0", "vfmadd231pd ymm10, ymm0, ymm0",
             "dec {n}", "jnz 2b", n = inout(reg) n => _,
             out("ymm0") _, out("ymm1") _, out("ymm2") _, out("ymm3") _, out("ymm4") _,
             out("ymm5") _, out("ymm6") _, out("ymm7") _, out("ymm8") _, out("ymm9") _,
             out("ymm10") _);
    }

    /// 8 independent 512-bit multiplies and adds per iteration: 64 flops.
    #[target_feature(enable = "avx512f")]
    unsafe fn zmm_mul_add(n: u64) {
        asm!("vpxorq zmm0, zmm0, zmm0", "2:",
             "vmulpd zmm1, zmm1, zmm0", "vaddpd zmm2, zmm2, zmm0", "vmulpd zmm3, zmm3, zmm0",
             "vaddpd zmm4, zmm4, zmm0", "vmulpd zmm5, zmm5, zmm0", "vaddpd zmm6, zmm6, zmm0",
             "vmulpd zmm7, zmm7, zmm0", "vaddpd zmm8, zmm8, zmm0",
             "dec {n}", "jnz 2b", n = inout(reg) n => _,
             out("zmm0") _, out("zmm1") _, out("zmm2") _, out("zmm3") _, out("zmm4") _,
             out("zmm5") _, out("zmm6") _, out("zmm7") _, out("zmm8") _);
    }

    /// 10 independent 512-bit FMAs per iteration: 160 flops.
    #[target_feature(enable = "avx512f")]
    unsafe fn zmm_fma(n: u64) {
        asm!("vpxorq zmm0, zmm0, zmm0", "2:",
             "vfmadd231pd zmm1, zmm0, zmm0", "vfmadd231pd zmm2, zmm0, zmm0",
             "vfmadd231pd zmm3, zmm0, zmm0", "vfmadd231pd zmm4, zmm0, zmm0",
             "vfmadd231pd zmm5, zmm0, zmm0", "vfmadd231pd zmm6, zmm0, zmm0",
             "vfmadd231pd zmm7, zmm0, zmm0", "vfmadd231pd zmm8, zmm0, zmm0",
             "vfmadd231pd zmm9, zmm0, zmm0", "vfmadd231pd zmm10, zmm0, zmm0",
             "dec {n}", "jnz 2b", n = inout(reg) n => _,
             out("zmm0") _, out("zmm1") _, out("zmm2") _, out("zmm3") _, out("zmm4") _,
             out("zmm5") _, out("zmm6") _, out("zmm7") _, out("zmm8") _, out("zmm9") _,
             out("zmm10") _);
    }

    /// z − a · x per lane, complex; fused (two FMAs per part) when `FUSED`.
    #[inline(always)]
    fn cmul_sub<const FUSED: bool>(zr: Lanes, zi: Lanes, ar: Lanes, ai: Lanes, xr: Lanes, xi: Lanes) -> (Lanes, Lanes) {
        if FUSED {
            (
                std::array::from_fn(|l| (-ar[l]).mul_add(xr[l], ai[l].mul_add(xi[l], zr[l]))),
                std::array::from_fn(|l| (-ar[l]).mul_add(xi[l], (-ai[l]).mul_add(xr[l], zi[l]))),
            )
        } else {
            (
                std::array::from_fn(|l| zr[l] - (ar[l] * xr[l] - ai[l] * xi[l])),
                std::array::from_fn(|l| zi[l] - (ar[l] * xi[l] + ai[l] * xr[l])),
            )
        }
    }

    /// The library's right-looking elimination (row-major lanes, split parts), without its
    /// pivoting and without its skip of rows that are zero in every lane.
    #[inline(always)]
    fn eliminate<const FUSED: bool>(re: &mut [Lanes], im: &mut [Lanes], n: usize) {
        for k in 0..n {
            let (pr, pi) = (re[k * n + k], im[k * n + k]);
            let d: Lanes = std::array::from_fn(|l| pr[l] * pr[l] + pi[l] * pi[l]);
            let (ir, ii): (Lanes, Lanes) = (
                std::array::from_fn(|l| pr[l] / d[l]),
                std::array::from_fn(|l| -pi[l] / d[l]),
            );
            let (top_re, rest_re) = re.split_at_mut((k + 1) * n);
            let (top_im, rest_im) = im.split_at_mut((k + 1) * n);
            let (prow_re, prow_im) = (&top_re[k * n..], &top_im[k * n..]);
            for (row_re, row_im) in rest_re.chunks_exact_mut(n).zip(rest_im.chunks_exact_mut(n)) {
                let (ar, ai) = (row_re[k], row_im[k]);
                let (lr, li): (Lanes, Lanes) = (
                    std::array::from_fn(|l| ar[l] * ir[l] - ai[l] * ii[l]),
                    std::array::from_fn(|l| ar[l] * ii[l] + ai[l] * ir[l]),
                );
                row_re[k] = lr;
                row_im[k] = li;
                let tail = row_re[k + 1..].iter_mut().zip(&mut row_im[k + 1..]);
                for ((zr, zi), (ur, ui)) in tail.zip(prow_re[k + 1..n].iter().zip(&prow_im[k + 1..n])) {
                    (*zr, *zi) = cmul_sub::<FUSED>(*zr, *zi, lr, li, *ur, *ui);
                }
            }
        }
    }

    #[target_feature(enable = "avx2")]
    unsafe fn eliminate_avx2(re: &mut [Lanes], im: &mut [Lanes], n: usize) {
        eliminate::<false>(re, im, n)
    }
    #[target_feature(enable = "avx2,fma")]
    unsafe fn eliminate_avx2_fma(re: &mut [Lanes], im: &mut [Lanes], n: usize) {
        eliminate::<true>(re, im, n)
    }
    #[target_feature(enable = "avx512f")]
    unsafe fn eliminate_avx512(re: &mut [Lanes], im: &mut [Lanes], n: usize) {
        eliminate::<false>(re, im, n)
    }
    #[target_feature(enable = "avx512f,fma")]
    unsafe fn eliminate_avx512_fma(re: &mut [Lanes], im: &mut [Lanes], n: usize) {
        eliminate::<true>(re, im, n)
    }

    type Kernel = unsafe fn(&mut [Lanes], &mut [Lanes], usize);

    pub fn main() {
        let avx2 = is_x86_feature_detected!("avx2");
        let fma = is_x86_feature_detected!("fma");
        let avx512 = is_x86_feature_detected!("avx512f");

        let iterations = 50_000_000;
        let ghz = 4.0 / seconds_per_iteration(iterations, imul_chain) * 3.0 / 1e9;
        println!("clock (3-cycle imul chain): {ghz:.2} GHz");
        // SAFETY (all rows): each function's instructions are present, as just detected.
        type Rate = (&'static str, bool, f64, fn(u64));
        let rates: [Rate; 4] = [
            ("256-bit multiplies and adds", avx2, 32.0, |n| unsafe { ymm_mul_add(n) }),
            ("256-bit FMA", avx2 && fma, 80.0, |n| unsafe { ymm_fma(n) }),
            ("512-bit multiplies and adds", avx512, 64.0, |n| unsafe {
                zmm_mul_add(n)
            }),
            ("512-bit FMA", avx512, 160.0, |n| unsafe { zmm_fma(n) }),
        ];
        for (name, present, flops, run) in rates {
            if present {
                let s = seconds_per_iteration(iterations, run);
                println!("{name:30} {:6.1} GFLOP/s", flops / s / 1e9);
            } else {
                println!("{name:30} skipped: not on this CPU");
            }
        }

        println!("\nelimination, cycles per complex multiply-add per batch of {LANES} lines:");
        let kernels: [(&str, bool, Kernel); 4] = [
            ("256-bit", avx2, eliminate_avx2),
            ("256-bit, FMA", avx2 && fma, eliminate_avx2_fma),
            ("512-bit", avx512, eliminate_avx512),
            ("512-bit, FMA", avx512, eliminate_avx512_fma),
        ];
        for n in [8, 20] {
            // A diagonally dominant system, alike in every lane, so no pivoting is needed.
            let mut seed = 3u64;
            let mut next = || {
                seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
            };
            let base_re: Vec<Lanes> = (0..n * n)
                .map(|k| [next() + if k % (n + 1) == 0 { 5.0 } else { 0.0 }; LANES])
                .collect();
            let base_im: Vec<Lanes> = (0..n * n).map(|_| [next(); LANES]).collect();
            let macs: usize = (0..n).map(|k| (n - k - 1) * (n - k - 1)).sum();
            let reps = 20_000;
            // The library's buffers are `Vec<[f64; 8]>`, 16-byte aligned by the allocator, so
            // most 256- and 512-bit accesses split a cache line; 64-byte aligned buffers show
            // what that costs.
            for (alignment, skew) in [("64-byte aligned", 0), ("16 bytes off", 2)] {
                let mut re_store = LaneBuffer::new(n * n, skew);
                let mut im_store = LaneBuffer::new(n * n, skew);
                let copy = seconds_per_iteration(reps, |r| {
                    for _ in 0..r {
                        re_store.lanes().copy_from_slice(&base_re);
                        im_store.lanes().copy_from_slice(&base_im);
                        std::hint::black_box((&re_store, &im_store));
                    }
                });
                for (name, present, kernel) in kernels {
                    if !present {
                        println!("  n = {n:2}, {alignment}, {name:14} skipped: not on this CPU");
                        continue;
                    }
                    let s = seconds_per_iteration(reps, |r| {
                        for _ in 0..r {
                            let (re, im) = (re_store.lanes(), im_store.lanes());
                            re.copy_from_slice(&base_re);
                            im.copy_from_slice(&base_im);
                            // SAFETY: the kernel's instructions are present, as detected above.
                            unsafe { kernel(std::hint::black_box(re), im, n) };
                        }
                    });
                    println!(
                        "  n = {n:2}, {alignment}, {name:14} {:5.1} cycles",
                        (s - copy).max(0.0) * ghz * 1e9 / macs as f64
                    );
                }
            }
        }
    }

    /// Lane arrays at a chosen offset from a 64-byte boundary: `skew` doubles past it.
    struct LaneBuffer {
        store: Vec<f64>,
        start: usize,
        len: usize,
    }

    impl LaneBuffer {
        fn new(len: usize, skew: usize) -> Self {
            let store = vec![0.0; LANES * (len + 1) + skew];
            let misalignment = (store.as_ptr() as usize % 64) / 8;
            let start = (LANES - misalignment) % LANES + skew;
            Self { store, start, len }
        }

        fn lanes(&mut self) -> &mut [Lanes] {
            let span = &mut self.store[self.start..self.start + LANES * self.len];
            span.as_chunks_mut::<LANES>().0
        }
    }
}

fn main() {
    #[cfg(target_arch = "x86_64")]
    x86::main();
    #[cfg(not(target_arch = "x86_64"))]
    println!("instruction_sets: x86-64 only; nothing to measure here");
}
