//! Batched small dense complex LU (partial pivoting) with a Hager–Higham estimate of each
//! system's reciprocal 1-norm condition number: the per-frequency interface solve.
//!
//! Interface systems are tiny (3–6 DOFs per pair, a few pairs) and solved once per frequency
//! line, thousands of times per position. Solved one at a time they are latency-bound scalar
//! complex arithmetic (about 2 µs per 8 × 8 line with the condition estimate). Here [`LANES`]
//! lines of the same size are stored split into real and imaginary parts, lane-minor, so every
//! step of the elimination, the substitutions and the estimator is a vector operation across
//! lines. Pivoting stays per lane: the pivot search compares all lanes at once, and rows swap
//! whole when every lane picks the same pivot (neighbouring lines nearly always do), lane by
//! lane otherwise. Each lane gets exactly the factors and estimate the one-line algorithm would
//! give it. The public entry points run under run-time dispatch (AVX2 where the CPU has it).

/// Number of systems factored together: one AVX-512 register of f64 (two AVX2 registers).
pub const LANES: usize = 8;

/// One value per lane.
type Lanes = [f64; LANES];

const ZERO: Lanes = [0.0; LANES];

/// Factorisation buffers for [`LANES`] systems of one size, allocated once, reused per batch.
#[derive(Debug, Clone)]
pub struct BatchLu {
    n: usize,
    /// Row-major matrices (entry i·n + j), overwritten by L (unit lower) and U.
    re: Vec<Lanes>,
    im: Vec<Lanes>,
    /// Row permutation per lane: row i of lane l's factors is row `perm[i][l]` of its matrix.
    perm: Vec<[usize; LANES]>,
    /// Whether every lane has the same permutation (then gathers move whole lanes).
    perm_uniform: bool,
    /// Reciprocals of U's diagonal: divisions dominate tiny solves otherwise.
    inv_re: Vec<Lanes>,
    inv_im: Vec<Lanes>,
    /// Estimator probe and scratch vectors.
    x_re: Vec<Lanes>,
    x_im: Vec<Lanes>,
    t_re: Vec<Lanes>,
    t_im: Vec<Lanes>,
}

impl BatchLu {
    /// Buffers for `n × n` systems.
    pub fn new(n: usize) -> Self {
        let v = || vec![ZERO; n];
        Self {
            n,
            re: vec![ZERO; n * n],
            im: vec![ZERO; n * n],
            perm: vec![[0; LANES]; n],
            perm_uniform: true,
            inv_re: v(),
            inv_im: v(),
            x_re: v(),
            x_im: v(),
            t_re: v(),
            t_im: v(),
        }
    }

    /// The system size n.
    pub fn size(&self) -> usize {
        self.n
    }

    /// Sets entry (i, j) of lane `lane`'s matrix (before [`BatchLu::factor`]).
    #[inline]
    pub fn set(&mut self, lane: usize, i: usize, j: usize, z: crate::c64) {
        self.re[i * self.n + j][lane] = z.re;
        self.im[i * self.n + j][lane] = z.im;
    }

    /// Sets entry (i, j) of every lane at once.
    pub fn set_lanes(&mut self, i: usize, j: usize, re: [f64; LANES], im: [f64; LANES]) {
        self.re[i * self.n + j] = re;
        self.im[i * self.n + j] = im;
    }

    /// Makes lane `lane` the identity: unused lanes of a partial batch stay finite and cheap.
    pub fn set_identity(&mut self, lane: usize) {
        for i in 0..self.n {
            for j in 0..self.n {
                self.re[i * self.n + j][lane] = if i == j { 1.0 } else { 0.0 };
                self.im[i * self.n + j][lane] = 0.0;
            }
        }
    }

    /// Factors every lane in place and returns each lane's reciprocal condition estimate
    /// 1 / (‖A‖₁ ‖A⁻¹‖₁): 0 when singular or not finite, 1 for n = 0.
    pub fn factor(&mut self) -> [f64; LANES] {
        crate::simd::dispatch(
            #[inline(always)]
            || self.factor_inline(),
        )
    }

