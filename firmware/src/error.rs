//! The crate's one error type.

use core::fmt;

/// Errors the firmware reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum FirmwareError {
    /// The controller schedule is full; the controller was not queued.
    ScheduleFull,
    /// The link to the robot failed to deliver sensors or accept a command.
    Link,
    /// A planner capacity (search nodes) this build has no planner for.
    PlannerCapacity(usize),
}

impl fmt::Display for FirmwareError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FirmwareError::ScheduleFull => write!(
                f,
                "controller schedule full ({} steps)",
                crate::schedule::SCHEDULE_CAPACITY
            ),
            FirmwareError::Link => write!(f, "robot link failed"),
            FirmwareError::PlannerCapacity(n) => write!(
                f,
                "no planner with room for {n} search nodes (one of {:?})",
                crate::capacity::PLANNER_CAPACITIES
            ),
        }
    }
}

#[cfg(any(test, feature = "std"))]
impl std::error::Error for FirmwareError {}
