//! The crate's one error type.

use canid_host_sim::SimError;
use canid_plant::Failure;
use canid_shared::SharedError;
use std::fmt;
use std::path::PathBuf;

/// What can go wrong in the offline tools.
#[derive(Debug)]
#[non_exhaustive]
pub enum MeshToolError {
    /// Reading an input (limit cycles, a mesh table) or drawing with the
    /// simulator's helpers failed.
    Sim(SimError),
    /// An output could not be written.
    Write {
        /// The file or directory.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// Drawing a figure failed.
    Plot {
        /// The image.
        path: PathBuf,
        /// The plotting library's message.
        message: String,
    },
    /// A result did not serialize to JSON.
    Json(serde_json::Error),
    /// The mesh did not encode as a table.
    Table(SharedError),
    /// The mesh grew past its node limit.
    TooManyNodes {
        /// The limit.
        max: usize,
        /// Steps simulated until then.
        simulated: u64,
    },
    /// A mesh step lost its link to the firmware: a transport error where
    /// the firmware runs in-process, so a bug, not a failure of the robot.
    LinkLost,
    /// The u1 limit-cycle search fell from its starting guess.
    Fell(Failure),
    /// The u1 limit cycle came out unstable.
    Unstable,
    /// The progress bar's template did not parse.
    Progress(String),
    /// An internal invariant did not hold (a bug).
    Internal(&'static str),
    /// An argument out of its range.
    Argument(String),
    /// The 4-DOF study could not start (its nominal controller fell).
    FourDof(String),
    /// The apex feedback could not be designed (a finite-difference step
    /// fell, or the Riccati iteration did not settle).
    FeedbackDesign(String),
}

impl fmt::Display for MeshToolError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MeshToolError::Sim(e) => write!(f, "{e}"),
            MeshToolError::Write { path, source } => {
                write!(f, "cannot write {}: {source}", path.display())
            }
            MeshToolError::Plot { path, message } => {
                write!(f, "plot {}: {message}", path.display())
            }
            MeshToolError::Json(e) => write!(f, "JSON: {e}"),
            MeshToolError::Table(e) => write!(f, "mesh table: {e}"),
            MeshToolError::TooManyNodes { max, simulated } => write!(
                f,
                "mesh exceeds {max} nodes (after {simulated} simulated steps): raise d_thr"
            ),
            MeshToolError::LinkLost => write!(
                f,
                "a mesh step lost its in-process link to the firmware (a bug: it cannot fail)"
            ),
            MeshToolError::Fell(failure) => {
                write!(f, "u1 fell from the crude initial guess: {failure}")
            }
            MeshToolError::Unstable => write!(f, "u1 did not come out stable"),
            MeshToolError::Progress(e) => write!(f, "progress bar: {e}"),
            MeshToolError::Internal(what) => write!(f, "internal: {what}"),
            MeshToolError::Argument(what) => write!(f, "{what}"),
            MeshToolError::FourDof(what) => write!(f, "4-DOF study: {what}"),
            MeshToolError::FeedbackDesign(what) => write!(f, "apex feedback design: {what}"),
        }
    }
}

impl std::error::Error for MeshToolError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            MeshToolError::Sim(e) => Some(e),
            MeshToolError::Write { source, .. } => Some(source),
            MeshToolError::Json(e) => Some(e),
            MeshToolError::Table(e) => Some(e),
            _ => None,
        }
    }
}

impl From<SimError> for MeshToolError {
    fn from(e: SimError) -> MeshToolError {
        MeshToolError::Sim(e)
    }
}

impl From<serde_json::Error> for MeshToolError {
    fn from(e: serde_json::Error) -> MeshToolError {
        MeshToolError::Json(e)
    }
}

impl From<SharedError> for MeshToolError {
    fn from(e: SharedError) -> MeshToolError {
        MeshToolError::Table(e)
    }
}