    /// [`BatchLu::factor`]'s body, inlined into callers' dispatched kernels.
    #[inline(always)]
    pub(crate) fn factor_inline(&mut self) -> [f64; LANES] {
        let n = self.n;
        if n == 0 {
            return [1.0; LANES];
        }
        // Column sums accumulated row by row (contiguous reads; same order of additions).
        let col = &mut self.t_re;
        col.fill(ZERO);
        for (row_re, row_im) in self.re.chunks_exact(n).zip(self.im.chunks_exact(n)) {
            for ((c, r), m) in col.iter_mut().zip(row_re).zip(row_im) {
                *c = add(*c, modulus(*r, *m));
            }
        }
        let mut norm_a = ZERO;
        for c in col.iter() {
            for l in 0..LANES {
                norm_a[l] = norm_a[l].max(c[l]);
            }
        }
        for (i, p) in self.perm.iter_mut().enumerate() {
            *p = [i; LANES];
        }
        let mut singular = [false; LANES];
        for k in 0..n {
            self.pivot(k, &mut singular);
            let (pr, pi) = (self.re[k * n + k], self.im[k * n + k]);
            let (mut ir, mut ii) = (ZERO, ZERO);
            for l in 0..LANES {
                // A zero pivot gives inf/NaN confined to its own lane, which is flagged singular.
                let d = pr[l] * pr[l] + pi[l] * pi[l];
                ir[l] = pr[l] / d;
                ii[l] = -pi[l] / d;
            }
            self.inv_re[k] = ir;
            self.inv_im[k] = ii;
            let (top_re, rest_re) = self.re.split_at_mut((k + 1) * n);
            let (top_im, rest_im) = self.im.split_at_mut((k + 1) * n);
            let (prow_re, prow_im) = (&top_re[k * n..], &top_im[k * n..]);
            for (row_re, row_im) in rest_re.chunks_exact_mut(n).zip(rest_im.chunks_exact_mut(n)) {
                let (ar, ai) = (row_re[k], row_im[k]);
                if ar == ZERO && ai == ZERO {
                    continue; // structurally zero in every lane: keeps block-sparse Z cheap
                }
                let (lr, li) = cmul(ar, ai, ir, ii);
                row_re[k] = lr;
                row_im[k] = li;
                let tail = row_re[k + 1..].iter_mut().zip(&mut row_im[k + 1..]);
                for ((zr, zi), (ur, ui)) in tail.zip(prow_re[k + 1..n].iter().zip(&prow_im[k + 1..n])) {
                    (*zr, *zi) = cmul_sub(*zr, *zi, lr, li, *ur, *ui);
                }
            }
        }
        // 0 · x is ±0 for finite x and NaN for ±inf or NaN, so one sum flags a lane (vectorises,
        // unlike `is_finite` per entry).
        let mut spread = ZERO;
        for (r, m) in self.re.iter().zip(&self.im) {
            for l in 0..LANES {
                spread[l] += 0.0 * r[l] + 0.0 * m[l];
            }
        }
        let finite = spread.map(|v| v == 0.0);
        self.perm_uniform = self.perm.iter().all(|p| p.iter().all(|&q| q == p[0]));
        let inv_norm = self.inverse_norm1_estimate();
        let mut rcond = [0.0; LANES];
        for l in 0..LANES {
            let ok = !singular[l] && finite[l] && norm_a[l].is_finite() && norm_a[l] > 0.0;
            if ok && inv_norm[l].is_finite() && inv_norm[l] > 0.0 {
                rcond[l] = 1.0 / (norm_a[l] * inv_norm[l]);
            }
        }
        rcond
    }

