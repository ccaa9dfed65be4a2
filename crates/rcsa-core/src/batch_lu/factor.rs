//! The factorisation: Crout-order elimination with threshold pivoting per lane, and its
//! symmetric variant.

use super::*;

impl BatchLu {
    /// Factors every lane in place and returns each lane's reciprocal condition estimate
    /// 1 / (‖A‖ ‖A⁻¹‖): 0 when singular or not finite, 1 for n = 0.
    ///
    /// The norm is the 1-norm of A as a real 2n × 2n operator, ‖A‖ = max_j Σ_i |Re a_ij| +
    /// |Im a_ij|, which is within a factor √2 of the complex 1-norm either way (so the
    /// condition numbers agree within a factor 2). It needs neither square roots nor divisions,
    /// which complex moduli would.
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

    pub(super) fn factor_dispatched(&mut self, symmetric: bool) -> [f64; LANES] {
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
        // ‖A‖ column by column, each sum one chain of additions in row order, vectorised across
        // lanes.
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
    pub(super) fn store_lower<const FUSED: bool>(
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
    pub(super) fn column_tile<const T: usize, const FUSED: bool>(
        &mut self,
        i0: usize,
        k: usize,
    ) -> ([Lanes; T], [Lanes; T]) {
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
    pub(super) fn row_tile<const T: usize, const FUSED: bool>(&mut self, k: usize, j0: usize, spread: &mut Lanes) {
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
    pub(super) fn pivot(&mut self, k: usize, search: PivotSearch, singular: &mut [bool; LANES]) -> [usize; LANES] {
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
    pub(super) fn fill_for_exchange(&mut self, k: usize) {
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
    pub fn inverse_pivot(&self, k: usize) -> ComplexLanes {
        ComplexLanes {
            re: self.inv_re[k].0,
            im: self.inv_im[k].0,
        }
    }
}

/// Per lane, the diagonal's and the first largest weighted magnitude |z_ik|² · w_i of column k
/// from the diagonal down, as a scalar search would pick it, fed one row at a time in order.
#[derive(Debug, Clone, Copy)]
pub(super) struct PivotSearch {
    k: usize,
    diagonal: Lanes,
    best: Lanes,
    row: Lanes,
}

impl PivotSearch {
    #[inline(always)]
    pub(super) fn new(k: usize) -> Self {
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
    pub(super) fn see(&mut self, i: usize, mag: Lanes) {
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
pub(super) fn swap_lane(m: (&mut [Line], &mut [Line]), l: usize, a: usize, b: usize) {
    for part in [m.0, m.1] {
        let t = part[a].0[l];
        part[a].0[l] = part[b].0[l];
        part[b].0[l] = t;
    }
}
