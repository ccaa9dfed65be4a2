//! Residual flexibility of the modes a sparse solve never computed, at a few DOFs.
//!
//! The sparse solver finds only the lowest modes Φ_k (M-orthonormal, rigid-body modes among
//! them), so the static flexibility of the others, G = Σ_{r not computed} φ_r φ_rᵀ / ω_r², cannot
//! be summed mode by mode. Its column at DOF j solves K g = P e_j with g M-orthogonal to Φ_k,
//! where P = I − M Φ_k Φ_kᵀ takes the load's share in the computed modes away; this is the
//! inertia-relief flexibility of a free body with the computed elastic modes deflated as well.
//! K is singular for a free body, so each column comes from the fixed point
//! g ← P_M (K + sM)⁻¹ (P e_j + s M g) on the positive definite K + sM, with P_M = I − Φ_k Φ_kᵀ M.
//! On mode r the error shrinks by s / (ω_r² + s) per step; only modes above the computed ones
//! are left, and s is the sparse solver's shift, 1e-9 of max K_ii/M_ii, so a few steps reach
//! round-off. Deflating rather than subtracting the computed modes' share afterwards also
//! avoids the cancellation of two large flexibilities. Only the columns at the requested DOFs
//! are formed, a block of them per solve, so memory is n × [`BLOCK_COLUMNS`] whatever the
//! model's size.

use faer::linalg::solvers::Solve;
use faer::sparse::linalg::matmul::sparse_dense_matmul;
use faer::sparse::linalg::solvers::Llt;
use faer::sparse::SparseColMat;
use faer::{Accum, Mat, MatRef, Par, Side};
use rayon::prelude::*;
use rcsa_core::{Dof, ModalModel};

use crate::error::{FeError, Result};
use crate::model::Assembled;
use crate::sparse_eigen::diagonal;

/// Columns solved together: one sparse triangular solve pair serves them all.
pub const BLOCK_COLUMNS: usize = 64;

/// Steps of the fixed point before giving up (the error shrinks by s / (ω₁² + s) per step).
const MAX_STEPS: usize = 40;

/// Relative change of a block between steps at which it counts as converged.
const TOLERANCE: f64 = 1e-14;

/// Relative change below which a step that no longer halves the change counts as round-off
/// (converged), and above which it means a mode below the shift that the basis lacks.
const STAGNATION: f64 = 1e-10;

/// Residual flexibility at `at` of the modes `modal` (the lowest modes of `asm`, as
/// [`crate::modal_analysis`] solves them) does not have: Σ over every elastic mode of the
/// model not in `modal`, of φ_r φ_rᵀ / (m_r ω_r²), as an `at.len()` square matrix (zero at
/// fixed DOFs). `modal` must hold every rigid-body mode the model has (a free body's six) and
/// modes M-orthogonal to each other, as the solvers return them.
pub fn missing_mode_flexibility(name: &str, asm: &Assembled, modal: &ModalModel, at: &[Dof]) -> Result<Mat<f64>> {
    let fail = |reason: String| FeError::SolveFailed {
        model: name.into(),
        reason,
    };
    let n = asm.nfree();
    let k = asm.k_sparse()?;
    let m = asm.m_sparse()?;
    // The computed modes at the free DOFs, M-orthonormal.
    let free_row = |fi: usize| modal.dofs().position(&asm.free.get(fi));
    let nk = modal.nmodes();
    let phi = Mat::<f64>::from_fn(n, nk, |fi, r| {
        free_row(fi).map_or(0.0, |row| modal.shapes()[(row, r)] / modal.modal_mass()[r].sqrt())
    });
    let mut m_phi = Mat::<f64>::zeros(n, nk);
    sparse_dense_matmul(m_phi.as_mut(), Accum::Replace, m.as_ref(), phi.as_ref(), 1.0, Par::Seq);
    if let Some(d) = at.iter().find(|d| asm.all.position(d).is_none()) {
        return Err(fail(format!(
            "residual flexibility asked for at {d}, which the model does not have"
        )));
    }
    // (index into `at`, free DOF index) of the requested DOFs that are not fixed.
    let free_at: Vec<(usize, usize)> = at
        .iter()
        .enumerate()
        .filter_map(|(c, d)| asm.free.position(d).map(|fi| (c, fi)))
        .collect();

    let scale =
        (0..n)
            .map(|i| diagonal(&k, i) / diagonal(&m, i))
            .fold(0.0f64, |a, v| if v.is_finite() { a.max(v) } else { a });
    if !(scale > 0.0) {
        return Err(fail("stiffness matrix has no positive diagonal entry".into()));
    }
    let s = crate::sparse_eigen::SHIFT_FRACTION * scale;
    let shifted = crate::sparse_eigen::shifted_matrix(&k, &m, -s).map_err(|e| fail(format!("building K + sM: {e}")))?;
    let llt = shifted
        .sp_cholesky(Side::Lower)
        .map_err(|e| fail(format!("K + sM is not positive definite ({e:?}): is K indefinite?")))?;

    let system = System {
        m: &m,
        llt: &llt,
        s,
        phi: phi.as_ref(),
        m_phi: m_phi.as_ref(),
    };
    // Blocks are independent: one per worker at a time, each with its own two n × 64 buffers.
    let blocks: Vec<Mat<f64>> = free_at
        .par_chunks(BLOCK_COLUMNS)
        .map_init(
            || (Mat::<f64>::zeros(n, BLOCK_COLUMNS), Mat::<f64>::zeros(n, BLOCK_COLUMNS)),
            |(g, x), block| {
                let fis: Vec<usize> = block.iter().map(|b| b.1).collect();
                system.solve(&fis, g, x).ok_or_else(|| {
                    fail(format!(
                        "the static flexibility does not converge: the model has a rigid-body mode or \
                         mechanism that the {nk} computed modes do not include"
                    ))
                })?;
                Ok(Mat::from_fn(free_at.len(), block.len(), |r, c| g[(free_at[r].1, c)]))
            },
        )
        .collect::<Result<_>>()?;
    let mut out = Mat::<f64>::zeros(at.len(), at.len());
    for (block, values) in free_at.chunks(BLOCK_COLUMNS).zip(&blocks) {
        for (c, &(col, _)) in block.iter().enumerate() {
            for (r, &(row, _)) in free_at.iter().enumerate() {
                out[(row, col)] = values[(r, c)];
            }
        }
    }
    Ok(Mat::from_fn(at.len(), at.len(), |i, j| {
        0.5 * (out[(i, j)] + out[(j, i)])
    }))
}