    /// Per lane: moves the largest remaining entry of column k onto the diagonal (the first
    /// largest, as a scalar search would pick).
    #[inline(always)]
    fn pivot(&mut self, k: usize, singular: &mut [bool; LANES]) {
        let n = self.n;
        let mag = |i: usize| norm_sqr(self.re[i * n + k], self.im[i * n + k]);
        let (mut best, mut row) = (mag(k), [k as f64; LANES]);
        for i in k + 1..n {
            (best, row) = first_max(best, row, mag(i), i as f64);
        }
        let piv: [usize; LANES] = row.map(|r| r as usize);
        for l in 0..LANES {
            // `!(best > 0)` also catches NaN.
            if !(best[l] > 0.0) {
                singular[l] = true;
            }
        }
        let p = piv[0];
        if piv.iter().all(|&q| q == p) {
            // Neighbouring lines nearly always pivot alike: swap whole rows of lanes.
            if p != k {
                let (top_re, rest_re) = self.re.split_at_mut(p * n);
                top_re[k * n..(k + 1) * n].swap_with_slice(&mut rest_re[..n]);
                let (top_im, rest_im) = self.im.split_at_mut(p * n);
                top_im[k * n..(k + 1) * n].swap_with_slice(&mut rest_im[..n]);
                self.perm.swap(k, p);
            }
            return;
        }
        for (l, &p) in piv.iter().enumerate() {
            if p != k {
                for j in 0..n {
                    let (a, b) = (k * n + j, p * n + j);
                    let t = self.re[a][l];
                    self.re[a][l] = self.re[b][l];
                    self.re[b][l] = t;
                    let t = self.im[a][l];
                    self.im[a][l] = self.im[b][l];
                    self.im[b][l] = t;
                }
                let t = self.perm[k][l];
                self.perm[k][l] = self.perm[p][l];
                self.perm[p][l] = t;
            }
        }
    }

    /// Solves A X = B in place for every lane, with B row-major `n × k` (entry i·k + c),
    /// split into real and imaginary parts.
    pub fn solve_in_place(&mut self, rhs_re: &mut [Lanes], rhs_im: &mut [Lanes], k: usize) {
        crate::simd::dispatch(
            #[inline(always)]
            || self.solve_in_place_inline(rhs_re, rhs_im, k),
        )
    }

    /// [`BatchLu::solve_in_place`]'s body, inlined into callers' dispatched kernels.
    #[inline(always)]
    pub(crate) fn solve_in_place_inline(&mut self, rhs_re: &mut [Lanes], rhs_im: &mut [Lanes], k: usize) {
        let n = self.n;
        debug_assert!(rhs_re.len() == n * k && rhs_im.len() == n * k);
        for c in 0..k {
            for i in 0..n {
                if self.perm_uniform {
                    let src = self.perm[i][0] * k + c;
                    self.x_re[i] = rhs_re[src];
                    self.x_im[i] = rhs_im[src];
                    continue;
                }
                for l in 0..LANES {
                    let src = self.perm[i][l] * k + c;
                    self.x_re[i][l] = rhs_re[src][l];
                    self.x_im[i][l] = rhs_im[src][l];
                }
            }
            self.substitute();
            for i in 0..n {
                rhs_re[i * k + c] = self.x_re[i];
                rhs_im[i * k + c] = self.x_im[i];
            }
        }
    }

    /// x ← U⁻¹ L⁻¹ x for an already permuted x.
    #[inline(always)]
    fn substitute(&mut self) {
        let n = self.n;
        let (xr, xi) = (&mut self.x_re[..n], &mut self.x_im[..n]);
        let rows = self.re.chunks_exact(n).zip(self.im.chunks_exact(n));
        for (i, (row_re, row_im)) in rows.clone().enumerate() {
            let (mut sr, mut si) = (xr[i], xi[i]);
            let l = row_re[..i].iter().zip(&row_im[..i]);
            for ((ar, ai), (x_r, x_i)) in l.zip(xr[..i].iter().zip(&xi[..i])) {
                (sr, si) = cmul_sub(sr, si, *ar, *ai, *x_r, *x_i);
            }
            xr[i] = sr;
            xi[i] = si;
        }
        let inv = self.inv_re.iter().zip(&self.inv_im);
        for (i, ((row_re, row_im), (dr, di))) in rows.zip(inv).enumerate().rev() {
            let (mut sr, mut si) = (xr[i], xi[i]);
            let u = row_re[i + 1..].iter().zip(&row_im[i + 1..]);
            for ((ar, ai), (x_r, x_i)) in u.zip(xr[i + 1..].iter().zip(&xi[i + 1..])) {
                (sr, si) = cmul_sub(sr, si, *ar, *ai, *x_r, *x_i);
            }
            (xr[i], xi[i]) = cmul(sr, si, *dr, *di);
        }
    }

