//! The reciprocal condition estimate: adjoint solves for Hager–Higham's iteration.

use super::*;

impl BatchLu {
    /// x ← A⁻ᴴ x. A lane factored as A = L D Lᵀ ([`BatchLu::ldlt_lanes`]) takes
    /// conj(A⁻¹ conj x), since Aᴴ = conj(A): the factors the probes use, and no Lᵀ. The other
    /// lanes take P A = L U, Aᴴ = Uᴴ Lᴴ P (then P x = Lᴴ⁻¹ Uᴴ⁻¹ b). A batch with both kinds
    /// computes both, and each lane takes its own, so its bits do not depend on the others.
    #[inline(always)]
    pub(super) fn solve_adjoint<const FUSED: bool>(&mut self) {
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
    pub(super) fn solve_conjugate<const FUSED: bool>(&mut self) {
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
    pub(super) fn solve_adjoint_lu<const FUSED: bool>(&mut self) {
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
    pub(super) fn solve_probe<const FUSED: bool>(&mut self) {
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
    pub(super) fn inverse_norm_estimate<const FUSED: bool>(&mut self) -> Lanes {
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
