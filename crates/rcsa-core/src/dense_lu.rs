//! Small dense complex LU (partial pivoting) with a preallocated workspace and a Hager–Higham
//! estimate of the reciprocal 1-norm condition number: the per-frequency interface solve.
//!
//! Interface systems are tiny (3–6 DOFs per pair, a few pairs) and solved once per frequency
//! line, thousands of times per position. Measured with `cargo bench --bench per_position`
//! (20 constraints, 2000 lines): faer's LU and this plain row-major Doolittle kernel cost about
//! the same (30–32 ms); keeping the kernel here let the solve reuse reciprocal pivots and avoid
//! `hypot`, which brought it to 21–23 ms. Whether faer's LU with the same estimator changes would
//! match it was not measured. faer remains the solver for everything large.

use faer::MatMut;

use crate::c64;

/// Factorisation buffers for one matrix size, allocated once and reused per frequency.
#[derive(Debug, Clone)]
pub struct DenseLu {
    n: usize,
    /// Row-major matrix, overwritten by L (unit lower, below the diagonal) and U.
    lu: Vec<c64>,
    /// Row permutation: row i of the factors is row `perm[i]` of the matrix.
    perm: Vec<usize>,
    /// Reciprocals of U's diagonal: divisions dominate tiny solves otherwise.
    inv_diag: Vec<c64>,
    probe: Vec<c64>,
    scratch: Vec<c64>,
}

impl DenseLu {
    /// Buffers for `n × n` systems.
    pub fn new(n: usize) -> Self {
        Self {
            n,
            lu: vec![c64::new(0.0, 0.0); n * n],
            perm: (0..n).collect(),
            inv_diag: vec![c64::new(0.0, 0.0); n],
            probe: vec![c64::new(0.0, 0.0); n],
            scratch: vec![c64::new(0.0, 0.0); n],
        }
    }

    /// The system size n.
    pub fn size(&self) -> usize {
        self.n
    }

