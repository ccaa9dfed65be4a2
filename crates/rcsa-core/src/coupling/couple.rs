//! [`CouplingPlan::couple`]: the coupling of whole FRF arrays in general (no symmetry assumed),
//! and the options and result of every whole-grid coupling.

use super::*;

impl CouplingPlan {
    /// Couples every line of the components' FRF arrays. Each array must hold (at least) the
    /// required DOFs as both outputs and inputs, on the same grid. The same as
    /// [`CouplingPlan::couple_components`] with every component [`Component::Tabulated`].
    pub fn couple(&self, components: &[&FrfArray], options: &CouplingOptions) -> Result<CoupledFrf> {
        let grid = components
            .first()
            .map(|c| c.grid().clone())
            .ok_or_else(|| CoreError::InvalidCoupling {
                reason: "no components".into(),
            })?;
        let tabulated: Vec<Component<'_>> = components.iter().map(|&c| Component::Tabulated(c)).collect();
        self.couple_components(&grid, &tabulated, options)
    }
}

/// Options of [`CouplingPlan::couple`].
#[derive(Debug, Clone)]
pub struct CouplingOptions {
    /// Keep the A matrix of every line.
    pub keep_a: bool,
    /// Reciprocal condition at or below which the interface counts as singular.
    pub singular_rcond: f64,
    /// How each line's reciprocal condition number is estimated.
    pub condition_estimate: ConditionEstimate,
}

impl Default for CouplingOptions {
    fn default() -> Self {
        // 1e-13 leaves ~3 significant digits at double precision: below that the coupled
        // receptance is noise, and a genuinely singular interface lands far lower.
        Self {
            keep_a: false,
            singular_rcond: 1e-13,
            condition_estimate: ConditionEstimate::HagerHigham,
        }
    }
}

/// Result of [`CouplingPlan::couple`].
#[derive(Debug, Clone)]
pub struct CoupledFrf {
    /// Coupled receptance at the outputs.
    pub receptance: FrfArray,
    /// Reciprocal condition estimate of the interface system per line.
    pub rcond: Vec<f64>,
    /// A matrices, `[line][constraint][output]`, if requested.
    pub a: Option<Vec<c64>>,
    /// Number of constraint rows.
    pub nconstraints: usize,
}
