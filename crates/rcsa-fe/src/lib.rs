//! rcsa-fe: small finite-element models that serve as the independent verification reference.
//!
//! Springs, lumped masses, 3-D beams and hex8 solids ([`element`], [`model`]), structured
//! generators ([`mesh`]), modal analysis into a [`rcsa_core::ModalModel`] (dense, [`eigen`], or
//! sparse block Lanczos for the lowest modes of large meshes, [`sparse_eigen`]),
//! and the direct FRF of coupled full-order models with the same interface idealisation as FBS
//! or with distributed springs ([`direct`]).

pub mod direct;
mod double_double;
pub mod eigen;
pub mod element;
pub mod error;
mod low_rank_damping;
pub mod material;
pub mod mesh;
pub mod model;
mod refinement;
pub mod residual;
pub mod sparse_eigen;

pub use direct::{
    Attachment, CoupledFeSystem, DampedModes, DampingSolve, DirectOptions, DistributedJoint, FeJoint, Part,
};
pub use eigen::{
    damping_ratios, modal_analysis, modal_analysis_of_matrices, residual_flexibility, EigenSolver, ModalOptions,
    DENSE_DOF_LIMIT, RIGID_TOLERANCE, SPARSE_FROM,
};
pub use error::{FeError, Result};
pub use material::{Material, Section};
pub use mesh::{BeamLine, BoxMesh, Face};
pub use model::{Assembled, Damping, Element, FeModel};
pub use residual::missing_mode_flexibility;
pub use sparse_eigen::{lowest_eigenpairs, LowestModes};
