//! The one error type of `rcsa-io`: every variant names the file and what in it is wrong.

use rcsa_core::CoreError;

/// Errors reading or writing data files.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    /// The file could not be opened, read or written.
    #[error("{path}: {source}")]
    File {
        /// File path.
        path: String,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The file is not valid JSON of the expected shape.
    #[error("{path}:{line}:{column}: {message}")]
    Syntax {
        /// File path.
        path: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The parser's message.
        message: String,
    },
    /// The file parsed but its content is invalid.
    #[error("{path}: {location}: {message}")]
    Invalid {
        /// File path.
        path: String,
        /// Where in the file, e.g. `modes[3].shape`.
        location: String,
        /// What is wrong.
        message: String,
    },
    /// The data did not form a valid model.
    #[error("{path}: {source}")]
    Model {
        /// File path.
        path: String,
        /// The core's error.
        source: CoreError,
    },
}

/// Result alias.
pub type Result<T> = std::result::Result<T, IoError>;
