//! The one error type of `rcsa-core`: every variant names the offending item.

use crate::dof::Dof;

/// Errors raised by the numerical core.
///
/// Variants carry the name, index or label of the culprit so that callers (the machine model, the
/// CLI) can report it without guessing.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum CoreError {
    /// The eqs. 7–11 cross-receptance estimate lacks data or got bad modal parameters.
    #[error("cross-receptance estimate: {reason}")]
    CrossEstimate {
        /// What is missing or wrong, naming the DOF or mode.
        reason: String,
    },
    /// An environment variable that rcsa reads has a value it does not know.
    #[error("environment variable {variable}={value:?}: expected {expected}")]
    InvalidEnvironment {
        /// The variable's name.
        variable: &'static str,
        /// Its value.
        value: String,
        /// The values it takes.
        expected: &'static str,
    },
    /// A frequency grid was empty, unsorted, negative or not finite.
    #[error("invalid frequency grid: {reason}")]
    InvalidGrid {
        /// What is wrong with the grid.
        reason: String,
    },
    /// The grid contains 0 Hz but the model has rigid-body modes, whose receptance is infinite there.
    #[error(
        "frequency line {index} is 0 Hz but model `{model}` has {rigid_modes} rigid-body mode(s): \
         their receptance -φφᵀ/ω² is infinite at 0 Hz; start the grid above 0 Hz"
    )]
    ZeroFrequencyWithRigidModes {
        /// Model name.
        model: String,
        /// Index of the 0 Hz line.
        index: usize,
        /// Number of rigid-body modes.
        rigid_modes: usize,
    },
    /// A DOF label appears twice in a set that must be unique.
    #[error("duplicate DOF {dof} in {context}")]
    DuplicateDof {
        /// The repeated label.
        dof: Dof,
        /// Where it was repeated.
        context: String,
    },
    /// A DOF label was looked up but is not present.
    #[error("DOF {dof} not found in {context}")]
    UnknownDof {
        /// The missing label.
        dof: Dof,
        /// Where it was looked for.
        context: String,
    },
    /// Two arrays or matrices that must agree in size do not.
    #[error("dimension mismatch in {context}: expected {expected}, found {found}")]
    DimensionMismatch {
        /// What was being built.
        context: String,
        /// Expected size.
        expected: usize,
        /// Actual size.
        found: usize,
    },
    /// Modal data is invalid (negative frequency, damping outside [0, 1), NaN, …).
    #[error("invalid modal data in `{model}`, mode {mode}: {reason}")]
    InvalidModalData {
        /// Model name.
        model: String,
        /// Index of the offending mode.
        mode: usize,
        /// What is wrong.
        reason: String,
    },
    /// A value that must be finite is NaN or infinite.
    #[error("non-finite value in {context}")]
    NonFinite {
        /// Where it was found.
        context: String,
    },
    /// A virtual-point patch cannot observe some rigid-body DOFs (too few or collinear nodes,
    /// or channels that all miss a motion).
    #[error(
        "virtual point `{point}`: patch of {nodes} node(s) with {channels} channel(s) cannot observe \
         {unobservable}; use at least three non-collinear nodes, channels along every direction, or a \
         3-DOF (translational) point"
    )]
    RankDeficientPatch {
        /// Virtual point name.
        point: String,
        /// Number of patch nodes.
        nodes: usize,
        /// Number of channels (translations) the patch measures.
        channels: usize,
        /// Human-readable description of the unobservable motion(s).
        unobservable: String,
    },
    /// Invalid virtual-point input (no nodes, bad weights, …).
    #[error("virtual point `{point}`: {reason}")]
    InvalidPatch {
        /// Virtual point name.
        point: String,
        /// What is wrong.
        reason: String,
    },
    /// Invalid joint definition.
    #[error("joint `{joint}`, direction {direction}: {reason}")]
    InvalidJoint {
        /// Joint (contact pair) name.
        joint: String,
        /// Direction index in the joint frame (0..6), or 6+ for the frame itself.
        direction: usize,
        /// What is wrong.
        reason: String,
    },
    /// Invalid coupling set-up (unknown component, pair on missing DOFs, duplicate output labels).
    #[error("coupling set-up: {reason}")]
    InvalidCoupling {
        /// What is wrong.
        reason: String,
    },
    /// The interface system B Y Bᵀ + K⁻¹ is singular (or numerically so) at a frequency.
    #[error(
        "interface system singular at {frequency_hz} Hz (line {index}, reciprocal condition {rcond:.3e}); \
         pairs involved: {pairs}"
    )]
    SingularInterface {
        /// Frequency in Hz.
        frequency_hz: f64,
        /// Frequency line index.
        index: usize,
        /// Reciprocal condition estimate.
        rcond: f64,
        /// Names of the contact pairs coupled in this system.
        pairs: String,
    },
}

/// Result alias for the core.
pub type Result<T> = std::result::Result<T, CoreError>;
