//! The controller vector u = [th_rl_TD, th_fl_TD, th_f] (paper eq. 28), the
//! seven controllers of paper Sec. IV-D (the stable primary controller u1 and
//! six maneuvers, each changing one entry of u1 by +-5 deg (leg touchdown
//! angles) or +-2 deg (force direction)), and one maneuver beyond the paper:
//! `fl+10`, the front leg's touchdown 10 deg forward.
//!
//! Why `fl+10`: a gap 0.35-0.40 m wide whose near edge is 0.5 m ahead of the
//! front toe has no crossing sequence among the paper's seven, not in the mesh
//! and not in exact simulation (every sequence of three maneuvers and then
//! u1). With `fl+10` such gaps have one; `fl-10` and `rl+-10` as well add no
//! 0.40 m gap that `fl+10` does not cross (docs/planner.md, "Beyond the
//! paper's controllers: fl+10"). A table meshes one [`ControllerSet`]; the
//! paper's seven stay selectable.

use crate::SharedError;
use serde::{Deserialize, Serialize};

/// One low-level controller: what the firmware's flight and stance laws aim for.
///
/// Angles are absolute, from +x, counter-clockwise positive, in degrees as the
/// paper gives them (all seven are exact in f32).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Controller {
    /// Rear leg touchdown angle th_rl_TD, deg.
    pub rear_touchdown_deg: f32,
    /// Front leg touchdown angle th_fl_TD, deg.
    pub front_touchdown_deg: f32,
    /// Rear-stance ground force direction th_f, deg (eq. 27).
    pub force_angle_deg: f32,
}

impl Controller {
    /// `[th_rl_TD, th_fl_TD, th_f]` in degrees.
    pub fn as_degrees(&self) -> [f32; 3] {
        [
            self.rear_touchdown_deg,
            self.front_touchdown_deg,
            self.force_angle_deg,
        ]
    }
}

/// Index of one of the controllers in [`CONTROLLERS`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct ControllerId(u8);

impl ControllerId {
    /// The primary, stable controller u1.
    pub const PRIMARY: ControllerId = ControllerId(0);

    /// The id for index `i`, if there is such a controller.
    pub fn new(i: u8) -> Result<Self, SharedError> {
        if (i as usize) < CONTROLLERS.len() {
            Ok(ControllerId(i))
        } else {
            Err(SharedError::UnknownController(i))
        }
    }

    /// All ids in table order: the paper's seven, then `fl+10`.
    pub fn all() -> impl Iterator<Item = ControllerId> {
        (0..CONTROLLERS.len() as u8).map(ControllerId)
    }

    /// The index into [`CONTROLLERS`].
    pub fn index(self) -> usize {
        self.0 as usize
    }

    /// The controller's parameters.
    pub fn controller(self) -> Controller {
        CONTROLLERS[self.index()].1
    }

    /// The controller's short name (`u1`, `rl+5`, ...).
    pub fn name(self) -> &'static str {
        CONTROLLERS[self.index()].0
    }

    /// Looks a controller up by its short name.
    pub fn from_name(name: &str) -> Result<Self, SharedError> {
        CONTROLLERS
            .iter()
            .position(|(n, _)| *n == name)
            .map(|i| ControllerId(i as u8))
            .ok_or(SharedError::UnknownControllerName)
    }
}

const fn u(rear: f32, front: f32, force: f32) -> Controller {
    Controller {
        rear_touchdown_deg: rear,
        front_touchdown_deg: front,
        force_angle_deg: force,
    }
}

/// The controllers, by name: u1 = [-59.5, -66.5, 86] deg, the six maneuvers
/// of paper Sec. IV-D, then `fl+10` (beyond the paper). Their order is the
/// table's and the wire's (3 bits: eight at most).
pub const CONTROLLERS: [(&str, Controller); 8] = [
    ("u1", u(-59.5, -66.5, 86.0)),
    ("rl+5", u(-54.5, -66.5, 86.0)),
    ("rl-5", u(-64.5, -66.5, 86.0)),
    ("fl+5", u(-59.5, -61.5, 86.0)),
    ("fl-5", u(-59.5, -71.5, 86.0)),
    ("f+2", u(-59.5, -66.5, 88.0)),
    ("f-2", u(-59.5, -66.5, 84.0)),
    ("fl+10", u(-59.5, -56.5, 86.0)),
];

