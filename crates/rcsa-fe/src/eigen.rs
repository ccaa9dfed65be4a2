//! Modal analysis of an assembled FE model into an [`rcsa_core::ModalModel`], by a dense
//! generalised symmetric eigensolver: M = LLᵀ (Cholesky), L⁻¹KL⁻ᵀ ψ = λψ, φ = L⁻ᵀψ.
//!
//! Dense cost is O(n³) (docs/performance.md has the measured times); [`DENSE_DOF_LIMIT`] guards
//! against accidental use on large meshes. With a mode selection, larger models go to the sparse solver
//! ([`crate::sparse_eigen`]), which computes only the lowest modes.

use faer::diag::Diag;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::evd::{self_adjoint_evd, self_adjoint_evd_scratch, ComputeEigenvectors, SelfAdjointEvdParams};
use faer::linalg::triangular_solve::{solve_lower_triangular_in_place, solve_upper_triangular_in_place};
use faer::{Auto, Mat, Par, Side};
use rcsa_core::{Dof, ModalModel};

use crate::error::{FeError, Result};
use crate::model::{Damping, FeModel};

/// Largest free-DOF count the dense solver accepts.
pub const DENSE_DOF_LIMIT: usize = 6000;

/// Free-DOF count from which [`EigenSolver::Auto`] uses the sparse solver when a mode
/// selection is given (dense at 1 323 DOFs takes 2.6 s, sparse well under a second).
pub const SPARSE_FROM: usize = 1000;

/// Which eigensolver [`modal_analysis`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum EigenSolver {
    /// Sparse when a selection is given and the model has at least [`SPARSE_FROM`] free DOFs,
    /// dense otherwise.
    #[default]
    Auto,
    /// Dense: every mode, O(n³), up to [`DENSE_DOF_LIMIT`] free DOFs.
    Dense,
    /// Sparse block Lanczos ([`crate::sparse_eigen`]): only the selected lowest modes.
    Sparse,
}

/// The default [`ModalOptions::rigid_tolerance`]: 64 √ε (√ε = 2⁻²⁶).
pub const RIGID_TOLERANCE: f64 = 64.0 * 1.490_116_119_384_765_6e-8;

/// Options of [`modal_analysis`].
#[derive(Debug, Clone)]
pub struct ModalOptions {
    /// Keep only the lowest modes (all if `None`).
    pub max_modes: Option<usize>,
    /// Keep only the modes up to this natural frequency (Hz); with `max_modes`, both apply.
    pub up_to_hz: Option<f64>,
    /// A mode with ω_r < `rigid_tolerance` · ω_max is rigid (ω_r set to exactly 0). A backward
    /// stable symmetric eigensolver computes a rigid-body mode's eigenvalue as a few ε·λ_max,
    /// i.e. ω ~ √ε ω_max (measured: at most 2.8e-8 ω_max on a free hex8 box and a free beam of
    /// 200 elements); the default, 64 √ε ≈ 9.5e-7, is the λ < 4096 ε λ_max that a computed
    /// eigenvalue cannot be told from zero below, so every mode the solver resolves is kept as
    /// flexible (a clamped 1 m bar of 200 beam elements: its first mode at 3.7e-6 ω_max). The
    /// sparse solver, which never sees ω_max, uses the lower bound √(max K_ii/M_ii) instead.
    pub rigid_tolerance: f64,
    /// Solver choice.
    pub solver: EigenSolver,
}

impl Default for ModalOptions {
    fn default() -> Self {
        Self {
            max_modes: None,
            up_to_hz: None,
            rigid_tolerance: RIGID_TOLERANCE,
            solver: EigenSolver::Auto,
        }
    }
}

/// Modal model of `fe` at all of its DOFs (fixed DOFs have zero mode-shape rows), with mass-
/// normalised shapes and damping ratios following its [`Damping`].
pub fn modal_analysis(fe: &FeModel, options: &ModalOptions) -> Result<ModalModel> {
    let asm = fe.assemble()?;
    if !asm.c.is_empty() {
        return Err(FeError::InvalidDamping {
            model: fe.name().into(),
            reason: "discrete dashpots make the damping non-proportional, which no real modal model \
                     represents; model them as joints, or use the model in the direct reference only"
                .into(),
        });
    }
    modal_of(fe.name(), &asm, fe.damping(), options)
}

