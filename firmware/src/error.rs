//! The crate's one error type.

use crate::capacity::PLANNER_CAPACITIES;
use crate::schedule::SCHEDULE_CAPACITY;

/// Errors the firmware reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum FirmwareError {
    /// The controller schedule is full; the controller was not queued.
    #[error("controller schedule full ({SCHEDULE_CAPACITY} steps)")]
    ScheduleFull,
    /// The link to the robot failed to deliver sensors or accept a command.
    #[error("robot link failed")]
    Link,
    /// A planner capacity (search nodes) this build has no planner for.
    #[error("no planner with room for {0} search nodes (one of {PLANNER_CAPACITIES:?})")]
    PlannerCapacity(usize),
}
