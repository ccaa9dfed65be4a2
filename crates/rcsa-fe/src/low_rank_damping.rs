//! Modal damping as a low-rank term, and the Woodbury solve that adds it to a sparse LU.
//!
//! A part's modal damping C = MΦ diag(2ζ_r ω_r / m_r) ΦᵀM is a full matrix, but its rank is the
//! number of damped modes. Written C = U diag(d) Uᵀ with U = MΦ, the coupled operator at ω is
//! A = S + iω U diag(d) Uᵀ, S sparse (K − ω²M, joints, Rayleigh parts, constraints), and
//! A⁻¹b = y − W (I + E UᵀW)⁻¹ E Uᵀy with y = S⁻¹b, W = S⁻¹U, E = iω diag(d): one sparse LU,
//! one solve with the modes as right-hand sides, and a small dense LU per frequency. This is
//! what lets the direct reference damp the lowest modes of a mesh too large for dense algebra.
//! A part with its every mode is small, and its C enters the sparse matrix as a dense block.
//! Joint dampers c g gᵀ are rank-one terms of the same form: where S holds no other damping,
//! they join U and S = K − ω²M is factored as a real matrix ([`SparseFactor::Real`]).

use faer::linalg::solvers::{PartialPivLu, Solve};
use faer::sparse::linalg::solvers::Lu;
use faer::{Mat, MatRef};
use rcsa_core::{c64, ModalModel};

use crate::error::Result;
use crate::model::Assembled;

/// One part's modal damping C = U diag(d) Uᵀ in its free DOFs (rows `offset..offset + nf` of
/// the coupled system). Modes with d_r = 0 (rigid-body modes, ζ_r = 0) are left out.
#[derive(Debug, Clone)]
pub(crate) struct ModalDamping {
    pub offset: usize,
    /// U = MΦ over the damped modes, nf × modes.
    pub u: Mat<f64>,
    /// 2ζ_r ω_r / m_r per damped mode.
    pub d: Vec<f64>,
}

impl ModalDamping {
    /// The factors of a part's modal damping from `modal` (which may hold every mode or the
    /// lowest few), with M from the part's sparse assembly: U is accumulated entry by entry,
    /// never from a dense M.
    pub fn new(offset: usize, asm: &Assembled, modal: &ModalModel) -> Result<Self> {
        let phi = modal.restricted(asm.free.as_slice())?;
        let damped: Vec<usize> = (0..modal.nmodes())
            .filter(|&r| modal.zeta()[r] * modal.omega()[r] > 0.0)
            .collect();
        let shapes = phi.shapes();
        let mut u = Mat::<f64>::zeros(asm.nfree(), damped.len());
        for &(i, j, v) in &asm.m {
            for (c, &r) in damped.iter().enumerate() {
                u[(i, c)] += v * shapes[(j, r)];
            }
        }
        let d = damped
            .iter()
            .map(|&r| 2.0 * modal.zeta()[r] * modal.omega()[r] / modal.modal_mass()[r])
            .collect();
        Ok(Self { offset, u, d })
    }

    /// Adds C's diagonal times ω into `diag` (for the solves' diagonal scaling).
    pub fn add_diagonal(&self, w: f64, diag: &mut [f64]) {
        for i in 0..self.u.nrows() {
            let cii: f64 = (0..self.d.len())
                .map(|r| self.u[(i, r)] * self.u[(i, r)] * self.d[r])
                .sum();
            diag[self.offset + i] += w * cii.abs();
        }
    }

    /// C as a dense nf × nf block.
    fn block(&self) -> Mat<f64> {
        let ud = Mat::<f64>::from_fn(self.u.nrows(), self.d.len(), |i, r| self.u[(i, r)] * self.d[r]);
        &ud * self.u.transpose()
    }

    /// Adds C into the dense matrix `c` of the whole system.
    pub fn add_dense(&self, c: &mut Mat<f64>) {
        let block = self.block();
        for j in 0..block.ncols() {
            for i in 0..block.nrows() {
                c[(self.offset + i, self.offset + j)] += block[(i, j)];
            }
        }
    }

    /// C's entries as triplets of the coupled system: a dense block in the sparse matrix.
    pub fn entries(&self) -> Vec<(usize, usize, f64)> {
        let block = self.block();
        let off = self.offset;
        (0..block.ncols())
            .flat_map(|j| (0..block.nrows()).map(move |i| (off + i, off + j)))
            .map(|(i, j)| (i, j, block[(i - off, j - off)]))
            .collect()
    }
}

