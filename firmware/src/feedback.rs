//! Step-to-step feedback at the apex (beyond the paper): the controller of
//! each step corrected from the measured apex state,
//! `u = u_k + clamp(K (x - x*))`.
//!
//! The paper's primary controller u1 is stable on its own (its largest
//! |lambda| per step: docs/limit-cycles.md), and its maneuvers are not: a
//! sequence of maneuvers leaves the robot in states that u1 pulls back only
//! slowly, so the mesh of reachable states spreads over many dimensions and
//! its nominal transitions predict poorly. The feedback gain K comes from
//! the finite-difference Jacobians of the apex map with respect to the
//! state and to u at the u1 fixed point x* (a discrete LQR, designed
//! offline by `canid_mesh_tables::apex_feedback` from an effort weight);
//! the maneuvers become offsets of u1 run under the same feedback.
//!
//! The mesh table does not hold the gain: `canid-mesh-tables basin
//! --feedback`, `mesh --feedback-effort` and `sweep --feedback-effort` each
//! design it again from the u1 fixed point of their `--limit-cycles` file
//! and the weight given, so a table meshed under the feedback is swept
//! with the same `--feedback-effort`. [`FirmwareConfig::feedback`] is
//! `None` by default, and the board's firmware runs without it
//! (docs/basin.md, "The apex feedback").
//!
//! [`FirmwareConfig::feedback`]: crate::FirmwareConfig::feedback

use canid_shared::apex::APEX_DIM;
use nalgebra::{SMatrix, SVector};

/// The apex feedback law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ApexFeedback {
    /// The fixed point x* the gain was designed at (apex coordinates, SI).
    pub reference: [f32; APEX_DIM],
    /// K: rows for the rear touchdown angle, the front touchdown angle and
    /// the force angle (deg), columns per apex component (deg per SI unit).
    pub gain: [[f32; APEX_DIM]; 3],
    /// Each correction is clamped to `+-limit`, deg.
    pub limit: [f32; 3],
}

impl ApexFeedback {
    /// The correction of u for the measured apex state `state`, deg; zero
    /// for a state with a non-finite component.
    pub fn correction(&self, state: &[f32; APEX_DIM]) -> [f32; 3] {
        if !state.iter().all(|v| v.is_finite()) {
            return [0.0; 3];
        }
        let k = SMatrix::<f32, 3, APEX_DIM>::from_fn(|r, c| self.gain[r][c]);
        let dx = SVector::<f32, APEX_DIM>::from_fn(|i, _| state[i] - self.reference[i]);
        let du = k * dx;
        core::array::from_fn(|i| {
            let limit = self.limit[i];
            if du[i].is_finite() {
                du[i].clamp(-limit, limit)
            } else {
                0.0
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law() -> ApexFeedback {
        let mut gain = [[0.0; APEX_DIM]; 3];
        gain[0][13] = 10.0; // rear touchdown angle with the forward speed
        gain[2][6] = -20.0; // force angle with the hip height
        ApexFeedback {
            reference: [1.0; APEX_DIM],
            gain,
            limit: [5.0, 5.0, 2.0],
        }
    }

    #[test]
    fn corrects_in_proportion_and_clamps() {
        let f = law();
        assert_eq!(f.correction(&[1.0; APEX_DIM]), [0.0; 3]);
        let mut x = [1.0; APEX_DIM];
        x[13] = 1.2;
        x[6] = 1.05;
        let du = f.correction(&x);
        assert!((du[0] - 2.0).abs() < 1e-5, "{du:?}");
        assert_eq!(du[1], 0.0);
        assert!((du[2] + 1.0).abs() < 1e-5, "{du:?}");
        x[13] = 3.0;
        assert_eq!(f.correction(&x)[0], 5.0);
    }

    #[test]
    fn a_non_finite_state_gets_no_correction() {
        let mut x = [1.0; APEX_DIM];
        x[3] = f32::NAN;
        assert_eq!(law().correction(&x), [0.0; 3]);
    }
}