    /// x ← A⁻ᴴ x, with P A = L U so Aᴴ = Uᴴ Lᴴ P (then P x = Lᴴ⁻¹ Uᴴ⁻¹ b).
    #[inline(always)]
    fn solve_adjoint(&mut self) {
        let n = self.n;
        let (xr, xi) = (&mut self.x_re[..n], &mut self.x_im[..n]);
        for i in 0..n {
            let (mut sr, mut si) = (xr[i], xi[i]);
            for k in 0..i {
                (sr, si) = cconj_mul_sub(sr, si, self.re[k * n + i], self.im[k * n + i], xr[k], xi[k]);
            }
            let (ir, ii) = (self.inv_re[i], self.inv_im[i]);
            (xr[i], xi[i]) = cmul(sr, si, ir, ii.map(|v| -v));
        }
        for i in (0..n).rev() {
            let (mut sr, mut si) = (xr[i], xi[i]);
            for k in i + 1..n {
                (sr, si) = cconj_mul_sub(sr, si, self.re[k * n + i], self.im[k * n + i], xr[k], xi[k]);
            }
            xr[i] = sr;
            xi[i] = si;
        }
        // Undo the row permutation: A⁻ᴴ x = Pᵀ z, i.e. entry perm[i] takes z_i.
        self.t_re.copy_from_slice(xr);
        self.t_im.copy_from_slice(xi);
        for i in 0..n {
            if self.perm_uniform {
                let dst = self.perm[i][0];
                xr[dst] = self.t_re[i];
                xi[dst] = self.t_im[i];
                continue;
            }
            for l in 0..LANES {
                let dst = self.perm[i][l];
                xr[dst][l] = self.t_re[i][l];
                xi[dst][l] = self.t_im[i][l];
            }
        }
    }

    /// x ← A⁻¹ x.
    #[inline(always)]
    fn solve_probe(&mut self) {
        for i in 0..self.n {
            if self.perm_uniform {
                let src = self.perm[i][0];
                self.t_re[i] = self.x_re[src];
                self.t_im[i] = self.x_im[src];
                continue;
            }
            for l in 0..LANES {
                let src = self.perm[i][l];
                self.t_re[i][l] = self.x_re[src][l];
                self.t_im[i][l] = self.x_im[src][l];
            }
        }
        self.x_re.copy_from_slice(&self.t_re);
        self.x_im.copy_from_slice(&self.t_im);
        self.substitute();
    }

    /// Hager (1984) / Higham (1988) 1-norm estimator of A⁻¹ using solves with A and Aᴴ, run on
    /// all lanes at once; a lane that has converged keeps its estimate while the others go on.
    #[inline(always)]
    fn inverse_norm1_estimate(&mut self) -> Lanes {
        let n = self.n;
        for (r, m) in self.x_re.iter_mut().zip(self.x_im.iter_mut()) {
            *r = [1.0 / n as f64; LANES];
            *m = ZERO;
        }
        let mut estimate = ZERO;
        let mut last_j = [-1.0; LANES];
        let mut active = [true; LANES];
        for _ in 0..5 {
            if !active.iter().any(|&a| a) {
                break;
            }
            self.solve_probe();
            let mut y_norm = ZERO;
            for (r, m) in self.x_re.iter().zip(&self.x_im) {
                y_norm = add(y_norm, modulus(*r, *m));
            }
            for l in 0..LANES {
                if active[l] {
                    if y_norm[l] <= estimate[l] {
                        active[l] = false;
                    } else {
                        estimate[l] = y_norm[l];
                    }
                }
            }
            for (r, m) in self.x_re.iter_mut().zip(self.x_im.iter_mut()) {
                (*r, *m) = sign(*r, *m);
            }
            self.solve_adjoint();
            // Per lane: the first entry of largest modulus, as a scalar search would pick.
            let (mut zmax, mut j) = ([-1.0; LANES], ZERO);
            for (i, (r, m)) in self.x_re.iter().zip(&self.x_im).enumerate() {
                (zmax, j) = first_max(zmax, j, norm_sqr(*r, *m), i as f64);
            }
            for l in 0..LANES {
                if active[l] && j[l] == last_j[l] {
                    active[l] = false;
                }
                last_j[l] = j[l];
            }
            for (i, (r, m)) in self.x_re.iter_mut().zip(self.x_im.iter_mut()).enumerate() {
                let at = i as f64;
                *r = std::array::from_fn(|l| if j[l] == at { 1.0 } else { 0.0 });
                *m = ZERO;
            }
        }
        estimate
    }
}

