//! The crate's one error type (failures of the robot are [`canid_plant::Failure`]
//! values, not errors).

use crate::link::LinkError;
use canid_shared::SharedError;
use std::fmt;
use std::path::PathBuf;

/// What can go wrong around a simulation: its input files, its outputs and
/// the link to a firmware in another process.
#[derive(Debug)]
#[non_exhaustive]
pub enum SimError {
    /// A file could not be read (or is larger than its budget).
    Read {
        /// The file.
        path: PathBuf,
        /// The OS error (`FileTooLarge` over the budget).
        source: std::io::Error,
        /// What to do about it.
        hint: &'static str,
    },
    /// A file or directory could not be written.
    Write {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A file was read but its contents are not what they should be.
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A mesh table was refused by its reader.
    Table {
        /// The file.
        path: PathBuf,
        /// Why.
        source: SharedError,
    },
    /// Drawing a plot failed.
    Plot {
        /// The image.
        path: PathBuf,
        /// The plotting library's message.
        message: String,
    },
    /// The link to the firmware failed (another process over CAN).
    Link(LinkError),
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::Read { path, source, hint } => {
                write!(f, "cannot read {}: {source}", path.display())?;
                if !hint.is_empty() {
                    write!(f, " ({hint})")?;
                }
                Ok(())
            }
            SimError::Write { path, source } => {
                write!(f, "cannot write {}: {source}", path.display())
            }
            SimError::Format { path, message } => write!(f, "{}: {message}", path.display()),
            SimError::Table { path, source } => write!(f, "{}: {source}", path.display()),
            SimError::Plot { path, message } => write!(f, "plot {}: {message}", path.display()),
            SimError::Link(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for SimError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            SimError::Read { source, .. } | SimError::Write { source, .. } => Some(source),
            SimError::Table { source, .. } => Some(source),
            SimError::Link(e) => Some(e),
            SimError::Format { .. } | SimError::Plot { .. } => None,
        }
    }
}

impl From<LinkError> for SimError {
    fn from(e: LinkError) -> SimError {
        SimError::Link(e)
    }
}