/// Which controllers a mesh is built over and a planner may choose from: a
/// prefix of [`CONTROLLERS`], named by its length in a table's header.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ControllerSet {
    /// The paper's seven (Sec. IV-D).
    Paper,
    /// The paper's seven and `fl+10`.
    Extended,
}

impl ControllerSet {
    /// Both sets, the paper's first.
    pub const BOTH: [ControllerSet; 2] = [ControllerSet::Paper, ControllerSet::Extended];

    /// How many controllers the set holds (a table's `controller_count`).
    pub const fn len(self) -> usize {
        match self {
            ControllerSet::Paper => 7,
            ControllerSet::Extended => CONTROLLERS.len(),
        }
    }

    /// Never empty: u1 is in every set (clippy's `len` companion).
    pub const fn is_empty(self) -> bool {
        false
    }

    /// The set's ids in table order.
    pub fn ids(self) -> impl Iterator<Item = ControllerId> {
        (0..self.len() as u8).map(ControllerId)
    }

    /// True when `id` is in the set.
    pub fn contains(self, id: ControllerId) -> bool {
        id.index() < self.len()
    }

    /// The set with `count` controllers, if there is one.
    pub fn from_len(count: usize) -> Option<ControllerSet> {
        Self::BOTH.into_iter().find(|s| s.len() == count)
    }

    /// The set's name on command lines: `paper` or `extended`.
    pub fn name(self) -> &'static str {
        match self {
            ControllerSet::Paper => "paper",
            ControllerSet::Extended => "extended",
        }
    }

    /// Looks a set up by its name.
    pub fn from_name(name: &str) -> Option<ControllerSet> {
        Self::BOTH.into_iter().find(|s| s.name() == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_maneuver_changes_one_entry_of_u1_by_the_papers_step() {
        let u1 = ControllerId::PRIMARY.controller().as_degrees();
        assert_eq!(u1, [-59.5, -66.5, 86.0]);
        for id in ControllerSet::Paper.ids().skip(1) {
            let c = id.controller().as_degrees();
            let changed: [f32; 3] = core::array::from_fn(|k| c[k] - u1[k]);
            let nonzero: usize = changed.iter().filter(|d| **d != 0.0).count();
            assert_eq!(nonzero, 1, "{}", id.name());
            let step = changed.iter().map(|d| d.abs()).fold(0.0, f32::max);
            let expected = if changed[2] != 0.0 { 2.0 } else { 5.0 };
            assert_eq!(step, expected, "{}", id.name());
        }
    }

    #[test]
    fn the_extended_set_adds_the_front_leg_at_twice_the_papers_step() {
        let u1 = ControllerId::PRIMARY.controller().as_degrees();
        let extra: Vec<_> = ControllerSet::Extended
            .ids()
            .filter(|id| !ControllerSet::Paper.contains(*id))
            .collect();
        assert_eq!(extra.len(), 1);
        assert_eq!(extra[0].name(), "fl+10");
        assert_eq!(
            extra[0].controller().as_degrees(),
            [u1[0], u1[1] + 10.0, u1[2]]
        );
        // The wire's controller signal has 3 bits.
        assert!(CONTROLLERS.len() <= 8);
        for set in ControllerSet::BOTH {
            assert_eq!(ControllerSet::from_len(set.len()), Some(set));
            assert_eq!(ControllerSet::from_name(set.name()), Some(set));
            assert!(set.contains(ControllerId::PRIMARY));
        }
        assert_eq!(ControllerSet::from_len(6), None);
        assert_eq!(ControllerSet::from_name("all"), None);
    }

    #[test]
    fn names_round_trip_and_bad_ids_are_refused() {
        for id in ControllerId::all() {
            assert_eq!(ControllerId::from_name(id.name()), Ok(id));
        }
        assert_eq!(ControllerId::new(8), Err(SharedError::UnknownController(8)));
        assert!(ControllerId::from_name("u9").is_err());
    }
}
