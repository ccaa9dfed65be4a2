//! Batched small dense complex LU (threshold partial pivoting on the equilibrated matrix, see
//! [`PIVOT_THRESHOLD`]) with a Hager–Higham estimate of each system's reciprocal condition
//! number: the per-frequency interface solve.
//!
//! Interface systems are tiny (3–6 DOFs per pair, a few pairs) and solved once per frequency
//! line, thousands of times per position. Solved one at a time they are latency-bound scalar
//! complex arithmetic (about 2 µs per 8 × 8 line with the condition estimate). Here [`LANES`]
//! lines of the same size are stored split into real and imaginary parts, lane-minor, so every
//! step of the elimination, the substitutions and the estimator is a vector operation across
//! lines. Pivoting stays per lane: the pivot search compares all lanes at once, and rows swap
//! whole when every lane picks the same pivot (neighbouring lines nearly always do), lane by
//! lane otherwise. Each lane gets exactly the factors and estimate the one-line algorithm would
//! give it.
//!
//! The elimination runs in Crout order (column k of L, then row k of U, each entry one dot
//! product over the finished factors), four entries at a time with their partial sums in
//! registers: the right-looking order loads and stores every trailing entry at every step, which
//! bound the kernel at two to three times its arithmetic. The substitutions work the same way,
//! four rows at a time. Copies of Uᵀ and Lᵀ make every one of these dot products run over
//! contiguous slices, so the loops carry no index arithmetic or bounds checks. For complex
//! symmetric systems, [`BatchLu::factor_symmetric`] takes each row of U from the column below
//! the diagonal until a lane exchanges rows, and reads only the upper triangle, so that callers
//! store each entry once (each entry is a cache line: the mirrored stores cost the 6-DOF
//! coupling benchmark about 3 %). Every entry's lanes sit on a cache line of their
//! own, so 512-bit accesses never split a line. The public entry points run under run-time
//! dispatch: AVX-512 or AVX2 with fused multiply–add where the CPU has them, the baseline
//! without FMA elsewhere (see the `simd` module). Results are bit-identical across vector
//! widths within the fused build and within the unfused one.

use crate::simd::{dispatch_fused, lanewise, lanewise2, lanewise3, mul_add, mul_sub, Lanes};

/// Number of systems factored together: one AVX-512 register of f64 (two AVX2 registers).
pub const LANES: usize = 8;

/// Entries whose dot products run together: 4 × 4 partial sums of 8 lanes fill 16 of
/// AVX-512's 32 registers and keep both FMA units busy through the 4-cycle FMA latency.
const TILE: usize = 4;

/// The pivot rule's threshold τ: column k's diagonal stays the pivot while its weighted
/// magnitude |z_kk| / √|a_kk| is at least τ times the column's largest, |z_ik| / √|a_ii|
/// (i ≥ k, a_ii the original diagonal of the row now at i); otherwise the largest is
/// exchanged in. This is threshold partial pivoting (τ = 0.1, UMFPACK's default pivot
/// tolerance) on the symmetrically equilibrated matrix D A D, d_i = 1 / √|a_ii|, whose
/// multipliers it bounds by 1/τ; no scaled matrix is formed, only the comparison is weighted.
///
/// Why not strict partial pivoting on A: an interface matrix mixes translations (m/N) with
/// rotations (rad/N·m), so the unweighted choice changed with the units, and in the 6-DOF
/// benchmark it exchanged rows in 47 % of the batches (41 % in the first two columns), which ends
/// [`BatchLu::factor_symmetric`]'s mirroring. Weighted, the choice does not depend on the DOFs'
/// units (a test scales them), and with the threshold 91 % of the batches keep their rows.
pub const PIVOT_THRESHOLD: f64 = 0.1;

const ZERO: Lanes = [0.0; LANES];

/// How [`BatchLu::factor`] estimates ‖A⁻¹‖ for the reciprocal condition number it returns.
///
/// Both are lower bounds on ‖A⁻¹‖ (each is the norm of a column of A⁻¹), so both reciprocal
/// estimates are at least the true reciprocal condition number, as LAPACK's are.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ConditionEstimate {
    /// Hager's (1984) iteration as Higham (1988) refined it, LAPACK's `dlacn2`: from the column
    /// of the smallest pivot, adjoint solves climb to a local maximum of ‖A⁻¹x‖ over the
    /// unit ball's vertices. Two to ten solves per batch (2.8 on the 6-DOF benchmark).
    #[default]
    HagerHigham,
    /// The iteration's first step only: the norm of A⁻¹'s column at the smallest pivot, one
    /// solve whose forward sweep mostly runs over zeros. Never larger than
    /// [`ConditionEstimate::HagerHigham`]'s, and equal to it wherever that converges at its
    /// first vertex (78 % of the 6-DOF benchmark's lines). For sweeps where the estimate only
    /// screens for singular interfaces: a near-singular interface has a tiny pivot, and its
    /// column of A⁻¹ is the large one. How far below the true norm it can fall is tested
    /// against exact inverses.
    FirstProbe,
}

/// One entry's lanes, on a 64-byte boundary (one cache line).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(64))]
struct Line(Lanes);

const ZERO_LINE: Line = Line(ZERO);

/// Factorisation buffers for [`LANES`] systems of one size, allocated once, reused per batch.
#[derive(Debug, Clone)]
pub struct BatchLu {
    n: usize,
    /// Row-major matrices (entry i·n + j), overwritten by L (unit lower) and U.
    re: Vec<Line>,
    im: Vec<Line>,
    /// Uᵀ (entry j·n + p = u_pj, p < j) and Lᵀ (entry j·n + i = l_ij, i > j), row-major: every
    /// dot product of the elimination and the substitutions then runs over two contiguous
    /// slices, which needs no index arithmetic or bounds check per term.
    ut_re: Vec<Line>,
    ut_im: Vec<Line>,
    lt_re: Vec<Line>,
    lt_im: Vec<Line>,
    /// Row permutation per lane: row i of lane l's factors is row `perm[i][l]` of its matrix.
    perm: Vec<[usize; LANES]>,
    /// Whether every lane has the same permutation (then gathers move whole lanes).
    perm_uniform: bool,
    /// Per lane: factored by [`BatchLu::factor_symmetric`] without a row exchange, so that
    /// A = L D Lᵀ with D the diagonal of U ([`BatchLu::ldlt_lanes`]).
    ldlt: [bool; LANES],
    /// Whether the strictly lower triangle holds the matrix's entries and Lᵀ holds L's
    /// columns. [`BatchLu::factor_symmetric`] needs neither until a lane exchanges rows: it
    /// reads the upper triangle only, so a caller need not store each entry twice, and a batch
    /// that keeps its rows solves its adjoint through L and U. Both are filled in at the first
    /// row exchange ([`BatchLu::fill_for_exchange`]).
    filled: bool,
    /// The adjoint solve's copy of x, for the lanes that take the other path.
    s_re: Vec<Line>,
    s_im: Vec<Line>,
    /// Pivot-search weight of each row, 1 / |a_ii| of the original row now at that position
    /// (moved with the rows): see [`PIVOT_THRESHOLD`].
    weight: Vec<Line>,
    /// Reciprocals of U's diagonal: divisions dominate tiny solves otherwise.
    inv_re: Vec<Line>,
    inv_im: Vec<Line>,
    /// How `factor` estimates ‖A⁻¹‖.
    estimate: ConditionEstimate,
    /// Estimator probe and scratch vectors.
    x_re: Vec<Line>,
    x_im: Vec<Line>,
    t_re: Vec<Line>,
    t_im: Vec<Line>,
}

