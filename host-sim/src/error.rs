//! The crate's one error type (failures of the robot are [`crate::Failure`]
//! values, not errors).

use std::fmt;
use std::path::PathBuf;

/// What can go wrong around a simulation: its input files and its outputs.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum SimError {
    /// A file could not be read or written.
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        message: String,
        /// What to do about it.
        hint: &'static str,
    },
    /// A file was read but its contents are not what they should be.
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Drawing a plot failed.
    Plot(String),
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::Io {
                path,
                message,
                hint,
            } => {
                write!(f, "cannot read {}: {message}", path.display())?;
                if !hint.is_empty() {
                    write!(f, " ({hint})")?;
                }
                Ok(())
            }
            SimError::Format { path, message } => write!(f, "{}: {message}", path.display()),
            SimError::Plot(message) => write!(f, "plot: {message}"),
        }
    }
}

impl std::error::Error for SimError {}

impl From<SimError> for String {
    fn from(e: SimError) -> String {
        e.to_string()
    }
}
