//! Modal models and receptance synthesis (THEORY §2):
//! Y_ij(ω) = Σ_r φ_ir φ_jr / (m_r (ω_r² − ω² + 2i ζ_r ω ω_r)) + R_ij (optional residual).

use faer::{Mat, MatRef};

use crate::dof::{Dof, DofSet};
use crate::error::{CoreError, Result};
use crate::frf::FrfArray;
use crate::grid::FrequencyGrid;
use crate::synthesis::{ModalFactors, SynthesisWorkspace};
use crate::vpt::{Projection, VirtualPoint};

/// Position-invariant modal description of one substructure at labelled DOFs.
#[derive(Debug, Clone)]
pub struct ModalModel {
    name: String,
    dofs: DofSet,
    /// `ndofs × nmodes`.
    shapes: Mat<f64>,
    /// Undamped natural frequencies in rad/s; 0 for rigid-body modes.
    omega: Vec<f64>,
    /// Viscous modal damping ratios in [0, 1).
    zeta: Vec<f64>,
    /// Modal masses (1 for mass-normalised shapes).
    modal_mass: Vec<f64>,
    /// Residual flexibility at `dofs` (static contribution of the modes left out), `ndofs × ndofs`.
    residual: Option<Mat<f64>>,
}

impl ModalModel {
    /// A model from mode shapes (`dofs.len() × n`), natural frequencies in rad/s, damping ratios
    /// and modal masses. Validates every number and names the culprit mode.
    pub fn new(
        name: &str,
        dofs: DofSet,
        shapes: Mat<f64>,
        omega: Vec<f64>,
        zeta: Vec<f64>,
        modal_mass: Vec<f64>,
    ) -> Result<Self> {
        let m = omega.len();
        let dim = |context: &str, expected: usize, found: usize| CoreError::DimensionMismatch {
            context: format!("modal model `{name}`: {context}"),
            expected,
            found,
        };
        if shapes.nrows() != dofs.len() {
            return Err(dim("mode-shape rows vs DOFs", dofs.len(), shapes.nrows()));
        }
        if shapes.ncols() != m {
            return Err(dim("mode-shape columns vs natural frequencies", m, shapes.ncols()));
        }
        if zeta.len() != m {
            return Err(dim("damping ratios vs modes", m, zeta.len()));
        }
        if modal_mass.len() != m {
            return Err(dim("modal masses vs modes", m, modal_mass.len()));
        }
        let bad = |mode: usize, reason: String| CoreError::InvalidModalData {
            model: name.to_string(),
            mode,
            reason,
        };
        for r in 0..m {
            if !(omega[r].is_finite() && omega[r] >= 0.0) {
                return Err(bad(
                    r,
                    format!("natural frequency {} rad/s must be finite and ≥ 0", omega[r]),
                ));
            }
            if !(zeta[r].is_finite() && (0.0..1.0).contains(&zeta[r])) {
                return Err(bad(r, format!("damping ratio {} must lie in [0, 1)", zeta[r])));
            }
            if !(modal_mass[r].is_finite() && modal_mass[r] > 0.0) {
                return Err(bad(
                    r,
                    format!("modal mass {} must be positive and finite", modal_mass[r]),
                ));
            }
            for i in 0..shapes.nrows() {
                if !shapes[(i, r)].is_finite() {
                    return Err(bad(r, format!("mode shape is not finite at DOF {}", dofs.get(i))));
                }
            }
            // A receptance term is φ_i φ_j / (m_r (ω_r² − ω² + 2iζ_r ω_r ω)): data whose terms
            // overflow f64 are corrupt (a subnormal modal mass, a shape of 1e300), not a structure.
            let peak = (0..shapes.nrows()).map(|i| shapes[(i, r)].abs()).fold(0.0, f64::max);
            let term = peak / modal_mass[r].sqrt();
            if !(term * term).is_finite() {
                return Err(bad(
                    r,
                    format!(
                        "mode shape entries up to {peak:e} over modal mass {:e} overflow its receptance terms",
                        modal_mass[r]
                    ),
                ));
            }
            if !(omega[r] * omega[r]).is_finite() {
                return Err(bad(r, format!("natural frequency {:e} rad/s overflows ω²", omega[r])));
            }
        }
        Ok(Self {
            name: name.to_string(),
            dofs,
            shapes,
            omega,
            zeta,
            modal_mass,
            residual: None,
        })
    }

