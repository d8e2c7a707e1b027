//! The Poincare section: the flight apex state without the horizontal
//! position x1 (SPEC section 4), 15 numbers.
//!
//! The one definition of the section's components, their order and their
//! names, generic over the float type: the simulator and the offline tools
//! hold [`ApexState<f64>`], the firmware builds [`ApexState<f32>`] from a
//! sensor sample, and the mesh table stores its nodes in this order
//! ([`mesh_table::STATE_DIM`](crate::mesh_table::STATE_DIM) is [`APEX_DIM`]).

use crate::kinematics::{Coordinate, DOF};
use num_traits::Float;
use serde::{Deserialize, Serialize};

/// Number of apex-state components: the state `x = [q, qdot]` without x1.
pub const APEX_DIM: usize = 2 * DOF - 1;

/// Index of x1 in the full state, the one component the section drops.
const X1: usize = Coordinate::X1.index();

/// The component names in vector order ([`ApexState::to_vector`]).
pub const APEX_NAMES: [&str; APEX_DIM] = [
    "th1", "th2", "th3", "th4", "r1", "r4", "y1", "th1_dot", "th2_dot", "th3_dot", "th4_dot",
    "r1_dot", "r4_dot", "x1_dot", "y1_dot",
];

/// An apex state with named components (SI units, absolute angles), in
/// the model's notation (SPEC section 2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ApexState<T> {
    /// Rear leg angle th1, rad.
    pub th1: T,
    /// Rear body angle th2, rad.
    pub th2: T,
    /// Front body angle th3, rad.
    pub th3: T,
    /// Front leg angle th4, rad.
    pub th4: T,
    /// Rear leg length r1, m.
    pub r1: T,
    /// Front leg length r4, m.
    pub r4: T,
    /// Rear hip height y1, m.
    pub y1: T,
    /// Rear leg angular rate, rad/s.
    pub th1_dot: T,
    /// Rear body angular rate, rad/s.
    pub th2_dot: T,
    /// Front body angular rate, rad/s.
    pub th3_dot: T,
    /// Front leg angular rate, rad/s.
    pub th4_dot: T,
    /// Rear leg length rate, m/s.
    pub r1_dot: T,
    /// Front leg length rate, m/s.
    pub r4_dot: T,
    /// Rear hip forward velocity, m/s.
    pub x1_dot: T,
    /// Rear hip vertical velocity, m/s.
    pub y1_dot: T,
}

impl<T: Copy> ApexState<T> {
    /// Component names in vector order ([`APEX_NAMES`]).
    pub const NAMES: [&'static str; APEX_DIM] = APEX_NAMES;

    /// As a vector, in the order of [`APEX_NAMES`].
    pub fn to_vector(&self) -> [T; APEX_DIM] {
        [
            self.th1,
            self.th2,
            self.th3,
            self.th4,
            self.r1,
            self.r4,
            self.y1,
            self.th1_dot,
            self.th2_dot,
            self.th3_dot,
            self.th4_dot,
            self.r1_dot,
            self.r4_dot,
            self.x1_dot,
            self.y1_dot,
        ]
    }

    /// From a vector in the order of [`APEX_NAMES`].
    pub fn from_vector(v: &[T; APEX_DIM]) -> ApexState<T> {
        ApexState {
            th1: v[0],
            th2: v[1],
            th3: v[2],
            th4: v[3],
            r1: v[4],
            r4: v[5],
            y1: v[6],
            th1_dot: v[7],
            th2_dot: v[8],
            th3_dot: v[9],
            th4_dot: v[10],
            r1_dot: v[11],
            r4_dot: v[12],
            x1_dot: v[13],
            y1_dot: v[14],
        }
    }

    /// The full state `[q, qdot]` with the rear hip at horizontal position
    /// `x1`.
    pub fn to_state(&self, x1: T) -> [T; 2 * DOF] {
        let v = self.to_vector();
        core::array::from_fn(|i| match i {
            i if i < X1 => v[i],
            X1 => x1,
            i => v[i - 1],
        })
    }

    /// The section coordinates of a full state `[q, qdot]` (drops x1).
    pub fn from_state(x: &[T; 2 * DOF]) -> ApexState<T> {
        let v = core::array::from_fn(|i| if i < X1 { x[i] } else { x[i + 1] });
        ApexState::from_vector(&v)
    }

    /// The section coordinates of a configuration `q` and its rates
    /// `qdot` (drops x1, so `q`'s x1 may be anything).
    pub fn from_coordinates(q: &[T; DOF], qd: &[T; DOF]) -> ApexState<T> {
        let x = core::array::from_fn(|i| if i < DOF { q[i] } else { qd[i - DOF] });
        ApexState::from_state(&x)
    }
}

impl<T: Float> ApexState<T> {
    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.to_vector().iter().all(|v| v.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn state_round_trip_drops_only_x1() {
        let x: [f64; 2 * DOF] = core::array::from_fn(|i| i as f64 + 0.5);
        let a = ApexState::from_state(&x);
        assert_eq!(a.y1, 7.5);
        assert_eq!(a.th1_dot, 8.5);
        assert_eq!(a.to_state(6.5), x);
    }

    #[test]
    fn coordinates_and_rates_give_the_same_section_as_the_state() {
        let q: [f32; DOF] = core::array::from_fn(|i| i as f32 - 3.25);
        let qd: [f32; DOF] = core::array::from_fn(|i| 10.0 * i as f32 + 0.125);
        let x: [f32; 2 * DOF] = core::array::from_fn(|i| if i < DOF { q[i] } else { qd[i - DOF] });
        let a = ApexState::from_coordinates(&q, &qd);
        assert_eq!(a, ApexState::from_state(&x));
        assert_eq!(a.y1, q[Coordinate::Y1.index()]);
        assert_eq!(a.x1_dot, qd[Coordinate::X1.index()]);
        assert_eq!(ApexState::from_vector(&a.to_vector()), a);
    }

    #[test]
    fn names_follow_the_vector_order() {
        assert_eq!(APEX_NAMES.len(), APEX_DIM);
        assert_eq!(APEX_NAMES[X1], "y1");
        assert_eq!(ApexState::<f32>::NAMES, APEX_NAMES);
    }
}