impl BatchLu {
    /// Buffers for `n × n` systems.
    pub fn new(n: usize) -> Self {
        let v = || vec![ZERO_LINE; n];
        Self {
            n,
            re: vec![ZERO_LINE; n * n],
            im: vec![ZERO_LINE; n * n],
            ut_re: vec![ZERO_LINE; n * n],
            ut_im: vec![ZERO_LINE; n * n],
            lt_re: vec![ZERO_LINE; n * n],
            lt_im: vec![ZERO_LINE; n * n],
            perm: vec![[0; LANES]; n],
            perm_uniform: true,
            ldlt: [false; LANES],
            filled: true,
            s_re: v(),
            s_im: v(),
            weight: v(),
            inv_re: v(),
            inv_im: v(),
            estimate: ConditionEstimate::default(),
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

    /// Chooses how later factorisations estimate ‖A⁻¹‖ (Hager–Higham unless set).
    pub fn set_condition_estimate(&mut self, estimate: ConditionEstimate) {
        self.estimate = estimate;
    }

    /// How factorisations estimate ‖A⁻¹‖.
    pub fn condition_estimate(&self) -> ConditionEstimate {
        self.estimate
    }

    /// Sets entry (i, j) of lane `lane`'s matrix (before [`BatchLu::factor`]).
    #[inline]
    pub fn set(&mut self, lane: usize, i: usize, j: usize, z: crate::c64) {
        self.re[i * self.n + j].0[lane] = z.re;
        self.im[i * self.n + j].0[lane] = z.im;
    }

    /// Sets entry (i, j) of every lane at once.
    pub fn set_lanes(&mut self, i: usize, j: usize, re: [f64; LANES], im: [f64; LANES]) {
        self.re[i * self.n + j] = Line(re);
        self.im[i * self.n + j] = Line(im);
    }

    /// Makes lane `lane` the identity: unused lanes of a partial batch stay finite and cheap.
    pub fn set_identity(&mut self, lane: usize) {
        for i in 0..self.n {
            for j in 0..self.n {
                self.re[i * self.n + j].0[lane] = if i == j { 1.0 } else { 0.0 };
                self.im[i * self.n + j].0[lane] = 0.0;
            }
        }
    }

    /// Factors every lane in place and returns each lane's reciprocal condition estimate
    /// 1 / (‖A‖ ‖A⁻¹‖): 0 when singular or not finite, 1 for n = 0.
    ///
    /// The norm is the 1-norm of A as a real 2n × 2n operator, ‖A‖ = max_j Σ_i |Re a_ij| +
    /// |Im a_ij|, which is within a factor √2 of the complex 1-norm either way (so the
    /// condition numbers agree within a factor 2). It needs neither square roots nor divisions:
    /// with complex moduli these took 30 % of the 6-DOF coupling benchmark's time (AVX-512
    /// square roots issue once per 24 cycles on the CI machine).
    pub fn factor(&mut self) -> [f64; LANES] {
        self.factor_dispatched(false)
    }

    /// [`BatchLu::factor`] for matrices that are complex symmetric (a_ij = a_ji, not
    /// conjugated), as interface matrices of reciprocal receptances are, given by their upper
    /// triangle: entries (i, j) with i > j are never read, so they need not be set. It makes
    /// the same pivot choices as [`BatchLu::factor`] on the whole symmetric matrix; until the
    /// first row exchange in any lane, each row of U is the reduced column below the diagonal
    /// (the reduced matrix of a symmetric one is symmetric), so half the elimination's dot
    /// products are skipped. Factors, solutions and estimates agree with [`BatchLu::factor`]'s
    /// to rounding, and each lane's still do not depend on the other lanes.
    pub fn factor_symmetric(&mut self) -> [f64; LANES] {
        self.factor_dispatched(true)
    }

    fn factor_dispatched(&mut self, symmetric: bool) -> [f64; LANES] {
        dispatch_fused(
            self,
            #[inline(always)]
            |lu| lu.factor_inline::<true>(symmetric),
            #[inline(always)]
            |lu| lu.factor_inline::<false>(symmetric),
        )
    }

    /// [`BatchLu::factor`]'s body (with `symmetric`, [`BatchLu::factor_symmetric`]'s),
    /// inlined into callers' dispatched kernels.
    #[inline(always)]
    pub(crate) fn factor_inline<const FUSED: bool>(&mut self, symmetric: bool) -> [f64; LANES] {
        let n = self.n;
        if n == 0 {
            return [1.0; LANES];
        }
        // ‖A‖ column by column, each sum one chain of additions in row order: LLVM then
        // vectorises across lanes. Summed row by row into a buffer, the loop was vectorised
        // across entries instead, with a shuffle per lane.
        let (re, im) = (&self.re, &self.im);
        let mut norm_a = ZERO;
        for j in 0..n {
            let mut sum = ZERO;
            for i in 0..n {
                // Below the diagonal of a symmetric matrix, its mirror: the same value.
                let at = if symmetric && i > j { j * n + i } else { i * n + j };
                sum = add(sum, abs_sum(re[at].0, im[at].0));
            }
            norm_a = lanewise2(norm_a, sum, f64::max);
        }
        for (i, p) in self.perm.iter_mut().enumerate() {
            *p = [i; LANES];
        }
        for i in 0..n {
            let d = norm_sqr(self.re[i * n + i].0, self.im[i * n + i].0);
            // A zero or non-finite diagonal leaves its row unweighted: every weight stays
            // finite and positive, so a zero candidate never wins.
            self.weight[i] = Line(lanewise(
                d,
                |d| if d > 0.0 && d.is_finite() { 1.0 / d.sqrt() } else { 1.0 },
            ));
        }
        let mut singular = [false; LANES];
        // Σ 0 · v over the factors' entries as they are made: ±0 while every entry is finite,
        // NaN otherwise (a sum flags a lane and vectorises, unlike `is_finite` per entry).
        // U's entries above the diagonal that are mirrored from the column below are not
        // added: l_jk = u_kj / u_kk is, and it is not finite when u_kj is not.
        let mut spread = ZERO;
        // Per lane: whether its reduced matrix is still symmetric (no row has moved yet).
        let mut unmoved = [symmetric; LANES];
        self.filled = !symmetric;
        if symmetric {
            // Column 0 below the diagonal is read as it is (by the first pivot search and as
            // the first row of U), so it is copied from row 0.
            for i in 1..n {
                self.re[i * n] = self.re[i];
                self.im[i * n] = self.im[i];
            }
        }
        for k in 0..n {
            // Column k of the reduced matrix from the diagonal down, searched for its pivot
            // tile by tile while the entries are in registers. (At k = 0 nothing is finished
            // yet: the column and row are the matrix's own.)
            let mut search = PivotSearch::new(k);
            if k == 0 {
                for i in 0..n {
                    search.see(
                        i,
                        weighted(norm_sqr(self.re[i * n].0, self.im[i * n].0), self.weight[i]),
                    );
                }
            }
            let mut i = k;
            while k > 0 && i < n {
                i += if i + TILE <= n {
                    let (zr, zi) = self.column_tile::<TILE, FUSED>(i, k);
                    for t in 0..TILE {
                        search.see(i + t, weighted(norm_sqr(zr[t], zi[t]), self.weight[i + t]));
                    }
                    TILE
                } else {
                    let ([zr], [zi]) = self.column_tile::<1, FUSED>(i, k);
                    search.see(i, weighted(norm_sqr(zr, zi), self.weight[i]));
                    1
                };
            }
            let piv = self.pivot(k, search, &mut singular);
            for l in 0..LANES {
                unmoved[l] &= piv[l] == k;
            }
            let (pr, pi) = (self.re[k * n + k].0, self.im[k * n + k].0);
            spread = add(spread, zero_times(pr, pi));
            let (mut ir, mut ii) = (ZERO, ZERO);
            for l in 0..LANES {
                // A zero pivot gives inf/NaN confined to its own lane, which is flagged singular.
                let d = 1.0 / (pr[l] * pr[l] + pi[l] * pi[l]);
                ir[l] = pr[l] * d;
                ii[l] = -pi[l] * d;
            }
            self.inv_re[k] = Line(ir);
            self.inv_im[k] = Line(ii);
            // Row k of U right of the diagonal (at k = 0 a copy into Uᵀ). A lane whose rows
            // have not moved takes the reduced column below the diagonal instead: the same
            // values by symmetry, and with every lane so, no dot product is needed. Mixed
            // batches compute the row and then select per lane, so that each lane's bits do
            // not depend on the other lanes.
            if unmoved.iter().all(|&u| u) {
                // With column k of L below (each entry read once for both).
                for j in k + 1..n {
                    let (cr, ci) = (self.re[j * n + k], self.im[j * n + k]);
                    (self.re[k * n + j], self.im[k * n + j]) = (cr, ci);
                    (self.ut_re[j * n + k], self.ut_im[j * n + k]) = (cr, ci);
                    self.store_lower::<FUSED>(j, k, cr.0, ci.0, (ir, ii), &mut spread);
                }
            } else {
                let mut j = k + 1;
                while j < n {
                    j += if j + TILE <= n {
                        self.row_tile::<TILE, FUSED>(k, j, &mut spread);
                        TILE
                    } else {
                        self.row_tile::<1, FUSED>(k, j, &mut spread);
                        1
                    };
                }
                if unmoved.iter().any(|&u| u) {
                    for j in k + 1..n {
                        for l in (0..LANES).filter(|&l| unmoved[l]) {
                            let (cr, ci) = (self.re[j * n + k].0[l], self.im[j * n + k].0[l]);
                            (self.re[k * n + j].0[l], self.im[k * n + j].0[l]) = (cr, ci);
                            (self.ut_re[j * n + k].0[l], self.ut_im[j * n + k].0[l]) = (cr, ci);
                        }
                    }
                }
                for i in k + 1..n {
                    let (zr, zi) = (self.re[i * n + k].0, self.im[i * n + k].0);
                    self.store_lower::<FUSED>(i, k, zr, zi, (ir, ii), &mut spread);
                }
            }
        }
        let finite = spread.map(|v| v == 0.0);
        self.perm_uniform = self.perm.iter().all(|p| p.iter().all(|&q| q == p[0]));
        self.ldlt = unmoved;
        let inv_norm = self.inverse_norm_estimate::<FUSED>();
        let mut rcond = [0.0; LANES];
        for l in 0..LANES {
            let ok = !singular[l] && finite[l] && norm_a[l].is_finite() && norm_a[l] > 0.0;
            if ok && inv_norm[l].is_finite() && inv_norm[l] > 0.0 {
                rcond[l] = 1.0 / (norm_a[l] * inv_norm[l]);
            }
        }
        rcond
    }

    /// l_ik = z · (1/u_kk) from the reduced entry z, in L and as row k of Lᵀ (`pivot` keeps
    /// Lᵀ's columns in step with the later exchanges of L's rows), added to the finiteness
    /// check's `spread`.
    #[inline(always)]
    fn store_lower<const FUSED: bool>(
        &mut self,
        i: usize,
        k: usize,
        zr: Lanes,
        zi: Lanes,
        inv: (Lanes, Lanes),
        spread: &mut Lanes,
    ) {
        let n = self.n;
        let (lr, li) = cmul::<FUSED>(zr, zi, inv.0, inv.1);
        *spread = add(*spread, zero_times(lr, li));
        self.re[i * n + k] = Line(lr);
        self.im[i * n + k] = Line(li);
        if self.filled {
            self.lt_re[k * n + i] = Line(lr);
            self.lt_im[k * n + i] = Line(li);
        }
    }

    /// Entries (i0 .. i0 + T, k) of the reduced matrix: a_ik − Σ_{p<k} l_ip u_pk, stored and
    /// returned.
    #[inline(always)]
    fn column_tile<const T: usize, const FUSED: bool>(&mut self, i0: usize, k: usize) -> ([Lanes; T], [Lanes; T]) {
        let n = self.n;
        let (re, im) = (&self.re, &self.im);
        let (mut z, mut lower) = (([ZERO; T], [ZERO; T]), [(&[][..], &[][..]); T]);
        for t in 0..T {
            // Until the lower triangle is filled in, a_ik of the symmetric matrix is a_ki.
            let at = if self.filled { (i0 + t) * n + k } else { k * n + i0 + t };
            z.0[t] = re[at].0;
            z.1[t] = im[at].0;
            lower[t] = span(re, im, (i0 + t) * n, k);
        }
        let (zr, zi) = dot_tile::<T, FUSED, false>(z, span(&self.ut_re, &self.ut_im, k * n, k), lower);
        for t in 0..T {
            self.re[(i0 + t) * n + k] = Line(zr[t]);
            self.im[(i0 + t) * n + k] = Line(zi[t]);
        }
        (zr, zi)
    }

    /// Entries (k, j0 .. j0 + T) of U: a_kj − Σ_{p<k} l_kp u_pj, stored in both U and Uᵀ and
    /// added to the finiteness check's `spread`.
    #[inline(always)]
    fn row_tile<const T: usize, const FUSED: bool>(&mut self, k: usize, j0: usize, spread: &mut Lanes) {
        let n = self.n;
        let (re, im) = (&self.re, &self.im);
        let (mut z, mut upper) = (([ZERO; T], [ZERO; T]), [(&[][..], &[][..]); T]);
        for t in 0..T {
            z.0[t] = re[k * n + j0 + t].0;
            z.1[t] = im[k * n + j0 + t].0;
            upper[t] = span(&self.ut_re, &self.ut_im, (j0 + t) * n, k);
        }
        let (zr, zi) = dot_tile::<T, FUSED, false>(z, span(re, im, k * n, k), upper);
        for t in 0..T {
            *spread = add(*spread, zero_times(zr[t], zi[t]));
            self.re[k * n + j0 + t] = Line(zr[t]);
            self.im[k * n + j0 + t] = Line(zi[t]);
            self.ut_re[(j0 + t) * n + k] = Line(zr[t]);
            self.ut_im[(j0 + t) * n + k] = Line(zi[t]);
        }
    }

    /// Per lane: keeps the diagonal as pivot when its weighted magnitude is at least
    /// [`PIVOT_THRESHOLD`] times the largest of column k's, as `search` found them, and moves
    /// the (first) largest onto the diagonal otherwise. Returns each lane's pivot row.
    #[inline(always)]
    fn pivot(&mut self, k: usize, search: PivotSearch, singular: &mut [bool; LANES]) -> [usize; LANES] {
        let n = self.n;
        let (best, row) = (search.best, search.row);
        let mut piv = [k; LANES];
        for l in 0..LANES {
            // Weighted magnitudes are squared moduli, so the threshold is squared too. A NaN
            // diagonal fails the test and is the best (`PivotSearch::see`): k either way.
            if !(search.diagonal[l] >= PIVOT_THRESHOLD * PIVOT_THRESHOLD * best[l]) {
                piv[l] = row[l] as usize;
            }
        }
        for l in 0..LANES {
            // `!(best > 0)` also catches NaN.
            if !(best[l] > 0.0) {
                singular[l] = true;
            }
        }
        if !self.filled && piv.iter().any(|&q| q != k) {
            self.fill_for_exchange(k);
        }
        let p = piv[0];
        if piv.iter().all(|&q| q == p) {
            // Neighbouring lines nearly always pivot alike: swap whole rows of lanes.
            if p != k {
                let (top_re, rest_re) = self.re.split_at_mut(p * n);
                top_re[k * n..(k + 1) * n].swap_with_slice(&mut rest_re[..n]);
                let (top_im, rest_im) = self.im.split_at_mut(p * n);
                top_im[k * n..(k + 1) * n].swap_with_slice(&mut rest_im[..n]);
                for j in 0..k {
                    self.lt_re.swap(j * n + k, j * n + p);
                    self.lt_im.swap(j * n + k, j * n + p);
                }
                self.perm.swap(k, p);
                self.weight.swap(k, p);
            }
            return piv;
        }
        for (l, &p) in piv.iter().enumerate() {
            if p != k {
                for j in 0..n {
                    swap_lane((&mut self.re, &mut self.im), l, k * n + j, p * n + j);
                }
                for j in 0..k {
                    swap_lane((&mut self.lt_re, &mut self.lt_im), l, j * n + k, j * n + p);
                }
                let t = self.perm[k][l];
                self.perm[k][l] = self.perm[p][l];
                self.perm[p][l] = t;
                let w = self.weight[k].0[l];
                self.weight[k].0[l] = self.weight[p].0[l];
                self.weight[p].0[l] = w;
            }
        }
        piv
    }

    /// The first row exchange of [`BatchLu::factor_symmetric`], at step k, before the rows
    /// move: the rows it moves need their entries below the diagonal, so the columns right of
    /// k, still the original matrix's, get them from the upper triangle (columns 0 .. k hold
    /// L, column k the reduced column); and Lᵀ gets L's columns 0 .. k, which the exchange
    /// then keeps in step.
    #[inline(always)]
    fn fill_for_exchange(&mut self, k: usize) {
        let n = self.n;
        for j in k + 1..n {
            for i in j + 1..n {
                self.re[i * n + j] = self.re[j * n + i];
                self.im[i * n + j] = self.im[j * n + i];
            }
        }
        for j in 0..k {
            for i in j + 1..n {
                self.lt_re[j * n + i] = self.re[i * n + j];
                self.lt_im[j * n + i] = self.im[i * n + j];
            }
        }
        self.filled = true;
    }

    /// Per lane: whether the last factorisation was [`BatchLu::factor_symmetric`]'s without
    /// any row exchange, so that A = L D Lᵀ with L unit lower and D the diagonal of U. Then
    /// Bᵀ A⁻¹ B = (L⁻¹B)ᵀ D⁻¹ (L⁻¹B), which needs only the forward sweep
    /// (the first half of [`BatchLu::solve_in_place`]) and the reciprocal pivots
    /// ([`BatchLu::inverse_pivot`]).
    pub fn ldlt_lanes(&self) -> [bool; LANES] {
        self.ldlt
    }

    /// 1 / u_kk of every lane, split into real and imaginary parts (D⁻¹'s entry k where
    /// [`BatchLu::ldlt_lanes`] holds).
    #[inline(always)]
    pub fn inverse_pivot(&self, k: usize) -> (Lanes, Lanes) {
        (self.inv_re[k].0, self.inv_im[k].0)
    }

    /// Solves A X = B in place for every lane, with B row-major `n × k` (entry i·k + c),
    /// split into real and imaginary parts.
    pub fn solve_in_place(&mut self, rhs_re: &mut [Lanes], rhs_im: &mut [Lanes], k: usize) {
        dispatch_fused(
            (self, rhs_re, rhs_im),
            #[inline(always)]
            |(lu, re, im)| lu.solve_in_place_inline::<true>(re, im, k),
            #[inline(always)]
            |(lu, re, im)| lu.solve_in_place_inline::<false>(re, im, k),
        )
    }

    /// [`BatchLu::solve_in_place`]'s body, inlined into callers' dispatched kernels.
    #[inline(always)]
    pub(crate) fn solve_in_place_inline<const FUSED: bool>(
        &mut self,
        rhs_re: &mut [Lanes],
        rhs_im: &mut [Lanes],
        k: usize,
    ) {
        self.forward_in_place_inline::<FUSED>(rhs_re, rhs_im, k);
        self.backward_in_place_inline::<FUSED>(rhs_re, rhs_im, k);
    }

    /// Replaces B (as in [`BatchLu::solve_in_place`]) by L⁻¹ P B, the first half of the
    /// solve: with [`BatchLu::ldlt_lanes`], the half that Bᵀ A⁻¹ B needs. Inlined into the
    /// coupling kernel, its only caller, under that kernel's dispatch.
    #[inline(always)]
    pub(crate) fn forward_in_place_inline<const FUSED: bool>(
        &mut self,
        rhs_re: &mut [Lanes],
        rhs_im: &mut [Lanes],
        k: usize,
    ) {
        let n = self.n;
        debug_assert!(rhs_re.len() == n * k && rhs_im.len() == n * k);
        for c in 0..k {
            for i in 0..n {
                if self.perm_uniform {
                    let src = self.perm[i][0] * k + c;
                    self.x_re[i] = Line(rhs_re[src]);
                    self.x_im[i] = Line(rhs_im[src]);
                    continue;
                }
                for l in 0..LANES {
                    let src = self.perm[i][l] * k + c;
                    self.x_re[i].0[l] = rhs_re[src][l];
                    self.x_im[i].0[l] = rhs_im[src][l];
                }
            }
            let (re, im) = (&self.re[..], &self.im[..]);
            triangular::<FUSED, false>(
                &mut self.x_re,
                &mut self.x_im,
                Sweep::Forward { zeros: 0 },
                (re, im),
                None,
            );
            // Column c's own entries only: the other columns' gathers are unaffected.
            for i in 0..n {
                rhs_re[i * k + c] = self.x_re[i].0;
                rhs_im[i * k + c] = self.x_im[i].0;
            }
        }
    }

    /// Replaces L⁻¹ P B, as the forward half leaves it, by A⁻¹ B.
    #[inline(always)]
    pub(crate) fn backward_in_place_inline<const FUSED: bool>(
        &mut self,
        rhs_re: &mut [Lanes],
        rhs_im: &mut [Lanes],
        k: usize,
    ) {
        let n = self.n;
        debug_assert!(rhs_re.len() == n * k && rhs_im.len() == n * k);
        for c in 0..k {
            for i in 0..n {
                self.x_re[i] = Line(rhs_re[i * k + c]);
                self.x_im[i] = Line(rhs_im[i * k + c]);
            }
            let pivots = Some((&self.inv_re[..], &self.inv_im[..]));
            let (re, im) = (&self.re[..], &self.im[..]);
            triangular::<FUSED, false>(&mut self.x_re, &mut self.x_im, Sweep::Backward, (re, im), pivots);
            for i in 0..n {
                rhs_re[i * k + c] = self.x_re[i].0;
                rhs_im[i * k + c] = self.x_im[i].0;
            }
        }
    }

    /// x ← U⁻¹ L⁻¹ x for an already permuted x whose first `zeros` entries (a multiple of
    /// [`TILE`]) are zero in every lane (L⁻¹ keeps them zero).
    #[inline(always)]
    fn substitute<const FUSED: bool>(&mut self, zeros: usize) {
        let pivots = Some((&self.inv_re[..], &self.inv_im[..]));
        // L and U share the storage: L x' = x reads row i left of L's unit diagonal, U x = x'
        // reads it right of the diagonal and then applies the reciprocal pivot.
        let (re, im) = (&self.re[..], &self.im[..]);
        triangular::<FUSED, false>(&mut self.x_re, &mut self.x_im, Sweep::Forward { zeros }, (re, im), None);
        triangular::<FUSED, false>(&mut self.x_re, &mut self.x_im, Sweep::Backward, (re, im), pivots);
    }

    /// x ← A⁻ᴴ x. A lane factored as A = L D Lᵀ ([`BatchLu::ldlt_lanes`]) takes
    /// conj(A⁻¹ conj x), since Aᴴ = conj(A): the factors the probes use, and no Lᵀ. The other
    /// lanes take P A = L U, Aᴴ = Uᴴ Lᴴ P (then P x = Lᴴ⁻¹ Uᴴ⁻¹ b). A batch with both kinds
    /// computes both, and each lane takes its own, so its bits do not depend on the others.
    #[inline(always)]
    fn solve_adjoint<const FUSED: bool>(&mut self) {
        let ldlt = self.ldlt;
        if ldlt.iter().all(|&l| l) {
            self.solve_conjugate::<FUSED>();
            return;
        }
        let mixed = ldlt.iter().any(|&l| l);
        if mixed {
            self.s_re.copy_from_slice(&self.x_re);
            self.s_im.copy_from_slice(&self.x_im);
        }
        self.solve_adjoint_lu::<FUSED>();
        if mixed {
            std::mem::swap(&mut self.s_re, &mut self.x_re);
            std::mem::swap(&mut self.s_im, &mut self.x_im);
            self.solve_conjugate::<FUSED>();
            for i in 0..self.n {
                for l in (0..LANES).filter(|&l| !ldlt[l]) {
                    self.x_re[i].0[l] = self.s_re[i].0[l];
                    self.x_im[i].0[l] = self.s_im[i].0[l];
                }
            }
        }
    }

    /// x ← conj(A⁻¹ conj x): A⁻ᴴ x where A is complex symmetric.
    #[inline(always)]
    fn solve_conjugate<const FUSED: bool>(&mut self) {
        for v in self.x_im.iter_mut() {
            v.0 = v.0.map(|x| -x);
        }
        self.solve_probe::<FUSED>();
        for v in self.x_im.iter_mut() {
            v.0 = v.0.map(|x| -x);
        }
    }

    /// x ← A⁻ᴴ x through P A = L U and the copies Uᵀ and Lᵀ.
    #[inline(always)]
    fn solve_adjoint_lu<const FUSED: bool>(&mut self) {
        debug_assert!(self.filled);
        let n = self.n;
        {
            let pivots = Some((&self.inv_re[..], &self.inv_im[..]));
            // Row i of Uᴴ (of Lᴴ) is row i of Uᵀ (of Lᵀ), conjugated.
            let (ut, lt) = ((&self.ut_re[..], &self.ut_im[..]), (&self.lt_re[..], &self.lt_im[..]));
            let forward = Sweep::Forward { zeros: 0 };
            triangular::<FUSED, true>(&mut self.x_re, &mut self.x_im, forward, ut, pivots);
            triangular::<FUSED, true>(&mut self.x_re, &mut self.x_im, Sweep::Backward, lt, None);
        }
        // Undo the row permutation: A⁻ᴴ x = Pᵀ z, i.e. entry perm[i] takes z_i.
        let (xr, xi) = (&mut self.x_re[..n], &mut self.x_im[..n]);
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
                xr[dst].0[l] = self.t_re[i].0[l];
                xi[dst].0[l] = self.t_im[i].0[l];
            }
        }
    }

