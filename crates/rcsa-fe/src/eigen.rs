//! Modal analysis of an assembled FE model into an [`rcsa_core::ModalModel`], by a dense
//! generalised symmetric eigensolver: M = LLᵀ (Cholesky), L⁻¹KL⁻ᵀ ψ = λψ, φ = L⁻ᵀψ.
//!
//! Dense cost is O(n³): measured 2.6 s for 1 323 free DOFs and 54 s for 3 630 (hex8 boxes, all
//! modes, one core of the 2-core CI machine); [`DENSE_DOF_LIMIT`] guards against accidental use
//! on large meshes, which need a sparse eigensolver for their lowest modes.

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

/// Options of [`modal_analysis`].
#[derive(Debug, Clone)]
pub struct ModalOptions {
    /// Keep only the lowest modes (all if `None`).
    pub max_modes: Option<usize>,
    /// A mode with ω_r < `rigid_tolerance` · ω_max is rigid (ω_r set to exactly 0). Eigenvalue
    /// noise is ~ε·λ_max, i.e. ω ~ 1e-7 ω_max, while flexible modes of any sensible mesh sit
    /// well above 1e-5 ω_max.
    pub rigid_tolerance: f64,
}

impl Default for ModalOptions {
    fn default() -> Self {
        Self {
            max_modes: None,
            rigid_tolerance: 1e-5,
        }
    }
}

/// Modal model of `fe` at all of its DOFs (fixed DOFs have zero mode-shape rows), with mass-
/// normalised shapes and damping ratios following its [`Damping`].
pub fn modal_analysis(fe: &FeModel, options: &ModalOptions) -> Result<ModalModel> {
    let asm = fe.assemble()?;
    let n = asm.nfree();
    if n > DENSE_DOF_LIMIT {
        return Err(FeError::TooLarge {
            model: fe.name().into(),
            dofs: n,
            limit: DENSE_DOF_LIMIT,
        });
    }
    if n == 0 {
        return Err(FeError::SolveFailed {
            model: fe.name().into(),
            reason: "model has no free DOFs".into(),
        });
    }
    if !asm.c.is_empty() {
        return Err(FeError::InvalidDamping {
            model: fe.name().into(),
            reason: "discrete dashpots make the damping non-proportional, which no real modal model \
                     represents; model them as joints, or use the model in the direct reference only"
                .into(),
        });
    }
    let m = asm.m_dense();
    let k = asm.k_dense();
    if let Some(i) = (0..n).find(|&i| !(m[(i, i)] > 0.0)) {
        return Err(FeError::MassNotPositiveDefinite {
            model: fe.name().into(),
            near: asm.free.get(i).to_string(),
        });
    }
    let (lambda, psi) = generalized_eigen(fe.name(), &k, &m)?;
    let nm = options.max_modes.unwrap_or(n).min(n);
    let omega_max = lambda.iter().fold(0.0f64, |acc, &v| acc.max(v)).sqrt();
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
    let zeta = damping_ratios(fe.name(), fe.damping(), &omega)?;
    let all = asm.all.clone();
    let shapes = Mat::<f64>::from_fn(all.len(), nm, |i, r| match asm.free.position(&all.get(i)) {
        Some(fi) => psi[(fi, r)],
        None => 0.0,
    });
    Ok(ModalModel::new(fe.name(), all, shapes, omega, zeta, vec![1.0; nm])?)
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
    // faer 0.24's divide-and-conquer tridiagonal solver (its default from n = 128 up) returned
    // eigenpairs with residuals up to 1e-4 relative on FE matrices; the implicit QR algorithm is
    // accurate to round-off, so recursion is switched off. The cost stays O(n³).
    let params = SelfAdjointEvdParams {
        recursion_threshold: usize::MAX,
        ..<SelfAdjointEvdParams as Auto<f64>>::auto()
    };
    let mut s = Diag::<f64>::zeros(n);
    let mut psi = Mat::<f64>::zeros(n, n);
    let mut mem = MemBuffer::new(self_adjoint_evd_scratch::<f64>(
        n,
        ComputeEigenvectors::Yes,
        Par::Seq,
        params.into(),
    ));
    self_adjoint_evd(
        a.as_ref(),
        s.as_mut(),
        Some(psi.as_mut()),
        Par::Seq,
        MemStack::new(&mut mem),
        params.into(),
    )
    .map_err(|e| FeError::SolveFailed {
        model: name.into(),
        reason: format!("eigensolver: {e:?}"),
    })?;
    let lambda: Vec<f64> = (0..n).map(|i| s.column_vector()[i]).collect();
    solve_upper_triangular_in_place(l.transpose(), psi.as_mut(), Par::Seq);
    Ok((lambda, psi))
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
/// modal basis, at `dofs`: R = Σ_{r ≥ kept, ω_r > 0} φ_r φ_rᵀ / (m_r ω_r²).
pub fn residual_flexibility(full: &ModalModel, kept: usize, dofs: &[Dof]) -> Result<Mat<f64>> {
    let sub = full.restricted(dofs)?;
    let s = sub.shapes();
    let n = dofs.len();
    let mut r = Mat::<f64>::zeros(n, n);
    for mode in kept..sub.nmodes() {
        let w = sub.omega()[mode];
        if w == 0.0 {
            continue;
        }
        let f = 1.0 / (sub.modal_mass()[mode] * w * w);
        for i in 0..n {
            for j in 0..n {
                r[(i, j)] += s[(i, mode)] * s[(j, mode)] * f;
            }
        }
    }
    Ok(r)
}
