//! rcsa-machine: machine descriptions in YAML, validated into a petgraph of substructures
//! (nodes) and contact pairs (edges).
//!
//! [`load::parse_machine`] is the one place YAML is parsed ([`schema`] types, unknown fields
//! rejected); [`validate::validate`] checks the semantics and reports every problem with its YAML
//! path and line. [`build`] makes the substructures, [`plan`] the coupling stages, [`Model`]
//! holds a machine with both, [`stages`] couples them at a pose with a cache, [`sweep`] runs
//! many poses and [`verify`] holds the
//! independent references.

pub mod build;
pub mod error;
pub mod labels;
pub mod load;
mod machine;
pub mod model;
pub mod plan;
pub mod pose;
pub mod resolved;
pub mod schema;
pub mod stages;
pub mod sweep;
pub mod validate;
pub mod verify;

pub use error::{MachineError, Problem, Result};
pub use load::parse_machine;
pub use model::Model;
/// Meshes with this many free DOFs or more, given a mode selection, are solved for the selected
/// lowest modes only (the sparse eigensolver).
pub use rcsa_fe::SPARSE_FROM;
pub use resolved::{AxisId, ContactId, NamedId, SubId};
pub use validate::{validate, Machine, MAX_COORDINATE, MAX_FE_DOFS, MIN_ELEMENT_LENGTH};

/// Parses and validates a machine description.
pub fn load_machine(text: &str, file: &str) -> Result<Machine> {
    validate(parse_machine(text, file)?, text, file)
}

/// The JSON Schema of the machine YAML, generated from the schema types (pretty-printed).
pub fn json_schema() -> String {
    let schema = schemars::schema_for!(schema::MachineFile);
    let mut s = serde_json::to_string_pretty(&schema).expect("a schema always serialises");
    s.push('\n');
    s
}