    /// x ← A⁻¹ x.
    #[inline(always)]
    fn solve_probe<const FUSED: bool>(&mut self) {
        for i in 0..self.n {
            if self.perm_uniform {
                let src = self.perm[i][0];
                self.t_re[i] = self.x_re[src];
                self.t_im[i] = self.x_im[src];
                continue;
            }
            for l in 0..LANES {
                let src = self.perm[i][l];
                self.t_re[i].0[l] = self.x_re[src].0[l];
                self.t_im[i].0[l] = self.x_im[src].0[l];
            }
        }
        self.x_re.copy_from_slice(&self.t_re);
        self.x_im.copy_from_slice(&self.t_im);
        // The estimator's probes are unit vectors, and the smallest pivots (where the first
        // probe starts) tend to come late: L⁻¹ need not run over the tiles of rows above the
        // first non-zero. Whole tiles, so that every other row sums its products in the same
        // order; the skipped products are with zeros, which changes at most the sign of zero
        // entries, and the estimator reads x only through |x| and sign(x) (sign(−0) = sign(+0)).
        let zeros = self
            .x_re
            .iter()
            .zip(&self.x_im)
            .take_while(|(r, m)| r.0.iter().chain(&m.0).all(|&v| v == 0.0))
            .count();
        self.substitute::<FUSED>(zeros / TILE * TILE);
    }

