//! The crate's one error type (failures of the robot are [`canid_plant::Failure`]
//! values, not errors).

use crate::link::LinkError;
use canid_shared::SharedError;
use std::path::PathBuf;

/// What can go wrong around a simulation: its input files, its outputs and
/// the link to a firmware in another process.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A file could not be read (or is larger than its budget).
    #[error("cannot read {}: {source}{}", path.display(), hint_suffix(hint))]
    Read {
        /// The file.
        path: PathBuf,
        /// The OS error (`FileTooLarge` over the budget).
        source: std::io::Error,
        /// What to do about it.
        hint: &'static str,
    },
    /// A file or directory could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// An output folder is in use by another run (its lock is held).
    #[error(
        "{} is in use by another run (it holds {}): wait for it to end, or give another --out",
        dir.display(),
        lock.display()
    )]
    InUse {
        /// The folder.
        dir: PathBuf,
        /// Its lock file.
        lock: PathBuf,
    },
    /// A file was read but its contents are not what they should be.
    #[error("{}: {message}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A mesh table was refused by its reader.
    #[error("{}: {source}", path.display())]
    Table {
        /// The file.
        path: PathBuf,
        /// Why.
        source: SharedError,
    },
    /// Drawing a plot failed.
    #[error("plot {}: {message}", path.display())]
    Plot {
        /// The image.
        path: PathBuf,
        /// The plotting library's message.
        message: String,
    },
    /// The link to the firmware failed (another process over CAN).
    #[error("{0}")]
    Link(#[from] LinkError),
}

/// ` (hint)`, or nothing for an empty hint.
fn hint_suffix(hint: &str) -> String {
    if hint.is_empty() {
        String::new()
    } else {
        format!(" ({hint})")
    }
}