    /// As [`ModalModel::new`] with natural frequencies in Hz.
    pub fn from_hz(
        name: &str,
        dofs: DofSet,
        shapes: Mat<f64>,
        freq_hz: &[f64],
        zeta: Vec<f64>,
        modal_mass: Vec<f64>,
    ) -> Result<Self> {
        let omega = freq_hz.iter().map(|f| 2.0 * std::f64::consts::PI * f).collect();
        Self::new(name, dofs, shapes, omega, zeta, modal_mass)
    }

    /// Adds a residual-flexibility matrix (`ndofs × ndofs`, symmetric) at the model's DOFs.
    pub fn with_residual(mut self, residual: Mat<f64>) -> Result<Self> {
        let n = self.dofs.len();
        if residual.nrows() != n || residual.ncols() != n {
            return Err(CoreError::DimensionMismatch {
                context: format!("residual flexibility of `{}`", self.name),
                expected: n,
                found: residual.nrows().max(residual.ncols()),
            });
        }
        let scale = (0..n).map(|i| residual[(i, i)].abs()).fold(0.0, f64::max);
        for i in 0..n {
            for j in 0..n {
                let (a, b) = (residual[(i, j)], residual[(j, i)]);
                if !a.is_finite() {
                    return Err(CoreError::NonFinite {
                        context: format!("residual flexibility of `{}`", self.name),
                    });
                }
                if (a - b).abs() > 1e-9 * scale.max(f64::MIN_POSITIVE) {
                    return Err(CoreError::InvalidModalData {
                        model: self.name.clone(),
                        mode: 0,
                        reason: format!(
                            "residual flexibility is not symmetric at ({}, {})",
                            self.dofs.get(i),
                            self.dofs.get(j)
                        ),
                    });
                }
            }
        }
        self.residual = Some(residual);
        Ok(self)
    }

    /// Replaces every damping ratio by `zeta` (rigid-body modes stay undamped since ζω_r = 0).
    pub fn with_uniform_damping(mut self, zeta: f64) -> Result<Self> {
        if !(zeta.is_finite() && (0.0..1.0).contains(&zeta)) {
            return Err(CoreError::InvalidModalData {
                model: self.name.clone(),
                mode: 0,
                reason: format!("damping ratio {zeta} must lie in [0, 1)"),
            });
        }
        self.zeta.iter_mut().for_each(|z| *z = zeta);
        Ok(self)
    }

    /// Model name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// DOF labels (rows of the mode shapes).
    pub fn dofs(&self) -> &DofSet {
        &self.dofs
    }