// Lane-wise kernels take and return arrays by value: LLVM vectorises these reliably, whereas
// `+=` through two `&mut` lanes of split slices stayed scalar (it cannot prove they do not alias).

/// a + b per lane.
#[inline(always)]
fn add(a: Lanes, b: Lanes) -> Lanes {
    std::array::from_fn(|l| a[l] + b[l])
}

/// |z|² per lane.
#[inline(always)]
fn norm_sqr(zr: Lanes, zi: Lanes) -> Lanes {
    std::array::from_fn(|l| zr[l] * zr[l] + zi[l] * zi[l])
}

/// |z| per lane.
#[inline(always)]
fn modulus(zr: Lanes, zi: Lanes) -> Lanes {
    norm_sqr(zr, zi).map(f64::sqrt)
}

/// One step of a per-lane search for the first largest value: the running maximum and its
/// index (kept as f64 so that the selects vectorise) after looking at `v`, found at `at`.
#[inline(always)]
fn first_max(best: Lanes, best_at: Lanes, v: Lanes, at: f64) -> (Lanes, Lanes) {
    (
        std::array::from_fn(|l| if v[l] > best[l] { v[l] } else { best[l] }),
        std::array::from_fn(|l| if v[l] > best[l] { at } else { best_at[l] }),
    )
}

/// z / |z| per lane, and 1 where z = 0 (the estimator's sign vector).
#[inline(always)]
fn sign(zr: Lanes, zi: Lanes) -> (Lanes, Lanes) {
    let a = modulus(zr, zi);
    (
        std::array::from_fn(|l| if a[l] > 0.0 { zr[l] / a[l] } else { 1.0 }),
        std::array::from_fn(|l| if a[l] > 0.0 { zi[l] / a[l] } else { 0.0 }),
    )
}

/// z − a · x per lane, complex.
#[inline(always)]
fn cmul_sub(zr: Lanes, zi: Lanes, ar: Lanes, ai: Lanes, xr: Lanes, xi: Lanes) -> (Lanes, Lanes) {
    let (mut rr, mut ri) = (ZERO, ZERO);
    for l in 0..LANES {
        rr[l] = zr[l] - (ar[l] * xr[l] - ai[l] * xi[l]);
        ri[l] = zi[l] - (ar[l] * xi[l] + ai[l] * xr[l]);
    }
    (rr, ri)
}

/// z − conj(a) · x per lane.
#[inline(always)]
fn cconj_mul_sub(zr: Lanes, zi: Lanes, ar: Lanes, ai: Lanes, xr: Lanes, xi: Lanes) -> (Lanes, Lanes) {
    let (mut rr, mut ri) = (ZERO, ZERO);
    for l in 0..LANES {
        rr[l] = zr[l] - (ar[l] * xr[l] + ai[l] * xi[l]);
        ri[l] = zi[l] - (ar[l] * xi[l] - ai[l] * xr[l]);
    }
    (rr, ri)
}