/// The factored K + sM and the computed modes, shared by every block's solves.
struct System<'a> {
    m: &'a SparseColMat<usize, f64>,
    llt: &'a Llt<usize, f64>,
    s: f64,
    phi: MatRef<'a, f64>,
    m_phi: MatRef<'a, f64>,
}

impl System<'_> {
    /// The flexibility's columns at free DOFs `fis` into `g` (its first `fis.len()` columns),
    /// `x` as scratch; `None` when the fixed point does not converge or leaves the finite range.
    fn solve(&self, fis: &[usize], g: &mut Mat<f64>, x: &mut Mat<f64>) -> Option<()> {
        let (n, b, nk) = (g.nrows(), fis.len(), self.phi.ncols());
        // P e_j: the unit load with its share in the computed modes removed.
        let mut load = Mat::<f64>::from_fn(n, b, |i, c| if i == fis[c] { 1.0 } else { 0.0 });
        if nk > 0 {
            let rows = Mat::<f64>::from_fn(nk, b, |r, c| self.phi[(fis[c], r)]);
            load -= self.m_phi * &rows;
        }
        g.as_mut().subcols_mut(0, b).fill(0.0);
        let mut previous = f64::INFINITY;
        for _ in 0..MAX_STEPS {
            let mut xb = x.as_mut().subcols_mut(0, b);
            xb.copy_from(&load);
            sparse_dense_matmul(
                xb.as_mut(),
                Accum::Add,
                self.m.as_ref(),
                g.as_ref().subcols(0, b),
                self.s,
                Par::Seq,
            );
            self.llt.solve_in_place(xb.as_mut());
            if nk > 0 {
                // M-orthogonal to the computed modes, so round-off along them (a rigid-body
                // mode's amplified by 1/s) does not build up.
                let along = self.m_phi.transpose() * xb.as_ref();
                xb -= self.phi * &along;
            }
            let (mut change, mut size) = (0.0f64, 0.0f64);
            for c in 0..b {
                for i in 0..n {
                    change = change.max((x[(i, c)] - g[(i, c)]).abs());
                    size = size.max(x[(i, c)].abs());
                }
            }
            g.as_mut().subcols_mut(0, b).copy_from(x.as_ref().subcols(0, b));
            if !size.is_finite() {
                return None;
            }
            if change <= TOLERANCE * size {
                return Some(());
            }
            // Each step shrinks the change by s / (ω² + s) < 1/2 on every mode above the shift:
            // a step that does not halve it is at round-off, or sees a mode the basis lacks
            // (a free body's missing rigid-body mode grows by the same amount every step).
            if change > 0.5 * previous {
                return (change <= STAGNATION * size).then_some(());
            }
            previous = change;
        }
        None
    }
}
