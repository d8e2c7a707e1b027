//! The Poincare section: the flight apex state without the horizontal
//! position (SPEC section 4), 15 numbers.

use crate::model::State;
use canid_shared::DOF;
use serde::{Deserialize, Serialize};

/// Number of apex-state components: x without x1.
pub const APEX_DIM: usize = 2 * DOF - 1;

/// Index of x1 in the full state, the one component the section drops.
const X1: usize = canid_shared::Coordinate::X1.index();

/// An apex state with named components (SI units, absolute angles).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct ApexState {
    pub th1: f64,
    pub th2: f64,
    pub th3: f64,
    pub th4: f64,
    pub r1: f64,
    pub r4: f64,
    pub y1: f64,
    pub th1_dot: f64,
    pub th2_dot: f64,
    pub th3_dot: f64,
    pub th4_dot: f64,
    pub r1_dot: f64,
    pub r4_dot: f64,
    pub x1_dot: f64,
    pub y1_dot: f64,
}

impl ApexState {
    /// Component names in vector order.
    pub const NAMES: [&'static str; APEX_DIM] = [
        "th1", "th2", "th3", "th4", "r1", "r4", "y1", "th1_dot", "th2_dot", "th3_dot", "th4_dot",
        "r1_dot", "r4_dot", "x1_dot", "y1_dot",
    ];

    /// As a vector.
    pub fn to_vector(&self) -> [f64; APEX_DIM] {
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

    /// From a vector.
    pub fn from_vector(v: &[f64; APEX_DIM]) -> ApexState {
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

    /// The full state with the rear hip at horizontal position `x1`.
    pub fn to_state(&self, x1: f64) -> State {
        let v = self.to_vector();
        let mut x = [0.0; 2 * DOF];
        x[..X1].copy_from_slice(&v[..X1]);
        x[X1] = x1;
        x[X1 + 1..].copy_from_slice(&v[X1..]);
        x
    }

    /// The section coordinates of a full state (drops x1).
    pub fn from_state(x: &State) -> ApexState {
        let mut v = [0.0; APEX_DIM];
        v[..X1].copy_from_slice(&x[..X1]);
        v[X1..].copy_from_slice(&x[X1 + 1..]);
        ApexState::from_vector(&v)
    }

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
        let x: State = core::array::from_fn(|i| i as f64 + 0.5);
        let a = ApexState::from_state(&x);
        assert_eq!(a.y1, 7.5);
        assert_eq!(a.th1_dot, 8.5);
        let back = a.to_state(6.5);
        assert_eq!(back, x);
    }
}