/// a · b per lane, complex.
#[inline(always)]
fn cmul(ar: Lanes, ai: Lanes, br: Lanes, bi: Lanes) -> (Lanes, Lanes) {
    let (mut rr, mut ri) = (ZERO, ZERO);
    for l in 0..LANES {
        rr[l] = ar[l] * br[l] - ai[l] * bi[l];
        ri[l] = ar[l] * bi[l] + ai[l] * br[l];
    }
    (rr, ri)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::c64;
    use faer::Mat;

    /// A different well-conditioned matrix per lane, so lane mix-ups show.
    fn test_matrix(n: usize, lane: usize) -> Mat<c64> {
        Mat::<c64>::from_fn(n, n, |i, j| {
            c64::new(
                if i == j {
                    4.0 + lane as f64
                } else {
                    1.0 / (1.0 + i as f64 + j as f64 + lane as f64)
                },
                0.3 * (i as f64 - j as f64) * (1.0 + 0.1 * lane as f64),
            )
        })
    }

    /// Deterministic pseudo-random numbers in [−0.5, 0.5).
    fn uniform(seed: &mut u64) -> f64 {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }

    fn load(lu: &mut BatchLu, lane: usize, a: &Mat<c64>) {
        for i in 0..a.nrows() {
            for j in 0..a.ncols() {
                lu.set(lane, i, j, a[(i, j)]);
            }
        }
    }

    fn norm1(m: &Mat<c64>) -> f64 {
        (0..m.ncols())
            .map(|j| (0..m.nrows()).map(|i| m[(i, j)].norm()).sum::<f64>())
            .fold(0.0, f64::max)
    }

    #[test]
    fn solves_and_estimates_condition_per_lane() {
        use faer::linalg::solvers::DenseSolveCore;
        for n in [1, 2, 4, 9] {
            let mats: Vec<Mat<c64>> = (0..LANES).map(|l| test_matrix(n, l)).collect();
            let mut lu = BatchLu::new(n);
            for (l, a) in mats.iter().enumerate() {
                load(&mut lu, l, a);
            }
            let rcond = lu.factor();
            let x_true = Mat::<c64>::from_fn(n, 2, |i, j| c64::new(i as f64 + 1.0, j as f64 - 0.5));
            let (mut br, mut bi) = (vec![ZERO; n * 2], vec![ZERO; n * 2]);
            for (l, a) in mats.iter().enumerate() {
                let b = a * &x_true;
                for i in 0..n {
                    for c in 0..2 {
                        br[i * 2 + c][l] = b[(i, c)].re;
                        bi[i * 2 + c][l] = b[(i, c)].im;
                    }
                }
            }
            lu.solve_in_place(&mut br, &mut bi, 2);
            for (l, a) in mats.iter().enumerate() {
                for i in 0..n {
                    for c in 0..2 {
                        let x = c64::new(br[i * 2 + c][l], bi[i * 2 + c][l]);
                        assert!((x - x_true[(i, c)]).norm() < 1e-13, "n={n} lane {l}");
                    }
                }
                // True 1-norm condition from an explicit inverse (test only).
                let exact = 1.0 / (norm1(a) * norm1(&a.partial_piv_lu().inverse()));
                // The estimator never overestimates ‖A⁻¹‖ and is rarely off by more than a few ×.
                assert!(
                    rcond[l] >= exact * 0.999 && rcond[l] <= exact * 10.0,
                    "n={n} lane {l}: {} vs {exact}",
                    rcond[l]
                );
            }
        }
    }

    /// Bits of a lane's results, with every NaN alike (its payload is not a result).
    fn bits(v: f64) -> u64 {
        if v.is_nan() {
            f64::NAN.to_bits()
        } else {
            v.to_bits()
        }
    }

    #[test]
    fn each_lane_gets_what_it_would_get_alone() {
        // Random dense matrices pivot differently per lane (the per-lane row swaps); each one
        // factored alone in all lanes pivots alike (the whole-row swaps). Both must give the
        // same bits, also for a singular lane and a NaN lane.
        let n = 7;
        let mut seed = 0x5eed_u64;
        let mut rnd = || uniform(&mut seed);
        let mut mats: Vec<Mat<c64>> = (0..LANES)
            .map(|_| Mat::<c64>::from_fn(n, n, |_, _| c64::new(rnd(), rnd())))
            .collect();
        for i in 0..n {
            mats[3][(i, 2)] = c64::new(0.0, 0.0);
        }
        mats[5][(4, 6)] = c64::new(f64::NAN, 0.0);
        let rhs = Mat::<c64>::from_fn(n, 2, |i, j| c64::new(1.0 + i as f64, j as f64 - 0.5));
        let run = |lanes: &[&Mat<c64>]| {
            let mut lu = BatchLu::new(n);
            for (l, a) in lanes.iter().enumerate() {
                load(&mut lu, l, a);
            }
            let rcond = lu.factor();
            let (mut br, mut bi) = (vec![ZERO; n * 2], vec![ZERO; n * 2]);
            for i in 0..n {
                for c in 0..2 {
                    br[i * 2 + c] = [rhs[(i, c)].re; LANES];
                    bi[i * 2 + c] = [rhs[(i, c)].im; LANES];
                }
            }
            lu.solve_in_place(&mut br, &mut bi, 2);
            let uniform = lu.perm.iter().all(|p| p.iter().all(|&q| q == p[0]));
            (rcond, br, bi, uniform)
        };
        let (rcond, br, bi, uniform) = run(&mats.iter().collect::<Vec<_>>());
        assert!(!uniform, "the batch should pivot differently per lane");
        assert_eq!(rcond[3], 0.0);
        assert_eq!(rcond[5], 0.0);
        for (l, a) in mats.iter().enumerate() {
            let (rc_alone, br_alone, bi_alone, uniform) = run(&[a; LANES]);
            assert!(uniform);
            assert_eq!(bits(rcond[l]), bits(rc_alone[0]), "rcond of lane {l}");
            if rcond[l] == 0.0 {
                // A singular lane's solution is undefined: whether NaN from its zero pivot
                // spreads depends on the other lanes (rows zero in every lane are skipped).
                continue;
            }
            for e in 0..n * 2 {
                assert_eq!(bits(br[e][l]), bits(br_alone[e][0]), "lane {l}, entry {e} (re)");
                assert_eq!(bits(bi[e][l]), bits(bi_alone[e][0]), "lane {l}, entry {e} (im)");
            }
        }
    }

    #[test]
    fn adjoint_solve_inverts_the_conjugate_transpose() {
        use faer::linalg::solvers::Solve;
        let n = 6;
        let mut seed = 11_u64;
        let mut rnd = || uniform(&mut seed);
        let mats: Vec<Mat<c64>> = (0..LANES)
            .map(|_| Mat::<c64>::from_fn(n, n, |_, _| c64::new(rnd(), rnd())))
            .collect();
        let b = Mat::<c64>::from_fn(n, 1, |i, _| c64::new(i as f64 - 2.0, 0.5 * i as f64));
        // Uniform and per-lane permutations both: all lanes alike, then all different.
        for lanes in [vec![&mats[0]; LANES], mats.iter().collect()] {
            let mut lu = BatchLu::new(n);
            for (l, a) in lanes.iter().enumerate() {
                load(&mut lu, l, a);
            }
            lu.factor();
            for i in 0..n {
                lu.x_re[i] = [b[(i, 0)].re; LANES];
                lu.x_im[i] = [b[(i, 0)].im; LANES];
            }
            lu.solve_adjoint();
            for (l, a) in lanes.iter().enumerate() {
                let x = a.adjoint().partial_piv_lu().solve(&b);
                for i in 0..n {
                    let got = c64::new(lu.x_re[i][l], lu.x_im[i][l]);
                    assert!((got - x[(i, 0)]).norm() < 1e-12 * x.norm_l2(), "lane {l}, entry {i}");
                }
            }
        }
    }

    #[test]
    fn dispatched_and_baseline_code_give_the_same_bits() {
        // `factor` and `solve_in_place` run under `simd::dispatch` (AVX2 on CPUs that have it);
        // the `_inline` bodies called from here compile for the baseline target (SSE2).
        let n = 9;
        let mut seed = 99_u64;
        let mut rnd = || uniform(&mut seed);
        let mut lu = BatchLu::new(n);
        for l in 0..LANES {
            let a = Mat::<c64>::from_fn(n, n, |_, _| c64::new(rnd(), rnd()));
            load(&mut lu, l, &a);
        }
        let (mut br, mut bi) = (vec![ZERO; n * 3], vec![ZERO; n * 3]);
        for e in 0..n * 3 {
            br[e] = std::array::from_fn(|_| rnd());
            bi[e] = std::array::from_fn(|_| rnd());
        }
        let mut baseline = lu.clone();
        let (mut cr, mut ci) = (br.clone(), bi.clone());
        let rc = lu.factor();
        lu.solve_in_place(&mut br, &mut bi, 3);
        let rc_base = baseline.factor_inline();
        baseline.solve_in_place_inline(&mut cr, &mut ci, 3);
        assert_eq!(rc.map(f64::to_bits), rc_base.map(f64::to_bits));
        let same = |x: &[Lanes], y: &[Lanes]| x.iter().zip(y).all(|(a, b)| a.map(f64::to_bits) == b.map(f64::to_bits));
        assert!(same(&br, &cr) && same(&bi, &ci));
    }

    #[test]
    fn factors_that_overflow_give_zero_rcond() {
        // Wilkinson's growth matrix scaled so that ‖A‖₁ is finite (3s) but U's last entry,
        // 4s, overflows to inf: that lane is flagged, the identity lanes are not.
        let s = 5e307;
        let w = [[1.0, 0.0, 1.0], [-1.0, 1.0, 1.0], [-1.0, -1.0, 1.0]];
        let mut lu = BatchLu::new(3);
        for l in 0..LANES {
            lu.set_identity(l);
        }
        for (i, row) in w.iter().enumerate() {
            for (j, &v) in row.iter().enumerate() {
                lu.set(2, i, j, c64::new(s * v, 0.0));
            }
        }
        let rcond = lu.factor();
        assert_eq!(rcond[2], 0.0);
        assert!(rcond.iter().enumerate().all(|(l, &r)| l == 2 || r == 1.0), "{rcond:?}");
    }

    #[test]
    fn pivots_per_lane() {
        // Lane 0 needs a row swap ([0 1; 2 0]), lane 1 does not: x = [1; 1] in both.
        let mut lu = BatchLu::new(2);
        for l in 0..LANES {
            lu.set_identity(l);
        }
        lu.set(0, 0, 0, c64::new(0.0, 0.0));
        lu.set(0, 0, 1, c64::new(1.0, 0.0));
        lu.set(0, 1, 0, c64::new(2.0, 0.0));
        lu.set(0, 1, 1, c64::new(0.0, 0.0));
        lu.set(1, 0, 0, c64::new(3.0, 0.0));
        lu.set(1, 1, 1, c64::new(0.0, 1.0));
        let rcond = lu.factor();
        assert!(rcond[0] > 0.1 && rcond[1] > 0.1 && rcond[2] == 1.0);
        let (mut br, mut bi) = (vec![ZERO; 2], vec![ZERO; 2]);
        br[0][0] = 1.0;
        br[1][0] = 2.0;
        br[0][1] = 3.0;
        bi[1][1] = 1.0;
        lu.solve_in_place(&mut br, &mut bi, 1);
        for l in 0..2 {
            for i in 0..2 {
                assert!((br[i][l] - 1.0).abs() < 1e-15 && bi[i][l].abs() < 1e-15, "lane {l}");
            }
        }
    }

    #[test]
    fn singular_lane_gives_zero_and_leaves_the_others_alone() {
        let mut lu = BatchLu::new(2);
        for l in 0..LANES {
            lu.set_identity(l);
        }
        for (i, j) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
            lu.set(3, i, j, c64::new(1.0, 0.0));
        }
        lu.set(5, 1, 1, c64::new(f64::NAN, 0.0));
        let rcond = lu.factor();
        assert_eq!(rcond[3], 0.0);
        assert_eq!(rcond[5], 0.0);
        for l in [0, 1, 2, 4, 6, 7] {
            assert_eq!(rcond[l], 1.0, "lane {l}");
        }
    }
}
