//! The one error type of `rcsa-machine`: parse errors with file, line and column; validation
//! problems with file, YAML path and line, all collected rather than stopping at the first.

use std::fmt;

use rcsa_core::CoreError;
use rcsa_fe::FeError;

/// One problem found in a machine description.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// File the description came from.
    pub file: String,
    /// YAML path of the culprit, e.g. `contacts[2].joint.directions[0]`.
    pub path: String,
    /// 1-based line of the culprit when it can be located.
    pub line: Option<usize>,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(l) => write!(f, "{}:{}: {}: {}", self.file, l, self.path, self.message),
            None => write!(f, "{}: {}: {}", self.file, self.path, self.message),
        }
    }
}

/// Errors of the machine model.
#[derive(Debug, thiserror::Error)]
pub enum MachineError {
    /// The YAML could not be parsed into the schema.
    #[error("{file}:{line}:{column}: {message}")]
    Parse {
        /// File name.
        file: String,
        /// 1-based line (0 when unknown).
        line: usize,
        /// 1-based column (0 when unknown).
        column: usize,
        /// serde_yaml's message.
        message: String,
    },
    /// The description parsed but is not a valid machine.
    #[error("{} problem(s):\n{}", .0.len(), .0.iter().map(|p| format!("  {p}")).collect::<Vec<_>>().join("\n"))]
    Invalid(Vec<Problem>),
    /// An error of the numerical core.
    #[error(transparent)]
    Core(#[from] CoreError),
    /// An error of the FE code.
    #[error(transparent)]
    Fe(#[from] FeError),
    /// A sweep's result callback asked it to stop (its own error, such as a file that could
    /// not be written or a signal, is the caller's to report).
    #[error("the sweep was stopped by its result callback after {done} pose(s)")]
    Stopped {
        /// Poses delivered before the stop.
        done: usize,
    },
}

impl MachineError {
    /// Fills in what problems raised after validation (while building, planning or sweeping)
    /// cannot know: the line of each problem's YAML path in `text`, the source of `file`, and
    /// `file` itself where a problem left it empty. Problems of other files keep what they have.
    pub fn located_in(mut self, text: &str, file: &str) -> Self {
        if let MachineError::Invalid(problems) = &mut self {
            for p in problems {
                if p.file.is_empty() {
                    p.file = file.to_string();
                }
                if p.line.is_none() && p.file == file {
                    p.line = crate::load::parse_path(&p.path).and_then(|steps| crate::load::locate(text, &steps));
                }
            }
        }
        self
    }
}

/// Result alias.
pub type Result<T> = std::result::Result<T, MachineError>;
