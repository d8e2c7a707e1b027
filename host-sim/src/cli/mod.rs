//! The commands of `canid-host-sim`, one module each.
//!
//! * [`bound`]: the closed-loop run and its files.
//! * [`replay`]: a bus log through the firmware node.
//! * [`bus`]: the bus budget and the DBC.

pub mod bound;
pub mod bus;
pub mod replay;

use canid_host_sim::SimError;

/// How a command ended (the exit status follows it).
pub enum Outcome {
    /// Every step completed; the frames were identical; done.
    Completed,
    /// The robot fell; the outputs could not be written if there is an
    /// error (the fall still decides the exit status).
    Fell(Option<SimError>),
    /// A replay's frames differ from the log's.
    Differs,
    /// A replay's log has no firmware frame to compare with.
    NothingCompared,
    /// A signal stopped the run; the outputs could not be written if there
    /// is an error (the signal still decides the exit status).
    Interrupted(canid_host_sim::interrupt::Signal, Option<SimError>),
}

/// Exits with clap's usage error (status 2) for `message`.
pub fn usage_error(message: impl std::fmt::Display) -> ! {
    use clap::CommandFactory;
    crate::Cli::command()
        .error(clap::error::ErrorKind::ArgumentConflict, message)
        .exit()
}

/// The committed mesh table, relative to the workspace.
pub const COMMITTED_TABLE: &str = "mesh-tables/tables/canid8.mesh";
