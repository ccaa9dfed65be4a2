//! rcsa-core: the numerical core of receptance coupling substructure analysis.
//!
//! Frequency grids ([`grid`]), DOF labels ([`dof`]), FRF arrays ([`frf`]), modal receptance
//! synthesis ([`modal`], [`synthesis`]), virtual-point projection ([`vpt`]), joints ([`joint`])
//! and multi-point coupling ([`coupling`]). No I/O, no serde: everything here is numbers in SI
//! units with the conventions of THEORY.md (complex-symmetric receptances, right-hand rotations).

pub mod batch_lu;
pub mod complex_lanes;
pub mod coupling;
pub mod cross_estimate;
pub mod dof;
pub mod error;
pub mod frf;
pub mod grid;
pub mod joint;
pub mod modal;
mod simd;
pub mod synthesis;
pub mod vpt;

/// Complex f64, the scalar of every receptance (faer's `c64` is `num_complex::Complex<f64>`).
#[allow(non_camel_case_types)]
pub type c64 = num_complex::Complex<f64>;

pub use batch_lu::ConditionEstimate;
pub use complex_lanes::{ComplexLanes, SplitLanes, SplitLanesMut};
pub use coupling::{
    Component, ContactPair, CoupledFrf, CouplingOptions, CouplingPlan, LaneBlock, LaneBlocks, OutputRef, PointMap,
    PointRef,
};
pub use cross_estimate::{estimate_cross_receptances, CrossEstimate};
pub use dof::{Direction, Dof, DofSet};
pub use error::{CoreError, Result};
pub use frf::FrfArray;
pub use grid::FrequencyGrid;
pub use joint::{Joint, JointDirection};
pub use modal::ModalModel;
pub use simd::{instruction_set, InstructionSet};
pub use synthesis::{ModalFactors, SynthesisWorkspace, CHUNK_LINES};
pub use vpt::{rigid_transfer, Channel, PointKind, Projection, VirtualPoint};