    /// Mode shapes, `ndofs × nmodes`.
    pub fn shapes(&self) -> MatRef<'_, f64> {
        self.shapes.as_ref()
    }

    /// Natural frequencies in rad/s.
    pub fn omega(&self) -> &[f64] {
        &self.omega
    }

    /// Damping ratios.
    pub fn zeta(&self) -> &[f64] {
        &self.zeta
    }

    /// Modal masses.
    pub fn modal_mass(&self) -> &[f64] {
        &self.modal_mass
    }

    /// Residual flexibility, if supplied.
    pub fn residual(&self) -> Option<MatRef<'_, f64>> {
        self.residual.as_ref().map(|r| r.as_ref())
    }

    /// Number of modes.
    pub fn nmodes(&self) -> usize {
        self.omega.len()
    }

    /// Number of rigid-body modes (ω_r = 0).
    pub fn rigid_mode_count(&self) -> usize {
        self.omega.iter().filter(|&&w| w == 0.0).count()
    }

    /// Errors if the grid holds 0 Hz while the model has rigid-body modes.
    pub fn check_grid(&self, grid: &FrequencyGrid) -> Result<()> {
        let rigid = self.rigid_mode_count();
        if let (Some(index), true) = (grid.zero_line(), rigid > 0) {
            return Err(CoreError::ZeroFrequencyWithRigidModes {
                model: self.name.clone(),
                index,
                rigid_modes: rigid,
            });
        }
        Ok(())
    }

    /// The model keeping only the modes with indices `modes` (in that order). The residual
    /// flexibility is dropped: it belongs to one particular truncation.
    pub fn select_modes(&self, modes: &[usize]) -> Result<Self> {
        if let Some(&bad) = modes.iter().find(|&&r| r >= self.nmodes()) {
            return Err(CoreError::InvalidModalData {
                model: self.name.clone(),
                mode: bad,
                reason: format!("mode index out of range (model has {} modes)", self.nmodes()),
            });
        }
        Ok(Self {
            name: self.name.clone(),
            dofs: self.dofs.clone(),
            shapes: Mat::from_fn(self.dofs.len(), modes.len(), |i, k| self.shapes[(i, modes[k])]),
            omega: modes.iter().map(|&r| self.omega[r]).collect(),
            zeta: modes.iter().map(|&r| self.zeta[r]).collect(),
            modal_mass: modes.iter().map(|&r| self.modal_mass[r]).collect(),
            residual: None,
        })
    }

    /// The static flexibility Σ_{r ∈ modes} φ_r φ_rᵀ / (m_r ω_r²) of the modes with indices
    /// `modes` at the model's DOFs, rigid-body modes (no static flexibility) skipped: the
    /// residual flexibility those modes leave when a truncation drops them. One GEMM of the
    /// shapes scaled by 1/(√m_r ω_r), made exactly symmetric.
    pub fn static_flexibility(&self, modes: &[usize]) -> Result<Mat<f64>> {
        if let Some(&bad) = modes.iter().find(|&&r| r >= self.nmodes()) {
            return Err(CoreError::InvalidModalData {
                model: self.name.clone(),
                mode: bad,
                reason: format!("mode index out of range (model has {} modes)", self.nmodes()),
            });
        }
        let elastic: Vec<usize> = modes.iter().copied().filter(|&r| self.omega[r] > 0.0).collect();
        let scaled = Mat::from_fn(self.dofs.len(), elastic.len(), |i, k| {
            let r = elastic[k];
            self.shapes[(i, r)] / (self.modal_mass[r].sqrt() * self.omega[r])
        });
        let r = &scaled * scaled.transpose();
        Ok(Mat::from_fn(r.nrows(), r.ncols(), |i, j| 0.5 * (r[(i, j)] + r[(j, i)])))
    }

    /// The same model with its DOFs relabelled (`dofs` in the same order, one per row), its
    /// residual flexibility kept.
    pub fn relabelled(&self, dofs: DofSet) -> Result<Self> {
        if dofs.len() != self.dofs.len() {
            return Err(CoreError::DimensionMismatch {
                context: format!("relabelled DOFs of `{}`", self.name),
                expected: self.dofs.len(),
                found: dofs.len(),
            });
        }
        Ok(Self { dofs, ..self.clone() })
    }

    /// The same model without its residual flexibility.
    pub fn without_residual(mut self) -> Self {
        self.residual = None;
        self
    }

    /// The first `n` modes (all if fewer).
    pub fn truncated(&self, n: usize) -> Self {
        let modes: Vec<usize> = (0..n.min(self.nmodes())).collect();
        self.select_modes(&modes).expect("indices are in range")
    }

    /// The modes with natural frequency ≤ `hz`.
    pub fn modes_up_to_hz(&self, hz: f64) -> Self {
        let w = 2.0 * std::f64::consts::PI * hz;
        let modes: Vec<usize> = (0..self.nmodes()).filter(|&r| self.omega[r] <= w).collect();
        self.select_modes(&modes).expect("indices are in range")
    }

    /// The model at a subset of its DOFs (mode shapes and residual restricted).
    pub fn restricted(&self, dofs: &[Dof]) -> Result<Self> {
        let proj = Projection::new(&self.dofs, &[], dofs)?;
        Ok(self.projected_by(&proj))
    }

    /// The model at virtual points (exact path: φ_q = T φ_n) followed by kept DOFs.
    pub fn project(&self, points: &[&VirtualPoint], keep: &[Dof]) -> Result<Self> {
        let proj = Projection::new(&self.dofs, points, keep)?;
        Ok(self.projected_by(&proj))
    }

    /// The model mapped by a projection built on this model's DOFs.
    pub fn projected_by(&self, proj: &Projection) -> Self {
        Self {
            name: self.name.clone(),
            dofs: proj.dofs().clone(),
            shapes: proj.apply_real(self.shapes.as_ref()),
            omega: self.omega.clone(),
            zeta: self.zeta.clone(),
            modal_mass: self.modal_mass.clone(),
            residual: self.residual.as_ref().map(|r| proj.apply_two_sided_real(r.as_ref())),
        }
    }

    /// Square receptance matrix over `dofs` on `grid`.
    pub fn receptance(&self, grid: &FrequencyGrid, dofs: &[Dof]) -> Result<FrfArray> {
        let sub = self.restricted(dofs)?;
        let factors = ModalFactors::new(&sub, grid)?;
        let mut ws = SynthesisWorkspace::default();
        let set = sub.dofs().clone();
        let mut out = FrfArray::zeros(grid.clone(), set.clone(), set);
        factors.synthesize_symmetric(sub.shapes(), sub.residual(), &mut ws, out.data_mut());
        Ok(out)
    }

    /// Receptances from `inputs` to `outputs` on `grid`.
    pub fn cross_receptance(&self, grid: &FrequencyGrid, outputs: &[Dof], inputs: &[Dof]) -> Result<FrfArray> {
        let all: Vec<Dof> = {
            let mut v = outputs.to_vec();
            v.extend(inputs.iter().filter(|d| !outputs.contains(d)));
            v
        };
        let full = self.receptance(grid, &all)?;
        full.select(outputs, inputs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::c64;
    use crate::dof::Direction;

    fn two_dof_model() -> ModalModel {
        let dofs = DofSet::of_points(&[1, 2], &[Direction::Ux], "t").unwrap();
        let shapes = Mat::from_fn(2, 2, |i, j| [[0.6, 0.8], [0.8, -0.6]][i][j]);
        ModalModel::new("two", dofs, shapes, vec![10.0, 30.0], vec![0.01, 0.05], vec![1.0, 2.0]).unwrap()
    }

    #[test]
    fn synthesis_matches_hand_sum() {
        let m = two_dof_model();
        let grid = FrequencyGrid::from_hz(vec![0.5, 2.0, 4.7]).unwrap();
        let y = m.receptance(&grid, m.dofs().as_slice()).unwrap();
        for f in 0..grid.len() {
            let w = grid.omega(f);
            for i in 0..2 {
                for j in 0..2 {
                    let mut e = c64::new(0.0, 0.0);
                    for r in 0..2 {
                        let wr = m.omega()[r];
                        let den = c64::new(wr * wr - w * w, 2.0 * m.zeta()[r] * w * wr) * m.modal_mass()[r];
                        e += m.shapes()[(i, r)] * m.shapes()[(j, r)] / den;
                    }
                    let g = y.get(f, i, j);
                    assert!((g - e).norm() <= 1e-13 * e.norm(), "{g} vs {e}");
                }
            }
        }
    }

    #[test]
    fn rigid_modes_reject_zero_hz_and_validation_names_mode() {
        let dofs = DofSet::of_points(&[1], &[Direction::Ux], "t").unwrap();
        let m = ModalModel::new(
            "free",
            dofs.clone(),
            Mat::from_fn(1, 1, |_, _| 1.0),
            vec![0.0],
            vec![0.0],
            vec![1.0],
        )
        .unwrap();
        let g = FrequencyGrid::linear(0.0, 10.0, 3).unwrap();
        assert!(m.check_grid(&g).unwrap_err().to_string().contains("free"));
        assert!(m.receptance(&g, dofs.as_slice()).is_err());
        let e = ModalModel::new(
            "bad",
            dofs,
            Mat::from_fn(1, 1, |_, _| 1.0),
            vec![1.0],
            vec![1.5],
            vec![1.0],
        )
        .unwrap_err();
        assert!(matches!(e, CoreError::InvalidModalData { mode: 0, .. }));
    }

    #[test]
    fn modal_data_whose_terms_overflow_are_refused() {
        let dofs = DofSet::of_points(&[1, 2], &[Direction::Ux], "t").unwrap();
        let model = |shape: f64, hz: f64, mass: f64| {
            ModalModel::from_hz(
                "corrupt",
                dofs.clone(),
                Mat::from_fn(2, 2, |i, r| if (i, r) == (1, 1) { shape } else { 0.5 }),
                &[10.0, hz],
                vec![0.02; 2],
                vec![1.0, mass],
            )
        };
        // At the edge: |φ|² / m just representable.
        assert!(model(1e154, 20.0, 1.0).is_ok());
        for (shape, hz, mass, needle) in [
            (1e300, 20.0, 1.0, "overflow its receptance terms"),
            (0.5, 20.0, 1e-320, "over modal mass 1e-320"),
            (0.5, 1e160, 1.0, "overflows ω²"),
        ] {
            let e = model(shape, hz, mass).unwrap_err();
            assert!(matches!(e, CoreError::InvalidModalData { mode: 1, .. }), "{e:?}");
            assert!(e.to_string().contains(needle), "{e}");
        }
    }

    #[test]
    fn static_flexibility_is_the_dropped_modes_share_of_k_inverse() {
        // A 2-DOF chain, fixed–k–m–k–m: K = k [[2, −1], [−1, 1]], M = m I. Its two modes in
        // closed form; both modes' static flexibilities sum to K⁻¹ = (1/k) [[1, 1], [1, 2]].
        let (k, m) = (4.0e6, 2.0);
        let (w1, w2) = (
            (0.5 * (3.0 - 5f64.sqrt()) * k / m).sqrt(),
            (0.5 * (3.0 + 5f64.sqrt()) * k / m).sqrt(),
        );
        // Mode shapes from (K − ω² M) φ = 0: φ = [1, 2 − ω² m / k], mass-normalised below.
        let shape = |w: f64| [1.0, 2.0 - w * w * m / k];
        let (p1, p2) = (shape(w1), shape(w2));
        let mass = |p: [f64; 2]| m * (p[0] * p[0] + p[1] * p[1]);
        let dofs = DofSet::of_points(&[1, 2], &[Direction::Ux], "chain").unwrap();
        let model = ModalModel::new(
            "chain",
            dofs,
            Mat::from_fn(2, 2, |i, r| if r == 0 { p1[i] } else { p2[i] }),
            vec![w1, w2],
            vec![0.0, 0.0],
            vec![mass(p1), mass(p2)],
        )
        .unwrap();
        let both = model.static_flexibility(&[0, 1]).unwrap();
        let k_inv = [[1.0 / k, 1.0 / k], [1.0 / k, 2.0 / k]];
        for i in 0..2 {
            for j in 0..2 {
                assert!((both[(i, j)] - k_inv[i][j]).abs() <= 1e-12 * k_inv[1][1], "({i}, {j})");
            }
        }
        // The second mode alone: its term φφᵀ/(m ω²), and exactly symmetric.
        let second = model.static_flexibility(&[1]).unwrap();
        let term = |i: usize, j: usize| p2[i] * p2[j] / (mass(p2) * w2 * w2);
        for i in 0..2 {
            for j in 0..2 {
                assert!((second[(i, j)] - term(i, j)).abs() <= 1e-12 * term(1, 1).abs().max(term(0, 0).abs()));
            }
        }
        assert_eq!(second[(0, 1)].to_bits(), second[(1, 0)].to_bits());
        assert!(model.static_flexibility(&[2]).is_err());
        // Relabelling keeps the residual; dropping it removes it.
        let with = model.clone().with_residual(second).unwrap();
        let labels = DofSet::of_points(&[7, 8], &[Direction::Ux], "moved").unwrap();
        let moved = with.relabelled(labels).unwrap();
        assert_eq!(moved.dofs().get(1).point, 8);
        assert_eq!(moved.residual().unwrap()[(1, 1)], with.residual().unwrap()[(1, 1)]);
        assert!(moved.without_residual().residual().is_none());
        let short = DofSet::of_points(&[7], &[Direction::Ux], "short").unwrap();
        assert!(with.relabelled(short).is_err());
    }

    #[test]
    fn residual_is_added_as_constant() {
        let m = two_dof_model();
        let r = Mat::from_fn(2, 2, |i, j| if i == j { 1e-3 } else { 2e-4 });
        let mr = m.clone().with_residual(r).unwrap();
        let grid = FrequencyGrid::from_hz(vec![1.0]).unwrap();
        let a = m.receptance(&grid, m.dofs().as_slice()).unwrap();
        let b = mr.receptance(&grid, m.dofs().as_slice()).unwrap();
        assert!((b.get(0, 0, 1) - a.get(0, 0, 1) - c64::new(2e-4, 0.0)).norm() < 1e-15);
    }
}
