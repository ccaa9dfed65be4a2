//! The one error type of `rcsa-fe`.

use rcsa_core::{CoreError, Dof};

/// Errors raised while building, analysing or solving small FE models.
#[derive(Debug, thiserror::Error)]
pub enum FeError {
    /// A node id was used twice.
    #[error("model `{model}`: node {node} defined twice")]
    DuplicateNode {
        /// Model name.
        model: String,
        /// Node id.
        node: u64,
    },
    /// An element or constraint refers to a node that does not exist.
    #[error("model `{model}`: {what} refers to unknown node {node}")]
    UnknownNode {
        /// Model name.
        model: String,
        /// The referring item.
        what: String,
        /// Node id.
        node: u64,
    },
    /// A DOF that does not exist in the model was referenced.
    #[error("model `{model}`: DOF {dof} does not exist ({what})")]
    UnknownDof {
        /// Model name.
        model: String,
        /// DOF label.
        dof: Dof,
        /// The referring item.
        what: String,
    },
    /// An element has invalid geometry or properties.
    #[error("model `{model}`, element {element}: {reason}")]
    InvalidElement {
        /// Model name.
        model: String,
        /// Element index.
        element: usize,
        /// What is wrong.
        reason: String,
    },
    /// Invalid material or section data.
    #[error("invalid {what}: {reason}")]
    InvalidProperty {
        /// Material or section.
        what: String,
        /// What is wrong.
        reason: String,
    },
    /// The mass matrix is not positive definite on the free DOFs.
    #[error(
        "model `{model}`: mass matrix is not positive definite on the free DOFs \
         (a DOF without mass, e.g. a rotation with no rotary inertia, near DOF {near})"
    )]
    MassNotPositiveDefinite {
        /// Model name.
        model: String,
        /// A DOF with a non-positive diagonal mass, if found.
        near: String,
    },
    /// An eigen or linear solve failed.
    #[error("model `{model}`: {reason}")]
    SolveFailed {
        /// Model or system name.
        model: String,
        /// What failed.
        reason: String,
    },
    /// The model is too large for the dense solver.
    #[error("model `{model}` has {dofs} free DOFs; the dense solver accepts at most {limit}")]
    TooLarge {
        /// Model name.
        model: String,
        /// Free DOF count.
        dofs: usize,
        /// The limit.
        limit: usize,
    },
    /// Invalid damping definition.
    #[error("model `{model}`: {reason}")]
    InvalidDamping {
        /// Model name.
        model: String,
        /// What is wrong.
        reason: String,
    },
    /// An error from the numerical core.
    #[error(transparent)]
    Core(#[from] CoreError),
}

/// Result alias.
pub type Result<T> = std::result::Result<T, FeError>;
