//! What the in-process firmware's planner shows at a tick, logged beside
//! each [`TickSample`](crate::closed_loop::TickSample) for the animation.

use canid_firmware::{Firmware, NavigatorStats};
use canid_firmware_host::HostPlanner;

/// What the in-process firmware's planner showed at a tick: only what the
/// firmware exposes (its schedule and its navigator's counters).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannerSnapshot {
    /// Controllers queued for the steps after the current one.
    pub queued: usize,
    /// The navigator's counters, when the firmware has one (a mesh table:
    /// the run has a gap).
    pub navigator: Option<NavigatorStats>,
}

impl PlannerSnapshot {
    /// The snapshot of `firmware` now.
    pub fn of(firmware: &mut Firmware<HostPlanner>) -> PlannerSnapshot {
        PlannerSnapshot {
            // `schedule_mut` is the firmware's one accessor; only read here.
            queued: firmware.schedule_mut().len(),
            navigator: firmware.planner().0.as_deref().map(|n| n.stats()),
        }
    }
}