    /// Hager (1984) / Higham (1988) estimator of ‖A⁻¹‖ in the norm of [`BatchLu::factor`]
    /// (the iteration of LAPACK's real `dlacn2` on A as a real 2n × 2n operator), using solves
    /// with A and Aᴴ (whose real form is the transpose), run on all lanes at once; a lane that
    /// has converged keeps its estimate while the others go on. With
    /// [`ConditionEstimate::FirstProbe`] it stops after the first solve.
    ///
    /// `dlacn2` starts from the centroid e/2n, whose first step only picks a unit vector to go
    /// to. Here the iteration starts at a unit vector: the real part of the unknown with the
    /// smallest pivot, where A⁻¹'s largest column lies when A is near-diagonal, as interface
    /// matrices are. When that vertex is already Hager's local maximum (the adjoint step picks
    /// it again), the estimate costs two solves instead of four: on the 6-DOF benchmark's
    /// lines 2.8 solves per batch instead of 4.6, with the same estimate on 65 % of the lines.
    /// Each lane's start depends on its own pivots only. Like `dlacn2`'s, every estimate is a
    /// lower bound on ‖A⁻¹‖ (a column of A⁻¹); how close it comes is tested against exact
    /// inverses (`estimate_*` tests).
    #[inline(always)]
    fn inverse_norm_estimate<const FUSED: bool>(&mut self) -> Lanes {
        let n = self.n;
        // Per lane: 2k for the first k of largest |1/u_kk|, as the first-max search below
        // numbers the real components (Re x₀, Im x₀, Re x₁, …).
        let (mut largest, mut start) = ([-1.0; LANES], ZERO);
        for k in 0..n {
            let pivot = norm_sqr(self.inv_re[k].0, self.inv_im[k].0);
            (largest, start) = first_max(largest, start, pivot, (2 * k) as f64);
        }
        for (i, (r, m)) in self.x_re.iter_mut().zip(self.x_im.iter_mut()).enumerate() {
            let at = (2 * i) as f64;
            r.0 = lanewise(start, |j| if j == at { 1.0 } else { 0.0 });
            m.0 = ZERO;
        }
        let mut estimate = ZERO;
        // The start counts as the last vertex: if the adjoint step picks it again, it is a
        // local maximum and the lane has converged.
        let mut last_j = start;
        let mut active = [true; LANES];
        for _ in 0..5 {
            if !active.iter().any(|&a| a) {
                break;
            }
            self.solve_probe::<FUSED>();
            let mut y_norm = ZERO;
            for (r, m) in self.x_re.iter().zip(&self.x_im) {
                y_norm = add(y_norm, abs_sum(r.0, m.0));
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
            if self.estimate == ConditionEstimate::FirstProbe {
                break;
            }
            // The adjoint solve below only feeds the next iteration: skip it once every lane
            // has converged (the estimates are final).
            if !active.iter().any(|&a| a) {
                break;
            }
            for (r, m) in self.x_re.iter_mut().zip(self.x_im.iter_mut()) {
                (r.0, m.0) = (lanewise(r.0, sign), lanewise(m.0, sign));
            }
            self.solve_adjoint::<FUSED>();
            // Per lane: the first of the 2n real components (Re z₀, Im z₀, Re z₁, …) of largest
            // magnitude, as a scalar search would pick.
            let (mut zmax, mut j) = ([-1.0; LANES], ZERO);
            for (i, (r, m)) in self.x_re.iter().zip(&self.x_im).enumerate() {
                (zmax, j) = first_max(zmax, j, lanewise(r.0, f64::abs), (2 * i) as f64);
                (zmax, j) = first_max(zmax, j, lanewise(m.0, f64::abs), (2 * i + 1) as f64);
            }
            for l in 0..LANES {
                if active[l] && j[l] == last_j[l] {
                    active[l] = false;
                }
                last_j[l] = j[l];
            }
            for (i, (r, m)) in self.x_re.iter_mut().zip(self.x_im.iter_mut()).enumerate() {
                let (at_re, at_im) = ((2 * i) as f64, (2 * i + 1) as f64);
                r.0 = lanewise(j, |j| if j == at_re { 1.0 } else { 0.0 });
                m.0 = lanewise(j, |j| if j == at_im { 1.0 } else { 0.0 });
            }
        }
        estimate
    }
}

/// Per lane, the diagonal's and the first largest weighted magnitude |z_ik|² · w_i of column k
/// from the diagonal down, as a scalar search would pick it, fed one row at a time in order.
#[derive(Debug, Clone, Copy)]
struct PivotSearch {
    k: usize,
    diagonal: Lanes,
    best: Lanes,
    row: Lanes,
}

impl PivotSearch {
    #[inline(always)]
    fn new(k: usize) -> Self {
        Self {
            k,
            diagonal: ZERO,
            best: ZERO,
            row: [k as f64; LANES],
        }
    }

    /// Row i's magnitude, for i = k, k + 1, … in turn. The diagonal's is taken as it is, so a
    /// NaN there stays the best and flags the lane singular.
    #[inline(always)]
    fn see(&mut self, i: usize, mag: Lanes) {
        debug_assert!(i >= self.k);
        if i == self.k {
            (self.diagonal, self.best) = (mag, mag);
        } else {
            (self.best, self.row) = first_max(self.best, self.row, mag, i as f64);
        }
    }
}

/// Swaps lane `l` of entries `a` and `b` of a split matrix.
#[inline(always)]
fn swap_lane(m: (&mut [Line], &mut [Line]), l: usize, a: usize, b: usize) {
    for part in [m.0, m.1] {
        let t = part[a].0[l];
        part[a].0[l] = part[b].0[l];
        part[b].0[l] = t;
    }
}

/// `len` consecutive entries from `start` of a split matrix: real and imaginary parts.
#[inline(always)]
fn span<'a>(re: &'a [Line], im: &'a [Line], start: usize, len: usize) -> (&'a [Line], &'a [Line]) {
    (&re[start..start + len], &im[start..start + len])
}

