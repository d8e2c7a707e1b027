//! How much search memory each build gives the planner.
//!
//! [`Planner`](crate::Planner) and [`Navigator`] hold their A* memory
//! inline, sized by a const generic (`N` search nodes, a power of two, a
//! few tens of bytes each). The build chooses `N`: a host keeps a large
//! search, a board sizes its planner to fit its RAM next to the inbox and
//! the stacks.

use crate::navigator::{ApexObservation, ApexPlanner, Navigator};
use crate::schedule::ControllerSchedule;

/// Search nodes of the host firmware (the simulator, the firmware host
/// process, the sweep by default): under 1 MB.
pub const HOST_PLANNER_NODES: usize = 16384;

/// Search nodes of the board firmware (`canid-board`, the emulated-target
/// replay): the largest power of two whose planner (most of the board's
/// RAM statics: docs/board.md) leaves room for the rest of the firmware and
/// the stacks in 128 KiB of RAM.
pub const BOARD_PLANNER_NODES: usize = 2048;

/// The capacities a host can choose at run time (`--planner-nodes`).
pub const PLANNER_CAPACITIES: [usize; 7] = [256, 512, 1024, 2048, 4096, 8192, HOST_PLANNER_NODES];

/// The board's navigator.
pub type BoardNavigator<'t> = Navigator<'t, BOARD_PLANNER_NODES>;

/// The board's navigator by reference: the firmware holds a pointer and
/// the navigator (its planner is most of the firmware's RAM) lives in a
/// static, initialized in place, never moved through the stack.
pub struct BoardPlanner<'n, 't>(pub &'n mut BoardNavigator<'t>);

impl core::fmt::Debug for BoardPlanner<'_, '_> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "BoardPlanner({:?})", self.0.stats)
    }
}

impl ApexPlanner for BoardPlanner<'_, '_> {
    fn at_apex(
        &mut self,
        observation: &ApexObservation,
        schedule: &mut ControllerSchedule,
    ) -> bool {
        self.0.at_apex(observation, schedule)
    }
}

/// A planner capacity a host can choose at run time: one of
/// [`PLANNER_CAPACITIES`] (a host dispatches to the planner of that size).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PlannerCapacity {
    /// 256 search nodes.
    N256,
    /// 512 search nodes.
    N512,
    /// 1024 search nodes.
    N1024,
    /// 2048 search nodes ([`BOARD_PLANNER_NODES`]).
    N2048,
    /// 4096 search nodes.
    N4096,
    /// 8192 search nodes.
    N8192,
    /// 16384 search nodes ([`HOST_PLANNER_NODES`]).
    #[default]
    N16384,
}

impl PlannerCapacity {
    /// The board's capacity.
    pub const BOARD: PlannerCapacity = PlannerCapacity::N2048;

    /// The capacity of `nodes` search nodes, if a host has that planner.
    pub fn from_nodes(nodes: usize) -> Result<PlannerCapacity, crate::FirmwareError> {
        Ok(match nodes {
            256 => PlannerCapacity::N256,
            512 => PlannerCapacity::N512,
            1024 => PlannerCapacity::N1024,
            2048 => PlannerCapacity::N2048,
            4096 => PlannerCapacity::N4096,
            8192 => PlannerCapacity::N8192,
            16384 => PlannerCapacity::N16384,
            n => return Err(crate::FirmwareError::PlannerCapacity(n)),
        })
    }

    /// Search nodes.
    pub const fn nodes(self) -> usize {
        match self {
            PlannerCapacity::N256 => 256,
            PlannerCapacity::N512 => 512,
            PlannerCapacity::N1024 => 1024,
            PlannerCapacity::N2048 => 2048,
            PlannerCapacity::N4096 => 4096,
            PlannerCapacity::N8192 => 8192,
            PlannerCapacity::N16384 => 16384,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_listed_capacity_round_trips_and_others_are_refused() {
        for n in PLANNER_CAPACITIES {
            assert_eq!(PlannerCapacity::from_nodes(n).map(|c| c.nodes()), Ok(n));
        }
        assert_eq!(PlannerCapacity::BOARD.nodes(), BOARD_PLANNER_NODES);
        assert_eq!(PlannerCapacity::default().nodes(), HOST_PLANNER_NODES);
        assert!(PlannerCapacity::from_nodes(3000).is_err());
    }
}