    /// The matrix to factor (a row-major view); fill it, then call [`DenseLu::factor`].
    pub fn matrix_mut(&mut self) -> MatMut<'_, c64> {
        MatMut::from_row_major_slice_mut(&mut self.lu, self.n, self.n)
    }

    /// Factors the matrix in place and returns its reciprocal condition estimate
    /// 1 / (‖A‖₁ ‖A⁻¹‖₁), 0 when singular or not finite.
    pub fn factor(&mut self) -> f64 {
        let n = self.n;
        if n == 0 {
            return 1.0;
        }
        let mut norm_a = 0.0f64;
        for j in 0..n {
            norm_a = norm_a.max((0..n).map(|i| abs(self.lu[i * n + j])).sum::<f64>());
        }
        if !norm_a.is_finite() {
            return 0.0;
        }
        for (i, p) in self.perm.iter_mut().enumerate() {
            *p = i;
        }
        for k in 0..n {
            let (mut piv, mut best) = (k, self.lu[k * n + k].norm_sqr());
            for i in k + 1..n {
                let v = self.lu[i * n + k].norm_sqr();
                if v > best {
                    piv = i;
                    best = v;
                }
            }
            if best == 0.0 {
                return 0.0;
            }
            if piv != k {
                for j in 0..n {
                    self.lu.swap(k * n + j, piv * n + j);
                }
                self.perm.swap(k, piv);
            }
            let inv = self.lu[k * n + k].inv();
            self.inv_diag[k] = inv;
            let (top, rest) = self.lu.split_at_mut((k + 1) * n);
            let pivot_row = &top[k * n..];
            for row in rest.chunks_exact_mut(n) {
                let l = row[k] * inv;
                row[k] = l;
                if l != c64::new(0.0, 0.0) {
                    for j in k + 1..n {
                        row[j] -= l * pivot_row[j];
                    }
                }
            }
        }
        if self.lu.iter().any(|z| !z.re.is_finite() || !z.im.is_finite()) {
            return 0.0;
        }
        let inv_norm = self.inverse_norm1_estimate();
        if !inv_norm.is_finite() || inv_norm == 0.0 || norm_a == 0.0 {
            return 0.0;
        }
        1.0 / (norm_a * inv_norm)
    }

    /// The matrix to factor as a row-major slice (`n²` entries); fill it, then [`DenseLu::factor`].
    pub fn matrix_slice_mut(&mut self) -> &mut [c64] {
        &mut self.lu
    }

    /// Solves A X = B in place for the factored A, with B row-major `n × k` in a slice.
    pub fn solve_row_major_in_place(&mut self, rhs: &mut [c64], k: usize) {
        let n = self.n;
        debug_assert_eq!(rhs.len(), n * k);
        for c in 0..k {
            for i in 0..n {
                self.probe[i] = rhs[self.perm[i] * k + c];
            }
            Self::substitute(n, &self.lu, &self.inv_diag, &mut self.probe);
            for i in 0..n {
                rhs[i * k + c] = self.probe[i];
            }
        }
    }

    /// Solves A X = B in place for the factored A (B is `n × k`, any layout).
    pub fn solve_in_place(&mut self, mut rhs: MatMut<'_, c64>) {
        for c in 0..rhs.ncols() {
            for i in 0..self.n {
                self.probe[i] = rhs[(self.perm[i], c)];
            }
            Self::substitute(self.n, &self.lu, &self.inv_diag, &mut self.probe);
            for i in 0..self.n {
                rhs[(i, c)] = self.probe[i];
            }
        }
    }

    /// x ← U⁻¹ L⁻¹ x for an already permuted x.
    fn substitute(n: usize, lu: &[c64], inv_diag: &[c64], x: &mut [c64]) {
        for i in 0..n {
            let row = &lu[i * n..i * n + i];
            let s: c64 = row.iter().zip(&x[..i]).map(|(a, b)| a * b).sum();
            x[i] -= s;
        }
        for i in (0..n).rev() {
            let row = &lu[i * n + i + 1..(i + 1) * n];
            let s: c64 = row.iter().zip(&x[i + 1..]).map(|(a, b)| a * b).sum();
            x[i] = (x[i] - s) * inv_diag[i];
        }
    }

    /// probe ← A⁻ᴴ probe, with P A = L U so Aᴴ = Uᴴ Lᴴ P (then P x = Lᴴ⁻¹ Uᴴ⁻¹ b).
    fn solve_adjoint(&mut self) {
        let (n, lu) = (self.n, &self.lu);
        let y = &mut self.probe;
        for i in 0..n {
            let mut s = y[i];
            for k in 0..i {
                s -= lu[k * n + i].conj() * y[k];
            }
            y[i] = s * self.inv_diag[i].conj();
        }
        for i in (0..n).rev() {
            let mut s = y[i];
            for k in i + 1..n {
                s -= lu[k * n + i].conj() * y[k];
            }
            y[i] = s;
        }
        // Undo the row permutation: A⁻ᴴ x = Pᵀ z, i.e. entry perm[i] takes z_i.
        self.scratch.copy_from_slice(y);
        for i in 0..n {
            y[self.perm[i]] = self.scratch[i];
        }
    }

    fn solve_probe(&mut self) {
        for i in 0..self.n {
            self.scratch[i] = self.probe[self.perm[i]];
        }
        self.probe.copy_from_slice(&self.scratch);
        Self::substitute(self.n, &self.lu, &self.inv_diag, &mut self.probe);
    }

    /// Hager (1984) / Higham (1988) 1-norm estimator of A⁻¹ using solves with A and Aᴴ.
    fn inverse_norm1_estimate(&mut self) -> f64 {
        let n = self.n;
        self.probe.iter_mut().for_each(|p| *p = c64::new(1.0 / n as f64, 0.0));
        let mut estimate = 0.0;
        let mut last_j = usize::MAX;
        for _ in 0..5 {
            self.solve_probe();
            let y_norm: f64 = self.probe.iter().map(|&z| abs(z)).sum();
            if y_norm <= estimate {
                break;
            }
            estimate = y_norm;
            for p in self.probe.iter_mut() {
                let a = abs(*p);
                *p = if a > 0.0 { *p / a } else { c64::new(1.0, 0.0) };
            }
            self.solve_adjoint();
            let (mut j, mut zmax) = (0, -1.0);
            for (i, z) in self.probe.iter().enumerate() {
                if z.norm_sqr() > zmax {
                    zmax = z.norm_sqr();
                    j = i;
                }
            }
            if j == last_j {
                break;
            }
            last_j = j;
            self.probe
                .iter_mut()
                .enumerate()
                .for_each(|(i, p)| *p = c64::new(if i == j { 1.0 } else { 0.0 }, 0.0));
        }
        estimate
    }
}

