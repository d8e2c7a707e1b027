//! The crate's one error type.

use canid_host_sim::SimError;
use canid_plant::Failure;
use canid_shared::SharedError;
use std::path::PathBuf;

/// What can go wrong in the offline tools.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MeshToolError {
    /// Reading an input (limit cycles, a mesh table) or drawing with the
    /// simulator's helpers failed.
    #[error("{0}")]
    Sim(#[from] SimError),
    /// An output could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file or directory.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// Drawing a figure failed.
    #[error("plot {}: {message}", path.display())]
    Plot {
        /// The image.
        path: PathBuf,
        /// The plotting library's message.
        message: String,
    },
    /// A result did not serialize to JSON.
    #[error("JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// The mesh did not encode as a table.
    #[error("mesh table: {0}")]
    Table(#[from] SharedError),
    /// The mesh grew past its node limit.
    #[error("mesh exceeds {max} nodes (after {simulated} simulated steps): raise d_thr")]
    TooManyNodes {
        /// The limit.
        max: usize,
        /// Steps simulated until then.
        simulated: u64,
    },
    /// A mesh step lost its link to the firmware: a transport error where
    /// the firmware runs in-process, so a bug, not a failure of the robot.
    #[error("a mesh step lost its in-process link to the firmware (a bug: it cannot fail)")]
    LinkLost,
    /// The u1 limit-cycle search fell from its starting guess.
    #[error("u1 fell from the crude initial guess: {0}")]
    Fell(Failure),
    /// The u1 limit cycle came out unstable.
    #[error("u1 did not come out stable")]
    Unstable,
    /// The limit-cycle node failed its goal check: u1 from its own cell
    /// does not stay near the limit cycle.
    #[error("the limit-cycle node is no goal: u1 from its cell does not stay near the limit cycle (mesh::samples::GoalCheck)")]
    LimitCycleNotAGoal,
    /// The progress bar's template did not parse.
    #[error("progress bar: {0}")]
    Progress(String),
    /// An internal invariant did not hold (a bug).
    #[error("internal: {0}")]
    Internal(&'static str),
    /// An argument out of its range.
    #[error("{0}")]
    Argument(String),
    /// A robustness distribution (a file's key or value) is not what it
    /// should be, or a draw is no plant.
    #[error("distribution: {0}")]
    Distribution(String),
    /// The 4-DOF study could not start (its nominal controller fell).
    #[error("4-DOF study: {0}")]
    FourDof(String),
    /// The apex feedback could not be designed (a finite-difference step
    /// fell, or the Riccati iteration did not settle).
    #[error("apex feedback design: {0}")]
    FeedbackDesign(String),
}