/// Modal model of stiffness and mass matrices given as triplets over `dofs` (duplicates summed),
/// e.g. imported from another FE code: the same solvers and selection as [`modal_analysis`].
pub fn modal_analysis_of_matrices(
    name: &str,
    dofs: &rcsa_core::DofSet,
    k: Vec<(usize, usize, f64)>,
    m: Vec<(usize, usize, f64)>,
    damping: Damping,
    options: &ModalOptions,
) -> Result<ModalModel> {
    let n = dofs.len();
    if let Some(&(i, j, _)) = k.iter().chain(&m).find(|t| t.0 >= n || t.1 >= n) {
        return Err(FeError::SolveFailed {
            model: name.into(),
            reason: format!("matrix entry ({}, {}) outside the {n} DOFs", i + 1, j + 1),
        });
    }
    if let Some(&(i, j, v)) = k.iter().chain(&m).find(|t| !t.2.is_finite()) {
        return Err(FeError::SolveFailed {
            model: name.into(),
            reason: format!("matrix entry ({}, {}) is {v}", i + 1, j + 1),
        });
    }
    let asm = crate::model::Assembled {
        free: dofs.clone(),
        all: dofs.clone(),
        k,
        m,
        c: Vec::new(),
    };
    modal_of(name, &asm, damping, options)
}

fn modal_of(name: &str, asm: &crate::model::Assembled, damping: Damping, options: &ModalOptions) -> Result<ModalModel> {
    let n = asm.nfree();
    let selective = options.max_modes.is_some() || options.up_to_hz.is_some();
    let sparse = match options.solver {
        EigenSolver::Auto => selective && n >= SPARSE_FROM,
        EigenSolver::Dense => false,
        EigenSolver::Sparse => {
            if !selective {
                return Err(FeError::SolveFailed {
                    model: name.into(),
                    reason: "the sparse eigensolver computes the lowest modes only: give a mode count or a \
                             frequency limit"
                        .into(),
                });
            }
            true
        }
    };
    if n > DENSE_DOF_LIMIT && !sparse {
        return Err(FeError::TooLarge {
            model: name.into(),
            dofs: n,
            limit: DENSE_DOF_LIMIT,
        });
    }
    if n == 0 {
        return Err(FeError::SolveFailed {
            model: name.into(),
            reason: "model has no free DOFs".into(),
        });
    }
    let omega_cut = options.up_to_hz.map(|f| 2.0 * std::f64::consts::PI * f);
    let (lambda, psi, omega_max) = if sparse {
        let want = match (options.max_modes, omega_cut) {
            (Some(c), _) => crate::sparse_eigen::LowestModes::Count(c),
            (None, Some(w)) => crate::sparse_eigen::LowestModes::UpToOmega(w),
            (None, None) => unreachable!("checked above"),
        };
        let (l, p, scale) = crate::sparse_eigen::lowest_eigenpairs(name, &asm.k_sparse()?, &asm.m_sparse()?, want)?;
        (l, p, scale.sqrt())
    } else {
        let m = asm.m_dense();
        let k = asm.k_dense();
        if let Some(i) = (0..n).find(|&i| !(m[(i, i)] > 0.0)) {
            return Err(FeError::MassNotPositiveDefinite {
                model: name.into(),
                near: asm.free.get(i).to_string(),
            });
        }
        let (l, p) = generalized_eigen(name, &k, &m)?;
        let w_max = l.iter().fold(0.0f64, |acc, &v| acc.max(v)).sqrt();
        (l, p, w_max)
    };
    let mut nm = options.max_modes.unwrap_or(lambda.len()).min(lambda.len());
    if let Some(w) = omega_cut {
        nm = nm.min(lambda.iter().take_while(|&&l| l <= w * w).count());
    }
    let omega: Vec<f64> = lambda[..nm]
        .iter()
        .map(|&v| {
            let w = v.max(0.0).sqrt();
            if w < options.rigid_tolerance * omega_max {
                0.0
            } else {
                w
            }
        })
        .collect();
    let zeta = damping_ratios(name, damping, &omega)?;
    let all = asm.all.clone();
    let shapes = Mat::<f64>::from_fn(all.len(), nm, |i, r| match asm.free.position(&all.get(i)) {
        Some(fi) => psi[(fi, r)],
        None => 0.0,
    });
    Ok(ModalModel::new(name, all, shapes, omega, zeta, vec![1.0; nm])?)
}

