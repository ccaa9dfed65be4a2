//! Multi-point coupling with flexible joints (THEORY §5): for components with block-diagonal
//! receptance Y and signed Boolean gaps g = B u, per frequency
//!
//! ```text
//! A(ω)     = −(B Y Bᵀ + K_j⁻¹)⁻¹ (B Y)_{:,O}
//! Y_c,OO   = Y_OO + (Y Bᵀ)_{O,:} A
//! ```
//!
//! B is stored sparsely (each gap row touches one point on each side), so forming B Y, B Y Bᵀ
//! and (Y Bᵀ)_O costs O(rows · point size · block size) instead of dense products. Pairs with
//! both ends on one component need no special case: the cross terms come from the same block.
//!
//! [`reference`](mod@reference) states the formula as plain dense code (the tests' oracle);
//! [`CouplingPlan`] (`plan.rs`) precomputes a problem's sparse structure once; the batch kernel
//! (`kernel.rs`) evaluates it on [`LANES`] lines at a time;
//! [`CouplingPlan::couple_components`] (`components.rs`) drives it over a whole grid from
//! tabulated or modal components, and [`CouplingPlan::couple`] (`couple.rs`) over FRF arrays.

mod blocks;
mod components;
mod couple;
mod kernel;
mod lanes;
mod plan;
pub mod reference;
#[cfg(test)]
mod tests;

pub use blocks::{LaneBlock, LaneBlocks};
pub use components::Component;
pub use couple::{CoupledFrf, CouplingOptions};
pub use kernel::CouplingWorkspace;
pub use plan::{CouplingPlan, PointMap};

use lanes::*;
use plan::*;

use faer::{MatMut, MatRef};

use crate::batch_lu::{BatchLu, ConditionEstimate, LANES};
use crate::c64;
use crate::complex_lanes::{ComplexLanes, SplitLanes, SplitLanesMut};
use crate::dof::{Direction, Dof, DofSet};
use crate::error::{CoreError, Result};
use crate::frf::FrfArray;
use crate::joint::{Joint, JointDirection};
use crate::simd::{prefetch_l2, Lanes};

/// A point of one component: the component's index and the point id of its DOF labels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PointRef {
    /// Index into the component list.
    pub component: usize,
    /// Point id (virtual point or node).
    pub point: u64,
}

/// One contact pair: gap g = Q (u_b − u_a) in the joint frame, joint force λ = K_j g.
#[derive(Debug, Clone)]
pub struct ContactPair {
    /// Name used in errors.
    pub name: String,
    /// First point.
    pub a: PointRef,
    /// Second point.
    pub b: PointRef,
    /// The joint; its DOF count (3 or 6) selects which DOFs of the points are coupled.
    pub joint: Joint,
}

/// A DOF of one component, requested as output (or kept for a later stage).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OutputRef {
    /// Index into the component list.
    pub component: usize,
    /// The DOF label within that component.
    pub dof: Dof,
}
