//! Which controller runs in each step: a bounded queue of planned
//! controllers, one popped at every apex; with none planned, u1.

use crate::FirmwareError;
use canid_shared::ControllerId;
use heapless::Deque;

/// How many steps ahead a plan may be queued.
pub const SCHEDULE_CAPACITY: usize = 64;

/// The planned controller sequence.
#[derive(Debug, Clone, Default)]
pub struct ControllerSchedule {
    planned: Deque<ControllerId, SCHEDULE_CAPACITY>,
}

impl ControllerSchedule {
    /// An empty schedule (u1 every step).
    pub const fn new() -> Self {
        ControllerSchedule {
            planned: Deque::new(),
        }
    }

    /// Replaces the plan.
    pub fn set(&mut self, plan: &[ControllerId]) -> Result<(), FirmwareError> {
        if plan.len() > SCHEDULE_CAPACITY {
            return Err(FirmwareError::ScheduleFull);
        }
        self.planned.clear();
        for id in plan {
            self.push(*id)?;
        }
        Ok(())
    }

    /// Appends one step to the plan.
    pub fn push(&mut self, id: ControllerId) -> Result<(), FirmwareError> {
        self.planned
            .push_back(id)
            .map_err(|_| FirmwareError::ScheduleFull)
    }

    /// The controller for the step that starts now.
    pub fn next_step(&mut self) -> ControllerId {
        self.planned.pop_front().unwrap_or(ControllerId::PRIMARY)
    }

    /// The planned controllers, the next step's first.
    pub fn iter(&self) -> impl Iterator<Item = ControllerId> + '_ {
        self.planned.iter().copied()
    }

    /// Steps still planned.
    pub fn len(&self) -> usize {
        self.planned.len()
    }

    /// True when nothing is planned.
    pub fn is_empty(&self) -> bool {
        self.planned.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pops_the_plan_then_falls_back_to_u1() {
        let mut s = ControllerSchedule::new();
        let a = ControllerId::new(3).unwrap();
        let b = ControllerId::new(5).unwrap();
        s.set(&[a, b]).unwrap();
        assert_eq!(s.next_step(), a);
        assert_eq!(s.next_step(), b);
        assert_eq!(s.next_step(), ControllerId::PRIMARY);
        let too_long = [a; SCHEDULE_CAPACITY + 1];
        assert_eq!(s.set(&too_long), Err(FirmwareError::ScheduleFull));
    }
}