/// |z| without `hypot`'s overflow guard (a third of the solve time when it was used): interface
/// entries are receptances and compliances, far from the 1e±150 range where squaring overflows.
#[inline]
fn abs(z: c64) -> f64 {
    z.norm_sqr().sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;

    fn test_matrix(n: usize) -> Mat<c64> {
        Mat::<c64>::from_fn(n, n, |i, j| {
            c64::new(
                if i == j { 4.0 } else { 1.0 / (1.0 + i as f64 + j as f64) },
                0.3 * (i as f64 - j as f64),
            )
        })
    }

    #[test]
    fn solves_and_estimates_condition() {
        for n in [1, 2, 4, 9] {
            let a = test_matrix(n);
            let mut lu = DenseLu::new(n);
            lu.matrix_mut().copy_from(&a);
            let rcond = lu.factor();
            let x_true = Mat::<c64>::from_fn(n, 2, |i, j| c64::new(i as f64 + 1.0, j as f64 - 0.5));
            let mut b = &a * &x_true;
            lu.solve_in_place(b.as_mut());
            for i in 0..n {
                for j in 0..2 {
                    assert!((b[(i, j)] - x_true[(i, j)]).norm() < 1e-13);
                }
            }
            // True 1-norm condition from an explicit inverse (test only).
            use faer::linalg::solvers::DenseSolveCore;
            let inv = a.partial_piv_lu().inverse();
            let n1 = |m: &Mat<c64>| {
                (0..n)
                    .map(|j| (0..n).map(|i| m[(i, j)].norm()).sum::<f64>())
                    .fold(0.0, f64::max)
            };
            let exact = 1.0 / (n1(&a) * n1(&inv));
            // The estimator never overestimates ‖A⁻¹‖ and is rarely off by more than a few ×.
            assert!(
                rcond >= exact * 0.999 && rcond <= exact * 10.0,
                "n={n}: {rcond} vs {exact}"
            );
        }
    }

    #[test]
    fn pivots_on_zero_diagonal() {
        let a = Mat::<c64>::from_fn(2, 2, |i, j| c64::new(if i == j { 0.0 } else { 1.0 + i as f64 }, 0.0));
        let mut lu = DenseLu::new(2);
        lu.matrix_mut().copy_from(&a);
        assert!(lu.factor() > 0.1);
        let mut b = Mat::<c64>::from_fn(2, 1, |i, _| c64::new(1.0 + i as f64, 0.0));
        lu.solve_in_place(b.as_mut());
        // [0 1; 2 0] x = [1; 2] → x = [1; 1].
        assert!((b[(0, 0)] - c64::new(1.0, 0.0)).norm() < 1e-15 && (b[(1, 0)] - c64::new(1.0, 0.0)).norm() < 1e-15);
    }

    #[test]
    fn singular_gives_zero() {
        let mut lu = DenseLu::new(2);
        lu.matrix_mut()
            .copy_from(&Mat::<c64>::from_fn(2, 2, |_, _| c64::new(1.0, 0.0)));
        assert_eq!(lu.factor(), 0.0);
    }
}
