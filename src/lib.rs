//! rcsa: receptance coupling substructure analysis for position-dependent machine-tool dynamics.
//!
//! This facade re-exports the workspace crates: [`core`] (frequency grids, DOF labels, modal
//! synthesis, virtual points, joints, coupling), [`fe`] (the small FE code that serves as the
//! verification reference), [`io`] (data file formats) and [`machine`] (YAML machine
//! descriptions, planner, sweeps). See `docs/ARCHITECTURE.md` for the crate map and invariants.

pub use rcsa_core as core;
pub use rcsa_fe as fe;
pub use rcsa_io as io;
pub use rcsa_machine as machine;