/// Dense generalised symmetric eigenproblem K φ = λ M φ with M positive definite: eigenvalues
/// ascending and M-orthonormal eigenvectors (columns).
pub fn generalized_eigen(name: &str, k: &Mat<f64>, m: &Mat<f64>) -> Result<(Vec<f64>, Mat<f64>)> {
    let n = k.nrows();
    let llt = m.llt(Side::Lower).map_err(|_| FeError::MassNotPositiveDefinite {
        model: name.into(),
        near: "(Cholesky failed)".into(),
    })?;
    let l = llt.L();
    // A = L⁻¹ K L⁻ᵀ, formed as L⁻¹ (L⁻¹ K)ᵀ since K is symmetric.
    let mut x = k.clone();
    solve_lower_triangular_in_place(l, x.as_mut(), Par::Seq);
    let mut a = x.transpose().to_owned();
    solve_lower_triangular_in_place(l, a.as_mut(), Par::Seq);
    let a = Mat::<f64>::from_fn(n, n, |i, j| 0.5 * (a[(i, j)] + a[(j, i)]));
    let (lambda, mut psi) = symmetric_eigen(&a);
    if lambda.iter().any(|l| !l.is_finite()) {
        return Err(FeError::SolveFailed {
            model: name.into(),
            reason: "dense eigensolver did not converge (non-finite stiffness or mass entries?)".into(),
        });
    }
    solve_upper_triangular_in_place(l.transpose(), psi.as_mut(), Par::Seq);
    Ok((lambda, psi))
}

/// Eigenvalues (ascending) and orthonormal eigenvectors of a dense symmetric matrix.
pub(crate) fn symmetric_eigen(a: &Mat<f64>) -> (Vec<f64>, Mat<f64>) {
    let n = a.nrows();
    // faer 0.24's divide-and-conquer tridiagonal solver (its default from n = 128 up) returned
    // eigenpairs with residuals up to 1e-4 relative on FE matrices; the implicit QR algorithm is
    // accurate to round-off, so recursion is switched off. The cost stays O(n³).
    let params = SelfAdjointEvdParams {
        recursion_threshold: usize::MAX,
        ..<SelfAdjointEvdParams as Auto<f64>>::auto()
    };
    let mut s = Diag::<f64>::zeros(n);
    let mut vecs = Mat::<f64>::zeros(n, n);
    let mut mem = MemBuffer::new(self_adjoint_evd_scratch::<f64>(
        n,
        ComputeEigenvectors::Yes,
        Par::Seq,
        params.into(),
    ));
    // The QR path cannot fail to converge on a finite symmetric matrix; NaN input shows up as
    // NaN eigenvalues, which callers reject.
    let ok = self_adjoint_evd(
        a.as_ref(),
        s.as_mut(),
        Some(vecs.as_mut()),
        Par::Seq,
        MemStack::new(&mut mem),
        params.into(),
    );
    if ok.is_err() {
        return (vec![f64::NAN; n], vecs);
    }
    ((0..n).map(|i| s.column_vector()[i]).collect(), vecs)
}

/// Modal damping ratios implied by a damping model at natural frequencies `omega`.
pub fn damping_ratios(model: &str, damping: Damping, omega: &[f64]) -> Result<Vec<f64>> {
    omega
        .iter()
        .enumerate()
        .map(|(r, &w)| {
            let z = match damping {
                Damping::None => 0.0,
                Damping::Modal { zeta } => {
                    if w == 0.0 {
                        0.0
                    } else {
                        zeta
                    }
                }
                Damping::Rayleigh { alpha, beta } => {
                    if w == 0.0 {
                        if alpha > 0.0 {
                            return Err(FeError::InvalidDamping {
                                model: model.into(),
                                reason: format!(
                                    "mode {r} is a rigid-body mode: mass-proportional Rayleigh damping (α = {alpha}) has no \
                                     modal damping ratio there; use α = 0 on free-free models"
                                ),
                            });
                        }
                        0.0
                    } else {
                        alpha / (2.0 * w) + beta * w / 2.0
                    }
                }
            };
            if z >= 1.0 {
                return Err(FeError::InvalidDamping {
                    model: model.into(),
                    reason: format!("mode {r} ({:.1} Hz) is overdamped (ζ = {z:.3})", w / (2.0 * std::f64::consts::PI)),
                });
            }
            Ok(z)
        })
        .collect()
}

/// Residual flexibility of the modes left out when keeping the first `kept` modes of a full
/// modal basis, at `dofs`: R = Σ_{r ≥ kept, ω_r > 0} φ_r φ_rᵀ / (m_r ω_r²)
/// ([`ModalModel::static_flexibility`] of those modes).
pub fn residual_flexibility(full: &ModalModel, kept: usize, dofs: &[Dof]) -> Result<Mat<f64>> {
    let dropped: Vec<usize> = (kept.min(full.nmodes())..full.nmodes()).collect();
    Ok(full.restricted(dofs)?.static_flexibility(&dropped)?)
}
