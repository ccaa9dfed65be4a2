//! [`Model`]: a validated machine with everything a sweep needs, checked to belong together
//! once: its built substructures, its coupling plan and the frequency grid.

use rcsa_core::FrequencyGrid;

use crate::build::{build_all, check_built, Substructure};
use crate::error::Result;
use crate::plan::{check_plan, plan, Plan};
use crate::validate::Machine;

/// A machine ready to couple at any pose: what [`crate::sweep::sweep`] takes.
#[derive(Debug, Clone)]
pub struct Model {
    machine: Machine,
    substructures: Vec<Substructure>,
    plan: Plan,
    grid: FrequencyGrid,
}

impl Model {
    /// Builds every substructure of `machine` and plans its stages; the grid is the machine's
    /// [`Machine::grid`].
    pub fn build(machine: Machine) -> Result<Self> {
        let substructures = build_all(&machine)?;
        let plan = plan(&machine)?;
        let grid = machine.grid().clone();
        Self::new(machine, substructures, plan, grid)
    }

    /// The model of parts made separately (substructures built with progress reports, a
    /// user's plan, another grid). Fails unless `substructures` are `machine`'s, in its order,
    /// and `plan` is the plan of `machine`.
    pub fn new(machine: Machine, substructures: Vec<Substructure>, plan: Plan, grid: FrequencyGrid) -> Result<Self> {
        check_built(&machine, &substructures)?;
        check_plan(&machine, &plan)?;
        Ok(Self {
            machine,
            substructures,
            plan,
            grid,
        })
    }

    /// The validated description.
    pub fn machine(&self) -> &Machine {
        &self.machine
    }

    /// The built substructures, in the description's order.
    pub fn substructures(&self) -> &[Substructure] {
        &self.substructures
    }

    /// The coupling stages.
    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// The frequency grid every pose is coupled on.
    pub fn grid(&self) -> &FrequencyGrid {
        &self.grid
    }

    /// The same model on another grid.
    pub fn with_grid(self, grid: FrequencyGrid) -> Self {
        Self { grid, ..self }
    }
}