/// The partial sums z_t − Σ_p a_t[p] · b[p] of `T` entries, with a_t conjugated when `CONJ`:
/// in one loop where the vector registers hold them all (AVX-512), one entry at a time where
/// they do not ([`crate::simd::narrow`]), with the same bits either way.
#[inline(always)]
fn dot_tile<const T: usize, const FUSED: bool, const CONJ: bool>(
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
fn dot_entries<const T: usize, const FUSED: bool, const CONJ: bool>(
    z: ([Lanes; T], [Lanes; T]),
    b: (&[Line], &[Line]),
    a: [(&[Line], &[Line]); T],
) -> ([Lanes; T], [Lanes; T]) {
    let len = b.0.len();
    let (br, bi) = (&b.0[..len], &b.1[..len]);
    // Plain loops, not `std::array::from_fn`, which LLVM stops inlining in large kernels.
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

/// Which way [`triangular`] runs.
#[derive(Debug, Clone, Copy)]
enum Sweep {
    /// Lower triangle, first row first; the first `zeros` entries of x, a multiple of
    /// [`TILE`], are zero in every lane (their rows, and products with them, are skipped).
    Forward { zeros: usize },
    /// Upper triangle, last row first.
    Backward,
}

/// Solves a triangular system in place, [`TILE`] rows at a time. Row i of `rows` (n × n,
/// row-major, conjugated when `CONJ`) holds the triangle's entries left of the diagonal
/// ([`Sweep::Forward`]) or right of it. The diagonal is the unit one, or with `pivots` the
/// reciprocals of its entries (conjugated when `CONJ`). Closures would do as well, but LLVM
/// compiled some outside the dispatched kernel, without FMA instructions.
#[inline(always)]
fn triangular<const FUSED: bool, const CONJ: bool>(
    xr: &mut [Line],
    xi: &mut [Line],
    sweep: Sweep,
    rows: (&[Line], &[Line]),
    pivots: Option<(&[Line], &[Line])>,
) {
    let (forward, skip) = match sweep {
        Sweep::Forward { zeros } => (true, zeros),
        Sweep::Backward => (false, 0),
    };
    // Only a unit-diagonal forward sweep leaves leading zeros zero; whole tiles keep every
    // other row's order of summation.
    debug_assert!(skip == 0 || (pivots.is_none() && skip % TILE == 0));
    let n = xr.len();
    let mut done = 0;
    while done < n - skip {
        let tile = TILE.min(n - skip - done);
        // The tile's rows i0 .. i0 + tile; the finished unknowns are `first` .. `first + done`.
        let (i0, first) = if forward {
            (skip + done, skip)
        } else {
            (n - done - tile, n - done)
        };
        let at = TileAt {
            forward,
            i0,
            first,
            done,
        };
        // One instance per tile size, so that every index into the tile is a constant and its
        // sums stay in registers: with a run-time size they went through the stack.
        match tile {
            TILE => triangular_tile::<TILE, FUSED, CONJ>(xr, xi, at, rows, pivots),
            3 => triangular_tile::<3, FUSED, CONJ>(xr, xi, at, rows, pivots),
            2 => triangular_tile::<2, FUSED, CONJ>(xr, xi, at, rows, pivots),
            _ => triangular_tile::<1, FUSED, CONJ>(xr, xi, at, rows, pivots),
        }
        done += tile;
    }
}

/// Where one tile of [`triangular`] lies.
#[derive(Debug, Clone, Copy)]
struct TileAt {
    forward: bool,
    /// The tile's first row.
    i0: usize,
    /// The finished unknowns are `first .. first + done`.
    first: usize,
    done: usize,
}

/// Rows `at.i0 .. at.i0 + T` of [`triangular`]: their dot products with the finished
/// unknowns, then the tile's own triangle in order of dependence. Each row's dot product runs
/// in the same order whatever T is ([`dot_tile`]), so the tile size changes no bits.
#[inline(always)]
fn triangular_tile<const T: usize, const FUSED: bool, const CONJ: bool>(
    xr: &mut [Line],
    xi: &mut [Line],
    at: TileAt,
    rows: (&[Line], &[Line]),
    pivots: Option<(&[Line], &[Line])>,
) {
    let (n, i0) = (xr.len(), at.i0);
    let (mut sr, mut si) = ([ZERO; T], [ZERO; T]);
    for t in 0..T {
        (sr[t], si[t]) = (xr[i0 + t].0, xi[i0 + t].0);
    }
    let x = span(xr, xi, at.first, at.done);
    let mut a = [(&[][..], &[][..]); T];
    for (t, a) in a.iter_mut().enumerate() {
        *a = span(rows.0, rows.1, (i0 + t) * n + at.first, at.done);
    }
    (sr, si) = dot_tile::<T, FUSED, CONJ>((sr, si), x, a);
    for step in 0..T {
        let t = if at.forward { step } else { T - 1 - step };
        let i = i0 + t;
        let (tile_re, tile_im) = span(rows.0, rows.1, i * n + i0, T);
        let (mut zr, mut zi) = (sr[t], si[t]);
        for u in 0..T {
            if (at.forward && u < t) || (!at.forward && u > t) {
                let (ar, ai) = (tile_re[u].0, tile_im[u].0);
                let ai = if CONJ { ai.map(|v| -v) } else { ai };
                (zr, zi) = cmul_sub::<FUSED>(zr, zi, ar, ai, sr[u], si[u]);
            }
        }
        (sr[t], si[t]) = match pivots {
            Some((inv_re, inv_im)) => {
                let inv_im = if CONJ { inv_im[i].0.map(|v| -v) } else { inv_im[i].0 };
                cmul::<FUSED>(zr, zi, inv_re[i].0, inv_im)
            }
            None => (zr, zi),
        };
    }
    for t in 0..T {
        xr[i0 + t] = Line(sr[t]);
        xi[i0 + t] = Line(si[t]);
    }
}

// Lane-wise kernels take and return arrays by value: LLVM vectorises these reliably, whereas
// `+=` through two `&mut` lanes of split slices stayed scalar (it cannot prove they do not alias).

/// a + b per lane.
#[inline(always)]
fn add(a: Lanes, b: Lanes) -> Lanes {
    lanewise2(a, b, |a, b| a + b)
}

/// 0 · Re z + 0 · Im z per lane: ±0 when z is finite, NaN otherwise.
#[inline(always)]
fn zero_times(zr: Lanes, zi: Lanes) -> Lanes {
    lanewise2(zr, zi, |r, m| 0.0 * r + 0.0 * m)
}

/// |z|² per lane.
#[inline(always)]
fn norm_sqr(zr: Lanes, zi: Lanes) -> Lanes {
    lanewise2(zr, zi, |r, i| r * r + i * i)
}

/// |z|² · w per lane: a pivot candidate's weighted magnitude.
#[inline(always)]
fn weighted(mag: Lanes, w: Line) -> Lanes {
    lanewise2(mag, w.0, |m, w| m * w)
}

/// |Re z| + |Im z| per lane: the norm of z as a real 2-vector in the real 1-norm.
#[inline(always)]
fn abs_sum(zr: Lanes, zi: Lanes) -> Lanes {
    lanewise2(zr, zi, |r, i| r.abs() + i.abs())
}

/// One step of a per-lane search for the first largest value: the running maximum and its
/// index (kept as f64 so that the selects vectorise) after looking at `v`, found at `at`.
#[inline(always)]
fn first_max(best: Lanes, best_at: Lanes, v: Lanes, at: f64) -> (Lanes, Lanes) {
    (
        lanewise2(v, best, |v, best| if v > best { v } else { best }),
        lanewise3(v, best, best_at, |v, best, best_at| if v > best { at } else { best_at }),
    )
}

/// The estimator's sign of a real component: 1 for v ≥ 0, −1 otherwise (LAPACK's SIGN(1, v)).
#[inline(always)]
fn sign(v: f64) -> f64 {
    if v >= 0.0 {
        1.0
    } else {
        -1.0
    }
}

/// z − a · x per lane, complex.
#[inline(always)]
fn cmul_sub<const FUSED: bool>(zr: Lanes, zi: Lanes, ar: Lanes, ai: Lanes, xr: Lanes, xi: Lanes) -> (Lanes, Lanes) {
    (
        mul_add::<FUSED>(ai, xi, mul_sub::<FUSED>(ar, xr, zr)),
        mul_sub::<FUSED>(ai, xr, mul_sub::<FUSED>(ar, xi, zi)),
    )
}

/// a · b per lane, complex.
#[inline(always)]
fn cmul<const FUSED: bool>(ar: Lanes, ai: Lanes, br: Lanes, bi: Lanes) -> (Lanes, Lanes) {
    let (rr, ii) = (lanewise2(ar, br, |a, b| a * b), lanewise2(ai, br, |a, b| a * b));
    (mul_sub::<FUSED>(ai, bi, rr), mul_add::<FUSED>(ar, bi, ii))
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

    /// The 1-norm of m as a real 2n × 2n operator (the norm `factor` reports in).
    fn real_norm1(m: &Mat<c64>) -> f64 {
        (0..m.ncols())
            .map(|j| {
                (0..m.nrows())
                    .map(|i| m[(i, j)].re.abs() + m[(i, j)].im.abs())
                    .sum::<f64>()
            })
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
                // The true condition from an explicit inverse (test only).
                let exact = 1.0 / (real_norm1(a) * real_norm1(&a.partial_piv_lu().inverse()));
                // The estimator never overestimates ‖A⁻¹‖ and is rarely off by more than a few ×.
                assert!(
                    rcond[l] >= exact * 0.999 && rcond[l] <= exact * 10.0,
                    "n={n} lane {l}: {} vs {exact}",
                    rcond[l]
                );
            }
        }
    }

    /// Each lane's rcond over its exact value, the lanes factored together (`symmetric`: by
    /// `factor_symmetric`). Asserts every estimate is a lower bound on ‖A⁻¹‖: rcond never
    /// below the exact value.
    fn rcond_over_exact(mats: &[Mat<c64>], symmetric: bool) -> Vec<f64> {
        use faer::linalg::solvers::DenseSolveCore;
        let mut lu = BatchLu::new(mats[0].nrows());
        for (l, a) in mats.iter().enumerate() {
            load(&mut lu, l, a);
        }
        let rcond = if symmetric { lu.factor_symmetric() } else { lu.factor() };
        let exact = mats
            .iter()
            .map(|a| 1.0 / (real_norm1(a) * real_norm1(&a.partial_piv_lu().inverse())));
        let ratios: Vec<f64> = rcond.iter().zip(exact).map(|(r, e)| r / e).collect();
        for (l, ratio) in ratios.iter().enumerate() {
            assert!(*ratio >= 1.0 - 1e-12, "lane {l}: rcond {ratio}× the exact value");
        }
        ratios
    }

    #[test]
    fn estimate_is_close_for_random_dense_systems() {
        // The estimate is a lower bound on ‖A⁻¹‖, so rcond never falls below the exact value.
        // On 320 random systems per size (n = 4 … 40) the worst estimate came within 4× of the
        // exact ‖A⁻¹‖ (from e/2n, as LAPACK starts, within 2.1×).
        let n = 20;
        let mut seed = 2024_u64;
        let mut rnd = || uniform(&mut seed);
        let mut worst = 1.0_f64;
        for _ in 0..4 {
            let mats: Vec<Mat<c64>> = (0..LANES)
                .map(|_| Mat::<c64>::from_fn(n, n, |_, _| c64::new(rnd(), rnd())))
                .collect();
            for ratio in rcond_over_exact(&mats, false) {
                worst = worst.max(ratio);
            }
        }
        assert!(worst < 5.0, "worst overestimate of rcond: {worst}×");
    }

    /// A complex symmetric system like an interface matrix Z = B Y Bᵀ + K_j⁻¹: receptances of
    /// `3n` modes with 2 % damping at ω, plus a joint compliance on the diagonal.
    fn interface_like(n: usize, omega: f64, seed: &mut u64) -> Mat<c64> {
        let modes = 3 * n;
        let shapes = Mat::<f64>::from_fn(n, modes, |_, _| uniform(seed));
        let mut z = Mat::<c64>::zeros(n, n);
        for r in 0..modes {
            let wr = 100.0 * (1.0 + r as f64) * (1.0 + 0.3 * uniform(seed));
            let h = c64::new(wr * wr - omega * omega, 0.04 * omega * wr).inv();
            for i in 0..n {
                for j in 0..n {
                    z[(i, j)] += h * shapes[(i, r)] * shapes[(j, r)];
                }
            }
        }
        // A joint about 10⁴ times stiffer than the first mode (unit modal masses).
        for i in 0..n {
            z[(i, i)] += c64::new(1e-8 * (1.5 + uniform(seed)), 1e-9 * uniform(seed));
        }
        z
    }

    /// Eight batches of 20 × 20 interface-like systems on lines between, near and at the
    /// modes' frequencies.
    fn interface_batches() -> Vec<Vec<Mat<c64>>> {
        let mut seed = 77_u64;
        (0..8)
            .map(|batch| {
                (0..LANES)
                    .map(|l| {
                        let omega = 100.0 * (1.0 + (batch * LANES + l) as f64 * 0.9);
                        interface_like(20, omega, &mut seed)
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn estimate_is_close_for_interface_like_systems() {
        // Lines between, near and at the modes' frequencies. These 64 come within 2.05× of the
        // exact ‖A⁻¹‖ (geometric mean 1.11×); the bounds are the worst and mean seen on 320 such
        // systems per size, n = 4 … 40 (2.9×, 1.20×), rounded up.
        let (mut worst, mut log_sum, mut count) = (1.0_f64, 0.0, 0);
        for mats in interface_batches() {
            for ratio in rcond_over_exact(&mats, true) {
                worst = worst.max(ratio);
                log_sum += ratio.ln();
                count += 1;
            }
        }
        let mean = (log_sum / count as f64).exp();
        assert!(
            worst <= 3.0 && mean <= 1.25,
            "rcond over the exact: worst {worst}×, mean {mean}×"
        );
    }

    /// Each lane's rcond, factored together by `factor_symmetric` with `estimate`.
    fn rcond_by(mats: &[Mat<c64>], estimate: ConditionEstimate) -> [f64; LANES] {
        let mut lu = BatchLu::new(mats[0].nrows());
        lu.set_condition_estimate(estimate);
        for (l, a) in mats.iter().enumerate() {
            load(&mut lu, l, a);
        }
        lu.factor_symmetric()
    }

    #[test]
    fn first_probe_is_hagers_first_step() {
        use faer::linalg::solvers::DenseSolveCore;
        // The first probe's estimate is the norm of one column of A⁻¹: a lower bound on
        // ‖A⁻¹‖ (rcond at least the exact value), never above Hager–Higham's (which only
        // climbs from it), and equal to it where that converges at its first vertex. On these
        // 64 interface-like lines it equals Hager–Higham's on 39 and comes within 4.1× of the
        // exact ‖A⁻¹‖ (geometric mean 1.39×; Hager–Higham's 2.05× and 1.11×, see above).
        let (mut worst, mut log_sum, mut count, mut equal) = (1.0_f64, 0.0, 0, 0);
        for (batch, mats) in interface_batches().into_iter().enumerate() {
            let first = rcond_by(&mats, ConditionEstimate::FirstProbe);
            let hager = rcond_by(&mats, ConditionEstimate::HagerHigham);
            for (l, a) in mats.iter().enumerate() {
                let exact = 1.0 / (real_norm1(a) * real_norm1(&a.partial_piv_lu().inverse()));
                assert!(
                    first[l] >= hager[l],
                    "batch {batch} lane {l}: {} < {}",
                    first[l],
                    hager[l]
                );
                assert!(
                    first[l] >= exact * (1.0 - 1e-12),
                    "batch {batch} lane {l}: below the exact"
                );
                equal += usize::from(first[l] == hager[l]);
                worst = worst.max(first[l] / exact);
                log_sum += (first[l] / exact).ln();
                count += 1;
            }
        }
        let mean = (log_sum / count as f64).exp();
        assert!(equal >= 32, "equal to Hager–Higham's on {equal} of {count} lines");
        assert!(
            worst <= 5.0 && mean <= 1.5,
            "first probe's rcond over the exact: worst {worst}×, mean {mean}×"
        );
    }

    #[test]
    fn first_probe_changes_only_the_estimate() {
        // Same factors and solutions bit for bit; a singular lane is still flagged with 0.
        let n = 12;
        let mut seed = 5_u64;
        let mut hager = random_batch(n, &mut seed);
        for j in 0..n {
            // Lane 3 singular: its last row zero, so its last pivot is exactly zero.
            hager.re[(n - 1) * n + j].0[3] = 0.0;
            hager.im[(n - 1) * n + j].0[3] = 0.0;
        }
        let mut first = hager.clone();
        first.set_condition_estimate(ConditionEstimate::FirstProbe);
        assert_eq!(first.condition_estimate(), ConditionEstimate::FirstProbe);
        let (rc_hager, rc_first) = (hager.factor(), first.factor());
        assert_eq!(rc_first[3], 0.0, "the singular lane");
        assert_eq!(rc_hager[3], 0.0, "the singular lane");
        let (mut br, mut bi) = (random_lanes(n, &mut seed), random_lanes(n, &mut seed));
        let (mut cr, mut ci) = (br.clone(), bi.clone());
        hager.solve_in_place(&mut br, &mut bi, 1);
        first.solve_in_place(&mut cr, &mut ci, 1);
        for l in (0..LANES).filter(|&l| l != 3) {
            assert!(rc_first[l] >= rc_hager[l] && rc_first[l] > 0.0, "lane {l}");
            for e in 0..n {
                assert_eq!((br[e][l], bi[e][l]), (cr[e][l], ci[e][l]), "lane {l} entry {e}");
            }
        }
    }

    #[test]
    fn unfused_build_matches_the_fused_one_to_rounding() {
        // CPUs without FMA run the `FUSED = false` build; it differs from the fused one only in
        // rounding (the same operations, each product rounded before its sum).
        let n = 12;
        let mut seed = 7_u64;
        let mut fused = random_batch(n, &mut seed);
        let mut unfused = fused.clone();
        let (mut br, mut bi) = (random_lanes(n, &mut seed), random_lanes(n, &mut seed));
        let (mut cr, mut ci) = (br.clone(), bi.clone());
        let rc_fused = fused.factor_inline::<true>(false);
        fused.solve_in_place_inline::<true>(&mut br, &mut bi, 1);
        let rc_unfused = unfused.factor_inline::<false>(false);
        unfused.solve_in_place_inline::<false>(&mut cr, &mut ci, 1);
        for l in 0..LANES {
            assert!(
                (rc_fused[l] - rc_unfused[l]).abs() <= 1e-10 * rc_fused[l],
                "rcond of lane {l}"
            );
            let norm: f64 = (0..n).map(|e| br[e][l].hypot(bi[e][l])).fold(0.0, f64::max);
            for e in 0..n {
                let d = (br[e][l] - cr[e][l]).hypot(bi[e][l] - ci[e][l]);
                // Random 12 × 12 systems have condition numbers of about 10²: 1e-12 is
                // thousands of unit roundoffs of slack, and a wrong operation would be O(1).
                assert!(d <= 1e-12 * norm, "lane {l}, entry {e}: {d}");
            }
        }
    }

    /// A batch of random dense n × n systems, a different one per lane.
    fn random_batch(n: usize, seed: &mut u64) -> BatchLu {
        let mut lu = BatchLu::new(n);
        for l in 0..LANES {
            let a = Mat::<c64>::from_fn(n, n, |_, _| c64::new(uniform(seed), uniform(seed)));
            load(&mut lu, l, &a);
        }
        lu
    }

    /// `len` random lane vectors.
    fn random_lanes(len: usize, seed: &mut u64) -> Vec<Lanes> {
        (0..len).map(|_| std::array::from_fn(|_| uniform(seed))).collect()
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
    fn one_entry_at_a_time_gives_a_tiles_bits() {
        // With 256-bit vectors `dot_tile` sums a tile's entries one at a time; every entry must
        // keep its bits, in both builds and conjugated or not.
        let (len, mut seed) = (11, 0xd07_u64);
        let line = |seed: &mut u64| Line(std::array::from_fn(|_| uniform(seed)));
        let vec = |seed: &mut u64| (0..len).map(|_| line(seed)).collect::<Vec<_>>();
        let (br, bi) = (vec(&mut seed), vec(&mut seed));
        let a: Vec<(Vec<Line>, Vec<Line>)> = (0..TILE).map(|_| (vec(&mut seed), vec(&mut seed))).collect();
        let z: ([Lanes; TILE], [Lanes; TILE]) = (
            std::array::from_fn(|_| line(&mut seed).0),
            std::array::from_fn(|_| line(&mut seed).0),
        );
        let tile: [(&[Line], &[Line]); TILE] = std::array::from_fn(|t| (&a[t].0[..], &a[t].1[..]));
        let bits = |v: Lanes| v.map(f64::to_bits);
        type Kernel<const T: usize> =
            fn(([Lanes; T], [Lanes; T]), (&[Line], &[Line]), [(&[Line], &[Line]); T]) -> ([Lanes; T], [Lanes; T]);
        let builds: [(Kernel<TILE>, Kernel<1>); 4] = [
            (dot_entries::<TILE, true, false>, dot_entries::<1, true, false>),
            (dot_entries::<TILE, true, true>, dot_entries::<1, true, true>),
            (dot_entries::<TILE, false, false>, dot_entries::<1, false, false>),
            (dot_entries::<TILE, false, true>, dot_entries::<1, false, true>),
        ];
        for (b, (whole, single)) in builds.iter().enumerate() {
            let (wr, wi) = whole(z, (&br, &bi), tile);
            for t in 0..TILE {
                let ([r], [i]) = single(([z.0[t]], [z.1[t]]), (&br, &bi), [tile[t]]);
                assert_eq!((bits(r), bits(i)), (bits(wr[t]), bits(wi[t])), "build {b}, entry {t}");
            }
        }
        // And the value: entry 2, lane 5 of z − Σ a b (unconjugated), summed apart.
        let (mut want_re, l) = (z.0[2][5], 5);
        for p in 0..len {
            want_re -= a[2].0[p].0[l] * br[p].0[l] - a[2].1[p].0[l] * bi[p].0[l];
        }
        let got = builds[0].0(z, (&br, &bi), tile).0[2][l];
        assert!((got - want_re).abs() <= 1e-14 * len as f64, "{got} vs {want_re}");
    }

    /// The estimator's probes skip the tiles of leading zeros in L⁻¹: every value must equal
    /// the full sweep's (`==`, so that only the sign of a zero may differ).
    #[test]
    fn skipping_leading_zero_tiles_changes_no_value() {
        let mut seed = 23;
        for n in [5, 9, 20] {
            let mut lu = random_batch(n, &mut seed);
            lu.factor();
            for first in 0..n {
                // Each lane's unit vector at or below row `first`, real or imaginary.
                for (r, m) in lu.x_re.iter_mut().zip(lu.x_im.iter_mut()) {
                    (r.0, m.0) = (ZERO, ZERO);
                }
                for l in 0..LANES {
                    let at = first + (l * 7) % (n - first);
                    let part = if l % 2 == 0 { &mut lu.x_re } else { &mut lu.x_im };
                    part[at].0[l] = 1.0;
                }
                let (x_re, x_im) = (lu.x_re.clone(), lu.x_im.clone());
                lu.substitute::<true>(0);
                let full = (lu.x_re.clone(), lu.x_im.clone());
                (lu.x_re, lu.x_im) = (x_re, x_im);
                lu.substitute::<true>(first / TILE * TILE);
                assert!(
                    lu.x_re == full.0 && lu.x_im == full.1,
                    "n = {n}, first non-zero row {first}"
                );
            }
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

    /// Solves each lane's system for `rhs` after `factor` (or `factor_symmetric`), one
    /// solution per lane.
    fn solve_lanes(lu: &mut BatchLu, rhs: &Mat<c64>) -> Vec<Mat<c64>> {
        let n = lu.size();
        let mut br: Vec<Lanes> = (0..n).map(|i| [rhs[(i, 0)].re; LANES]).collect();
        let mut bi: Vec<Lanes> = (0..n).map(|i| [rhs[(i, 0)].im; LANES]).collect();
        lu.solve_in_place(&mut br, &mut bi, 1);
        (0..LANES)
            .map(|l| Mat::<c64>::from_fn(n, 1, |i, _| c64::new(br[i][l], bi[i][l])))
            .collect()
    }

    /// A random complex symmetric matrix: "random" (with a zero first diagonal entry, so that
    /// rows move from the first column on), "dominant" (diagonally dominant, so no row moves)
    /// or "late exchange" (dominant but for row and column n/2, zero except where they meet
    /// n/2 + 1: its reduced diagonal stays zero, so every lane exchanges there).
    fn symmetric_matrix(n: usize, kind: &str, seed: &mut u64) -> Mat<c64> {
        let mut a = Mat::<c64>::zeros(n, n);
        for i in 0..n {
            for j in 0..=i {
                let v = c64::new(uniform(seed), uniform(seed));
                (a[(i, j)], a[(j, i)]) = (v, v);
            }
        }
        if kind != "random" {
            for i in 0..n {
                a[(i, i)] += c64::new(2.0 * n as f64, -(n as f64));
            }
        }
        if kind == "random" && n > 1 {
            a[(0, 0)] = c64::new(0.0, 0.0);
        }
        if kind == "late exchange" && n > 2 {
            let k = n / 2;
            for j in 0..n {
                (a[(k, j)], a[(j, k)]) = (c64::new(0.0, 0.0), c64::new(0.0, 0.0));
            }
            let c = c64::new(n as f64, 0.5);
            (a[(k, k + 1)], a[(k + 1, k)]) = (c, c);
        }
        a
    }

    #[test]
    fn symmetric_factorisation_pivots_alike_and_agrees_to_rounding() {
        // Three kinds of complex symmetric lanes: diagonally dominant (no row ever moves, every
        // row of U is mirrored), dominant but with a tiny diagonal entry half-way down (every
        // lane exchanges rows there, so mirroring stops mid-way), and random (lanes exchange
        // rows differently, from the first column on).
        let mut seed = 0x51_u64;
        for n in [1, 2, 5, 8, 20] {
            for kind in ["dominant", "late exchange", "random"] {
                let mats: Vec<Mat<c64>> = (0..LANES).map(|_| symmetric_matrix(n, kind, &mut seed)).collect();
                let mut general = BatchLu::new(n);
                for (l, a) in mats.iter().enumerate() {
                    load(&mut general, l, a);
                }
                let mut symmetric = general.clone();
                let rc_general = general.factor();
                let rc_symmetric = symmetric.factor_symmetric();
                let what = format!("n = {n}, {kind}");
                assert_eq!(general.perm, symmetric.perm, "{what}: pivots");
                if kind == "late exchange" && n > 2 {
                    assert!(symmetric.perm[n / 2].iter().all(|&p| p != n / 2), "{what}: no exchange");
                }
                let rhs = Mat::<c64>::from_fn(n, 1, |i, _| c64::new(1.0 + i as f64, 0.5 - i as f64));
                let (x_general, x_symmetric) = (solve_lanes(&mut general, &rhs), solve_lanes(&mut symmetric, &rhs));
                for (l, a) in mats.iter().enumerate() {
                    // The residual against the matrix itself, relative to ‖A‖ ‖x‖: backward
                    // stable to a few hundred ulps at n = 20.
                    let x = &x_symmetric[l];
                    let residual = (a * x - &rhs).norm_max();
                    let scale = real_norm1(a) * x.norm_max();
                    assert!(residual <= 1e-13 * scale, "{what}, lane {l}: residual {residual:e}");
                    let gap = (x - &x_general[l]).norm_max() / x.norm_max();
                    // Both solve the same system; they differ by rounding amplified by κ.
                    let kappa = 1.0 / rc_general[l];
                    assert!(
                        gap <= 1e-14 * kappa.max(1.0),
                        "{what}, lane {l}: gap {gap:e}, κ {kappa:e}"
                    );
                    let rc_gap = (rc_symmetric[l] - rc_general[l]).abs() / rc_general[l];
                    assert!(
                        rc_gap <= 1e-9,
                        "{what}, lane {l}: rcond {} vs {}",
                        rc_symmetric[l],
                        rc_general[l]
                    );
                }
            }
        }
    }

    #[test]
    fn the_diagonal_stays_the_pivot_down_to_the_threshold() {
        // A = [a 1; 1 1]: weighted, the diagonal counts |a|²/|a| = |a| against 1²/1 = 1 below
        // it, so it stays while |a| ≥ τ² = 0.01 (the equilibrated matrix [1 1/√a; 1/√a 1]
        // keeps its pivot 1 while 1/√a ≤ 1/τ). Strict partial pivoting would exchange for
        // every |a| < 1. One batch, one a per lane, each decided alone.
        let tau2 = PIVOT_THRESHOLD * PIVOT_THRESHOLD;
        let diagonals = [0.9, 0.5, 2.0 * tau2, 1.01 * tau2, 0.99 * tau2, 0.5 * tau2, 0.0, 1e-9];
        let mut lu = BatchLu::new(2);
        let mats: Vec<Mat<c64>> = diagonals
            .iter()
            .map(|&a| Mat::from_fn(2, 2, |i, j| c64::new(if i + j == 0 { a } else { 1.0 }, 0.0)))
            .collect();
        for (l, a) in mats.iter().enumerate() {
            load(&mut lu, l, a);
        }
        let rcond = lu.factor_symmetric();
        let rhs = Mat::<c64>::from_fn(2, 1, |i, _| c64::new(1.0 + i as f64, -1.0));
        let x = solve_lanes(&mut lu, &rhs);
        for (l, &a) in diagonals.iter().enumerate() {
            let kept = a >= tau2;
            assert_eq!(lu.perm[0][l], if kept { 0 } else { 1 }, "a = {a:e}");
            let residual = (&mats[l] * &x[l] - &rhs).norm_max();
            // Kept at a = 2τ², the multiplier is 1/a = 50 (10 in the equilibrated matrix).
            assert!(residual <= 1e-14 * real_norm1(&mats[l]) * x[l].norm_max(), "a = {a:e}");
            assert!(rcond[l] > 0.0, "a = {a:e}: A is not singular");
        }
    }

    #[test]
    fn pivots_do_not_depend_on_the_units_of_the_dofs() {
        // D A D with D a diagonal of powers of two (exact: metres against millimetres, newtons
        // against kilonewtons, up to 2^±20) pivots as A does, and its solution is D⁻¹ x, bit for
        // bit: every term of an entry scales by the same d_i d_j. Strict partial pivoting on
        // these scaled matrices picks other rows. (A zero diagonal has no scale to undo: such
        // a row is weighted 1, so these matrices have none.)
        let n = 12;
        let mut seed = 0x5ca1e_u64;
        let mut lu = BatchLu::new(n);
        let mut scaled = BatchLu::new(n);
        let mut scales = Vec::new();
        for l in 0..LANES {
            let mut a = symmetric_matrix(n, if l % 2 == 0 { "random" } else { "dominant" }, &mut seed);
            a[(0, 0)] = c64::new(0.1, uniform(&mut seed));
            let d: Vec<f64> = (0..n).map(|_| 2f64.powi((40.0 * uniform(&mut seed)) as i32)).collect();
            load(&mut lu, l, &a);
            load(&mut scaled, l, &Mat::from_fn(n, n, |i, j| a[(i, j)] * (d[i] * d[j])));
            scales.push(d);
        }
        lu.factor();
        scaled.factor();
        assert_eq!(lu.perm, scaled.perm);
        assert!(
            lu.perm.iter().enumerate().any(|(k, p)| p.iter().any(|&q| q != k)),
            "rows should move"
        );
        let rhs = Mat::<c64>::from_fn(n, 1, |i, _| c64::new(1.0, i as f64));
        let x = solve_lanes(&mut lu, &rhs);
        // D A D y = D b in each lane (lanes are independent), so D y is x.
        let mut yr: Vec<Lanes> = (0..n)
            .map(|i| std::array::from_fn(|l| rhs[(i, 0)].re * scales[l][i]))
            .collect();
        let mut yi: Vec<Lanes> = (0..n)
            .map(|i| std::array::from_fn(|l| rhs[(i, 0)].im * scales[l][i]))
            .collect();
        scaled.solve_in_place(&mut yr, &mut yi, 1);
        for (l, d) in scales.iter().enumerate() {
            for i in 0..n {
                let back = c64::new(yr[i][l], yi[i][l]) * d[i];
                assert_eq!(back.re.to_bits(), x[l][(i, 0)].re.to_bits(), "lane {l}, entry {i}");
                assert_eq!(back.im.to_bits(), x[l][(i, 0)].im.to_bits(), "lane {l}, entry {i}");
            }
        }
    }

    #[test]
    fn pivots_at_the_threshold_stay_backward_stable() {
        // Near the threshold's worst case: every diagonal of modulus 1.05 τ times the largest
        // off-diagonal one, so the first pivot is kept with multipliers up to 1/(1.05 τ) ≈ 9.5
        // where strict partial pivoting would exchange. Random complex symmetric and
        // non-symmetric matrices, n up to 24: the residual stays at rounding relative to
        // ‖A‖ ‖x‖.
        let mut seed = 0x7a0_u64;
        let (mut worst, mut kept, mut lanes): (f64, usize, usize) = (0.0, 0, 0);
        for n in [4, 8, 16, 20, 24] {
            for symmetric in [true, false] {
                let mut lu = BatchLu::new(n);
                let mut mats = Vec::new();
                for l in 0..LANES {
                    let mut a = Mat::<c64>::from_fn(n, n, |_, _| c64::new(uniform(&mut seed), uniform(&mut seed)));
                    if symmetric {
                        a = Mat::from_fn(n, n, |i, j| if i <= j { a[(i, j)] } else { a[(j, i)] });
                    }
                    let off = (0..n * n)
                        .filter(|e| e / n != e % n)
                        .map(|e| a[(e / n, e % n)].norm())
                        .fold(0.0, f64::max);
                    for i in 0..n {
                        a[(i, i)] = a[(i, i)] * (1.05 * PIVOT_THRESHOLD * off / a[(i, i)].norm());
                    }
                    load(&mut lu, l, &a);
                    mats.push(a);
                }
                if symmetric {
                    lu.factor_symmetric();
                } else {
                    lu.factor();
                }
                let rhs = Mat::<c64>::from_fn(n, 1, |i, _| c64::new(0.5 - i as f64, 1.0));
                let x = solve_lanes(&mut lu, &rhs);
                kept += (0..LANES).filter(|&l| lu.perm[0][l] == 0).count();
                lanes += LANES;
                for (a, x) in mats.iter().zip(&x) {
                    let backward = (a * x - &rhs).norm_max() / (real_norm1(a) * x.norm_max());
                    worst = worst.max(backward);
                }
            }
        }
        assert_eq!(kept, lanes, "every lane should keep its first pivot");
        // 8.7e-16 measured: a few ulps, as partial pivoting typically gives.
        assert!(worst <= 1e-13, "worst backward error {worst:e}");
    }

    /// A batch mixing `symmetric_matrix`'s three kinds of lane.
    const MIXED_KINDS: [&str; LANES] = [
        "dominant",
        "late exchange",
        "random",
        "dominant",
        "random",
        "late exchange",
        "dominant",
        "random",
    ];

    #[test]
    fn symmetric_lanes_get_what_they_would_get_alone() {
        // Lanes that never move rows (mirrored throughout), move them half-way, or from the
        // start, in one batch: the mixed steps select per lane, so every lane's bits match the
        // lane factored alone.
        let n = 9;
        let mut seed = 0xa11_u64;
        let kinds = MIXED_KINDS;
        let mats: Vec<Mat<c64>> = kinds.iter().map(|k| symmetric_matrix(n, k, &mut seed)).collect();
        let rhs: Vec<Lanes> = (0..n).map(|i| [1.0 + i as f64; LANES]).collect();
        let run = |lanes: &[&Mat<c64>]| {
            let mut lu = BatchLu::new(n);
            for (l, a) in lanes.iter().enumerate() {
                load(&mut lu, l, a);
            }
            let rcond = lu.factor_symmetric();
            let (mut br, mut bi) = (rhs.clone(), vec![ZERO; n]);
            lu.solve_in_place(&mut br, &mut bi, 1);
            (rcond, br, bi, lu.perm.clone())
        };
        let (rcond, br, bi, perm) = run(&mats.iter().collect::<Vec<_>>());
        let moved_at = |l: usize| (0..n).find(|&k| perm[k][l] != k);
        assert_eq!(moved_at(0), None, "a dominant lane should keep its rows");
        assert_eq!(moved_at(1), Some(n / 2), "the late lane should exchange half-way");
        assert!(
            moved_at(2).is_some_and(|k| k < n / 2),
            "a random lane should exchange early"
        );
        for (l, a) in mats.iter().enumerate() {
            let (rc_alone, br_alone, bi_alone, _) = run(&[a; LANES]);
            assert_eq!(bits(rcond[l]), bits(rc_alone[0]), "rcond of lane {l} ({})", kinds[l]);
            for e in 0..n {
                assert_eq!(bits(br[e][l]), bits(br_alone[e][0]), "lane {l}, entry {e} (re)");
                assert_eq!(bits(bi[e][l]), bits(bi_alone[e][0]), "lane {l}, entry {e} (im)");
            }
        }
    }

    #[test]
    fn symmetric_factorisation_reads_the_upper_triangle_only() {
        // NaN below the diagonal changes no bit of the factors' use, whether the lanes keep
        // their rows, exchange them half-way or from the start, or mix all three.
        let mut seed = 0x0ff_u64;
        for n in [1, 2, 5, 9, 20] {
            for kinds in [
                ["dominant"; LANES],
                ["late exchange"; LANES],
                ["random"; LANES],
                MIXED_KINDS,
            ] {
                let mut full = BatchLu::new(n);
                for (l, kind) in kinds.iter().enumerate() {
                    load(&mut full, l, &symmetric_matrix(n, kind, &mut seed));
                }
                let mut upper = full.clone();
                for i in 0..n {
                    for j in 0..i {
                        upper.set_lanes(i, j, [f64::NAN; LANES], [f64::NAN; LANES]);
                    }
                }
                let what = format!("n = {n}, {}", if kinds == MIXED_KINDS { "mixed" } else { kinds[0] });
                let (rc_full, rc_upper) = (full.factor_symmetric(), upper.factor_symmetric());
                assert_eq!(rc_full.map(bits), rc_upper.map(bits), "{what}: rcond");
                assert_eq!(full.perm, upper.perm, "{what}: pivots");
                assert!(rc_upper.iter().all(|&r| r > 0.0), "{what}: rcond {rc_upper:?}");
                let rhs: Vec<Lanes> = (0..n).map(|i| [1.0 + i as f64; LANES]).collect();
                let solve = |lu: &mut BatchLu| {
                    let (mut br, mut bi) = (rhs.clone(), vec![ZERO; n]);
                    lu.solve_in_place(&mut br, &mut bi, 1);
                    (br, bi)
                };
                let (x_full, x_upper) = (solve(&mut full), solve(&mut upper));
                for e in 0..n {
                    assert_eq!(x_full.0[e].map(bits), x_upper.0[e].map(bits), "{what}, entry {e} (re)");
                    assert_eq!(x_full.1[e].map(bits), x_upper.1[e].map(bits), "{what}, entry {e} (im)");
                }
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
        // Complex symmetric systems through `factor_symmetric`: every lane L D Lᵀ (the
        // conjugated solve only), and mixed with lanes that exchange rows (both solves).
        let mut sym_seed = 5_u64;
        let dominant: Vec<Mat<c64>> = (0..LANES)
            .map(|_| symmetric_matrix(n, "dominant", &mut sym_seed))
            .collect();
        let mixed: Vec<Mat<c64>> = (0..LANES)
            .map(|l| symmetric_matrix(n, if l % 3 == 1 { "random" } else { "dominant" }, &mut sym_seed))
            .collect();
        // Uniform and per-lane permutations both: all lanes alike, then all different.
        // With `factor_symmetric`, how many lanes factor as L D Lᵀ.
        let cases: [(Vec<&Mat<c64>>, Option<usize>); 4] = [
            (vec![&mats[0]; LANES], None),
            (mats.iter().collect(), None),
            (dominant.iter().collect(), Some(LANES)),
            (mixed.iter().collect(), Some(LANES - 3)),
        ];
        for (lanes, ldlt_count) in cases {
            let mut lu = BatchLu::new(n);
            for (l, a) in lanes.iter().enumerate() {
                load(&mut lu, l, a);
            }
            if let Some(expected) = ldlt_count {
                lu.factor_symmetric();
                let ldlt = lu.ldlt_lanes();
                assert_eq!(ldlt.iter().filter(|&&l| l).count(), expected, "{ldlt:?}");
            } else {
                lu.factor();
            }
            for i in 0..n {
                lu.x_re[i] = Line([b[(i, 0)].re; LANES]);
                lu.x_im[i] = Line([b[(i, 0)].im; LANES]);
            }
            lu.solve_adjoint::<true>();
            for (l, a) in lanes.iter().enumerate() {
                let x = a.adjoint().partial_piv_lu().solve(&b);
                for i in 0..n {
                    let got = c64::new(lu.x_re[i].0[l], lu.x_im[i].0[l]);
                    assert!((got - x[(i, 0)]).norm() < 1e-12 * x.norm_l2(), "lane {l}, entry {i}");
                }
            }
        }
    }

    #[test]
    fn dispatched_and_baseline_code_give_the_same_bits() {
        // `factor` and `solve_in_place` run under `simd::dispatch_fused` (the fused build with
        // AVX-512 or AVX2 on CPUs that have them); the `_inline` bodies called from here
        // compile for the baseline target (SSE2, `mul_add` as a correctly rounded library call).
        let n = 9;
        let mut seed = 99_u64;
        let mut lu = random_batch(n, &mut seed);
        let (mut br, mut bi) = (random_lanes(n * 3, &mut seed), random_lanes(n * 3, &mut seed));
        let mut baseline = lu.clone();
        let (mut cr, mut ci) = (br.clone(), bi.clone());
        let rc = lu.factor();
        lu.solve_in_place(&mut br, &mut bi, 3);
        // The build the dispatcher runs: the unfused one at the baseline level (`RCSA_ISA`).
        let rc_base = if crate::instruction_set() == crate::InstructionSet::Baseline {
            let rc = baseline.factor_inline::<false>(false);
            baseline.solve_in_place_inline::<false>(&mut cr, &mut ci, 3);
            rc
        } else {
            let rc = baseline.factor_inline::<true>(false);
            baseline.solve_in_place_inline::<true>(&mut cr, &mut ci, 3);
            rc
        };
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
    fn symmetric_factors_that_overflow_give_zero_rcond() {
        // [a b b; b 1 1; b 1 1] with a = 1e190, b = 1e250: ‖A‖₁ is finite, every squared
        // modulus of the first column overflows (so no weight applies and the diagonal, first,
        // stays the pivot), and the reduced column 1 − b²/a is −inf: flagged on both paths,
        // identity lanes are not.
        let (a, b) = (1e190, 1e250);
        let m = [[a, b, b], [b, 1.0, 1.0], [b, 1.0, 1.0]];
        for symmetric in [false, true] {
            let mut lu = BatchLu::new(3);
            for l in 0..LANES {
                lu.set_identity(l);
            }
            for (i, row) in m.iter().enumerate() {
                for (j, &v) in row.iter().enumerate() {
                    lu.set(4, i, j, c64::new(v, 0.0));
                }
            }
            let rcond = if symmetric { lu.factor_symmetric() } else { lu.factor() };
            assert_eq!(lu.ldlt_lanes()[4], symmetric, "the diagonal stays the pivot");
            assert_eq!(rcond[4], 0.0, "symmetric: {symmetric}");
            assert!(rcond.iter().enumerate().all(|(l, &r)| l == 4 || r == 1.0), "{rcond:?}");
        }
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
