//! Small dense complex LU with a preallocated workspace and a Hager–Higham estimate of the
//! reciprocal 1-norm condition number: the per-frequency interface solve.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::lu::partial_pivoting::{factor, solve};
use faer::perm::PermRef;
use faer::{Conj, Mat, MatMut, Par};

use crate::c64;

/// Factorisation buffers for one matrix size, allocated once and reused per frequency.
pub struct DenseLu {
    lu: Mat<c64>,
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
    mem: MemBuffer,
    probe: Mat<c64>,
}

impl std::fmt::Debug for DenseLu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DenseLu")
            .field("n", &self.lu.nrows())
            .finish_non_exhaustive()
    }
}

impl DenseLu {
    /// Buffers for `n × n` systems with up to `max_rhs` right-hand sides.
    pub fn new(n: usize, max_rhs: usize) -> Self {
        let req = StackReq::any_of(&[
            factor::lu_in_place_scratch::<usize, c64>(n, n, Par::Seq, Default::default()),
            solve::solve_in_place_scratch::<usize, c64>(n, max_rhs.max(1), Par::Seq),
            solve::solve_transpose_in_place_scratch::<usize, c64>(n, 1, Par::Seq),
        ]);
        Self {
            lu: Mat::zeros(n, n),
            perm: vec![0; n],
            perm_inv: vec![0; n],
            mem: MemBuffer::new(req),
            probe: Mat::zeros(n, 1),
        }
    }

    /// The matrix to factor; fill it, then call [`DenseLu::factor`].
    pub fn matrix_mut(&mut self) -> MatMut<'_, c64> {
        self.lu.as_mut()
    }

    /// Factors the matrix in place and returns its reciprocal condition estimate
    /// 1 / (‖A‖₁ ‖A⁻¹‖₁), 0 when singular or not finite.
    pub fn factor(&mut self) -> f64 {
        let n = self.lu.nrows();
        if n == 0 {
            return 1.0;
        }
        let norm_a = (0..n)
            .map(|j| (0..n).map(|i| self.lu[(i, j)].norm()).sum::<f64>())
            .fold(0.0, f64::max);
        if !norm_a.is_finite() {
            return 0.0;
        }
        factor::lu_in_place(
            self.lu.as_mut(),
            &mut self.perm,
            &mut self.perm_inv,
            Par::Seq,
            MemStack::new(&mut self.mem),
            Default::default(),
        );
        if (0..n).any(|i| {
            let d = self.lu[(i, i)];
            d == c64::new(0.0, 0.0) || !d.re.is_finite() || !d.im.is_finite()
        }) {
            return 0.0;
        }
        let inv_norm = self.inverse_norm1_estimate();
        if !inv_norm.is_finite() || inv_norm == 0.0 || norm_a == 0.0 {
            return 0.0;
        }
        1.0 / (norm_a * inv_norm)
    }

    /// Solves A X = B in place for the factored A.
    pub fn solve_in_place(&mut self, rhs: MatMut<'_, c64>) {
        let perm = PermRef::new_checked(&self.perm, &self.perm_inv, self.perm.len());
        solve::solve_in_place_with_conj(
            self.lu.as_ref(),
            self.lu.as_ref(),
            perm,
            Conj::No,
            rhs,
            Par::Seq,
            MemStack::new(&mut self.mem),
        );
    }

    fn solve_probe(&mut self, adjoint: bool) {
        let perm = PermRef::new_checked(&self.perm, &self.perm_inv, self.perm.len());
        let stack = MemStack::new(&mut self.mem);
        if adjoint {
            solve::solve_transpose_in_place_with_conj(
                self.lu.as_ref(),
                self.lu.as_ref(),
                perm,
                Conj::Yes,
                self.probe.as_mut(),
                Par::Seq,
                stack,
            );
        } else {
            solve::solve_in_place_with_conj(
                self.lu.as_ref(),
                self.lu.as_ref(),
                perm,
                Conj::No,
                self.probe.as_mut(),
                Par::Seq,
                stack,
            );
        }
    }

    /// Hager (1984) / Higham (1988) 1-norm estimator of A⁻¹ using solves with A and Aᴴ.
    fn inverse_norm1_estimate(&mut self) -> f64 {
        let n = self.lu.nrows();
        for i in 0..n {
            self.probe[(i, 0)] = c64::new(1.0 / n as f64, 0.0);
        }
        let mut estimate = 0.0;
        let mut last_j = usize::MAX;
        for _ in 0..5 {
            self.solve_probe(false);
            let y_norm: f64 = (0..n).map(|i| self.probe[(i, 0)].norm()).sum();
            if y_norm <= estimate {
                break;
            }
            estimate = y_norm;
            for i in 0..n {
                let y = self.probe[(i, 0)];
                let a = y.norm();
                self.probe[(i, 0)] = if a > 0.0 { y / a } else { c64::new(1.0, 0.0) };
            }
            self.solve_probe(true);
            let (mut j, mut zmax) = (0, -1.0);
            for i in 0..n {
                let z = self.probe[(i, 0)].norm();
                if z > zmax {
                    zmax = z;
                    j = i;
                }
            }
            if j == last_j {
                break;
            }
            last_j = j;
            for i in 0..n {
                self.probe[(i, 0)] = c64::new(if i == j { 1.0 } else { 0.0 }, 0.0);
            }
        }
        estimate
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_and_estimates_condition() {
        let n = 4;
        let a = Mat::<c64>::from_fn(n, n, |i, j| {
            c64::new(
                if i == j { 4.0 } else { 1.0 / (1.0 + i as f64 + j as f64) },
                0.3 * (i as f64 - j as f64),
            )
        });
        let mut lu = DenseLu::new(n, 2);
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
        // True 1-norm condition from the explicit inverse (test only).
        use faer::linalg::solvers::DenseSolveCore;
        let inv = a.partial_piv_lu().inverse();
        let n1 = |m: &Mat<c64>| {
            (0..n)
                .map(|j| (0..n).map(|i| m[(i, j)].norm()).sum::<f64>())
                .fold(0.0, f64::max)
        };
        let exact = 1.0 / (n1(&a) * n1(&inv));
        assert!(rcond >= exact * 0.999 && rcond <= exact * 10.0, "{rcond} vs {exact}");
    }

    #[test]
    fn singular_gives_zero() {
        let mut lu = DenseLu::new(2, 1);
        lu.matrix_mut()
            .copy_from(&Mat::<c64>::from_fn(2, 2, |_, _| c64::new(1.0, 0.0)));
        assert_eq!(lu.factor(), 0.0);
    }
}