/// The LU of the scaled sparse part D S D: complex (S = K − ω²M + iωC with the joint dampers
/// and any sparse C), or real (S = K − ω²M, every damping in the low-rank term).
#[derive(Clone, Copy)]
pub(crate) enum SparseFactor<'a> {
    Complex(&'a Lu<usize, c64>),
    Real(&'a Lu<usize, f64>),
}

impl SparseFactor<'_> {
    /// S⁻¹ b; a real factor solves the real and imaginary parts as one block of 2k columns.
    fn solve(&self, b: MatRef<'_, c64>) -> Mat<c64> {
        match self {
            SparseFactor::Complex(lu) => lu.solve(b),
            SparseFactor::Real(lu) => {
                let k = b.ncols();
                let parts = Mat::<f64>::from_fn(
                    b.nrows(),
                    2 * k,
                    |i, j| {
                        if j < k {
                            b[(i, j)].re
                        } else {
                            b[(i, j - k)].im
                        }
                    },
                );
                let y = lu.solve(&parts);
                Mat::from_fn(b.nrows(), k, |i, j| c64::new(y[(i, j)], y[(i, j + k)]))
            }
        }
    }

    /// S⁻¹ U for a real U.
    fn solve_real(&self, u: &Mat<f64>) -> Mat<c64> {
        match self {
            SparseFactor::Complex(lu) => lu.solve(Mat::<c64>::from_fn(u.nrows(), u.ncols(), |i, j| {
                c64::new(u[(i, j)], 0.0)
            })),
            SparseFactor::Real(lu) => {
                let y = lu.solve(u);
                Mat::from_fn(y.nrows(), y.ncols(), |i, j| c64::new(y[(i, j)], 0.0))
            }
        }
    }
}

/// (D S D + iω Ũ diag(d) Ũᵀ)⁻¹ at one frequency, Ũ = D U, from the LU of the scaled sparse
/// part: the Woodbury identity with the capacitance I + E ŨᵀW factored once. U's columns are
/// every part's damped modes (MΦ), then, for a real factor, each damped joint direction's row
/// g with d = c (its damping c g gᵀ).
pub(crate) struct LowRankSolver<'a> {
    factor: SparseFactor<'a>,
    /// Ũ over the whole system (zero outside each part's rows), nt × columns.
    u: Mat<c64>,
    /// The leading columns of Ũ that are modal damping (the rest are joint dampers).
    modal_columns: usize,
    /// W = (D S D)⁻¹ Ũ.
    w: Mat<c64>,
    /// ω d_r: E = i diag(e).
    e: Vec<f64>,
    capacitance: PartialPivLu<c64>,
}

impl<'a> LowRankSolver<'a> {
    /// Builds the solver from the sparse LU, every part's factors, the joint dampers to add
    /// as rank-one terms (rows of the coupled system and coefficients; none when the factor
    /// holds them), the scaling `scale` (length nt) and ω.
    pub fn new(
        factor: SparseFactor<'a>,
        parts: &[ModalDamping],
        dampers: &[(Vec<(usize, f64)>, f64)],
        scale: &[f64],
        w: f64,
    ) -> Self {
        let modal_columns: usize = parts.iter().map(|p| p.d.len()).sum();
        let columns = modal_columns + dampers.len();
        let mut u = Mat::<f64>::zeros(scale.len(), columns);
        let mut e = Vec::with_capacity(columns);
        let mut col = 0;
        for p in parts {
            for r in 0..p.d.len() {
                for i in 0..p.u.nrows() {
                    let g = p.offset + i;
                    u[(g, col)] = scale[g] * p.u[(i, r)];
                }
                e.push(w * p.d[r]);
                col += 1;
            }
        }
        for (row, c) in dampers {
            for &(g, v) in row {
                u[(g, col)] += scale[g] * v;
            }
            e.push(w * c);
            col += 1;
        }
        let w_mat = factor.solve_real(&u);
        let u = Mat::<c64>::from_fn(u.nrows(), u.ncols(), |i, j| c64::new(u[(i, j)], 0.0));
        let utw = u.transpose() * &w_mat;
        let cap = Mat::<c64>::from_fn(columns, columns, |r, s| {
            let one = if r == s { 1.0 } else { 0.0 };
            c64::new(one, 0.0) + c64::new(0.0, e[r]) * utw[(r, s)]
        });
        Self {
            factor,
            u,
            modal_columns,
            w: w_mat,
            e,
            capacitance: cap.partial_piv_lu(),
        }
    }

    /// The rank of the low-rank term (0: the plain sparse solve).
    pub fn rank(&self) -> usize {
        self.e.len()
    }

    /// E Ũᵀ x over the first `columns` columns, the low-rank term's modal forces.
    fn modal_forces(&self, x: MatRef<'_, c64>, columns: usize) -> Mat<c64> {
        let mut t = self.u.subcols(0, columns).transpose() * x;
        for (r, &er) in self.e[..columns].iter().enumerate() {
            for j in 0..t.ncols() {
                t[(r, j)] *= c64::new(0.0, er);
            }
        }
        t
    }

    /// A⁻¹ b.
    pub fn solve(&self, b: MatRef<'_, c64>) -> Mat<c64> {
        let y = self.factor.solve(b);
        if self.e.is_empty() {
            return y;
        }
        let z = self.capacitance.solve(&self.modal_forces(y.as_ref(), self.e.len()));
        y - &self.w * z
    }

    /// Ũ E Ũᵀ x over the modal-damping columns only (for residuals, whose sparse part holds
    /// the joint dampers).
    pub fn apply_modal(&self, x: MatRef<'_, c64>) -> Mat<c64> {
        self.u.subcols(0, self.modal_columns) * self.modal_forces(x, self.modal_columns)
    }
}
