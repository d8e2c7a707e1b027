//! The gait phase machine and the apex detector, driven only by sensor values.
//!
//! A step runs from one flight apex to the next (the Poincare section of SPEC
//! section 3, [`crate::apex`]). The apex is the first downward zero crossing
//! of the COM vertical velocity while both toes are off the ground *after a
//! rear stance has ended*: the short flight a bound may have between front
//! liftoff and rear touchdown is not a section crossing.
//!
//! One machine for both sides of the loop: the firmware drives it from its
//! sensor samples, the simulators from their exact contact events, so both
//! agree on where a step ends.

/// Where in the stride the robot is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GaitPhase {
    /// Flight that will not end in an apex: after the apex, or between front
    /// and rear stance.
    Descending,
    /// At least one toe is on the ground.
    Stance,
    /// Flight after rear liftoff, COM still rising: the apex comes next.
    Ascending,
}

impl GaitPhase {
    /// A small number for logs and telemetry.
    pub fn code(self) -> u8 {
        match self {
            GaitPhase::Descending => 0,
            GaitPhase::Stance => 1,
            GaitPhase::Ascending => 2,
        }
    }
}

/// Tracks the gait phase from contact switches and the COM vertical velocity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PhaseMachine {
    phase: GaitPhase,
    rear_stance_seen: bool,
}

impl PhaseMachine {
    /// A machine that starts at an apex (descending flight).
    pub const fn at_apex() -> Self {
        PhaseMachine {
            phase: GaitPhase::Descending,
            rear_stance_seen: false,
        }
    }

    /// The current phase.
    pub fn phase(&self) -> GaitPhase {
        self.phase
    }

    /// Advances the machine with one sensor sample; returns true when this
    /// sample is the first one past an apex.
    pub fn update(
        &mut self,
        rear_contact: bool,
        front_contact: bool,
        com_vertical_velocity: f32,
    ) -> bool {
        if rear_contact || front_contact {
            self.phase = GaitPhase::Stance;
            self.rear_stance_seen |= rear_contact;
            return false;
        }
        match self.phase {
            GaitPhase::Stance => {
                self.phase = if self.rear_stance_seen {
                    GaitPhase::Ascending
                } else {
                    GaitPhase::Descending
                };
                self.check_apex(com_vertical_velocity)
            }
            GaitPhase::Ascending => self.check_apex(com_vertical_velocity),
            GaitPhase::Descending => false,
        }
    }

    fn check_apex(&mut self, com_vertical_velocity: f32) -> bool {
        if self.phase == GaitPhase::Ascending && com_vertical_velocity <= 0.0 {
            self.phase = GaitPhase::Descending;
            self.rear_stance_seen = false;
            true
        } else {
            false
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_apex_per_stride_and_none_in_the_gathered_flight() {
        let mut m = PhaseMachine::at_apex();
        // Falling after the apex: no apex.
        assert!(!m.update(false, false, -1.0));
        // Front stance, then a short flight with the COM turning over: no apex.
        assert!(!m.update(false, true, -0.5));
        assert!(!m.update(false, false, 0.2));
        assert!(!m.update(false, false, -0.1));
        assert_eq!(m.phase(), GaitPhase::Descending);
        // Rear stance, liftoff while rising, then the turn-over: one apex.
        assert!(!m.update(true, false, 0.5));
        assert!(!m.update(false, false, 0.4));
        assert_eq!(m.phase(), GaitPhase::Ascending);
        assert!(m.update(false, false, -0.01));
        assert!(!m.update(false, false, -0.2));
        assert_eq!(m.phase(), GaitPhase::Descending);
    }
}
