//! Model parameters (SPEC section 2, paper Fig. 6 and Sec. IV-A) and control
//! gains (SPEC section 3, paper eqs. 24-26).
//!
//! Values are SI (m, kg, s, rad). They are kept in f64 here; the firmware
//! converts the few it needs to f32 once, at start-up.

use num_traits::Float;
use serde::{Deserialize, Serialize};

/// Gravitational acceleration, m/s^2 (SPEC section 1).
pub const GRAVITY: f64 = 9.81;

/// Physical parameters of the 8-DOF planar model.
///
/// Geometry follows SPEC section 2: the rear hip is at (x1, y1); the spine
/// joint at `S = H_r + r2 e(th2)`; the front hip at `H_f = S + r3 e(th3)`.
/// Body COMs: m2 at `H_r + d2 e(th2)`, m3 at `H_f - d3 e(th3)`; with the
/// negative `d2`, `d3` both lie outboard of their hips.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ModelParams {
    /// Rear toe mass m0, kg.
    pub m0: f64,
    /// Rear leg mass m1, kg (at `d1` from the rear hip along the leg).
    pub m1: f64,
    /// Rear body mass m2, kg.
    pub m2: f64,
    /// Front body mass m3, kg.
    pub m3: f64,
    /// Front leg mass m4, kg (at `d4` from the front hip along the leg).
    pub m4: f64,
    /// Front toe mass m5, kg.
    pub m5: f64,
    /// Rear body rotational inertia about its COM, kg m^2.
    pub j2: f64,
    /// Front body rotational inertia about its COM, kg m^2.
    pub j3: f64,
    /// Rear leg mass offset from the rear hip, m.
    pub d1: f64,
    /// Rear body COM offset from the rear hip along th2, m (negative: behind the hip).
    pub d2: f64,
    /// Front body COM offset, m: the COM is at `H_f - d3 e(th3)` (negative d3: ahead of the hip).
    pub d3: f64,
    /// Front leg mass offset from the front hip, m.
    pub d4: f64,
    /// Rear hip to spine joint, m.
    pub r2: f64,
    /// Spine joint to front hip, m.
    pub r3: f64,
    /// Rear leg spring rate k1, N/m.
    pub k1: f64,
    /// Front leg spring rate k4, N/m.
    pub k4: f64,
    /// Rear leg damping c1, N s/m.
    pub c1: f64,
    /// Front leg damping c4, N s/m.
    pub c4: f64,
    /// Leg rest length rL0, m.
    pub leg_rest_length: f64,
    /// Spine torsion spring k3, N m/rad.
    pub k3: f64,
    /// Spine torsion damping c3, N m s/rad.
    pub c3: f64,
    /// Ground stiffness k_gnd, N/m (Kelvin-Voigt, eqs. 16-17).
    pub k_ground: f64,
    /// Ground damping c_gnd, N s/m.
    pub c_ground: f64,
    /// Swing clearance window (the 4-bar linkage, paper Sec. IV-A): a swinging
    /// leg is at its full rest length only while its angle is within this many
    /// radians of its commanded touchdown angle; outside it the 4-bar holds the
    /// toe retracted.
    pub swing_clearance_window: f64,
    /// How much the 4-bar shortens the leg spring's rest length in swing
    /// outside the window, m. The paper gives no figure; 0.05 m (a sixth of
    /// the leg) is our choice.
    pub swing_retraction: f64,
    /// How long the 4-bar takes to move the rest length between rL0 and
    /// `rL0 - swing_retraction` (or back), s: a smooth ramp whose work is
    /// an actuator's. The paper gives no figure; 20 ms is our choice (see
    /// docs/decisions.md).
    pub retraction_time: f64,
    /// Gravity, m/s^2.
    pub gravity: f64,
}

impl ModelParams {
    /// The Canid parameters of paper Fig. 6.
    pub const CANID: ModelParams = ModelParams {
        m0: 0.043,
        m1: 0.57,
        m2: 4.4,
        m3: 4.5,
        m4: 0.57,
        m5: 0.043,
        j2: 0.0145,
        j3: 0.015,
        d1: 0.1,
        d2: -0.048,
        d3: -0.049,
        d4: 0.09,
        r2: 0.24,
        r3: 0.24,
        k1: 3300.0,
        k4: 3460.0,
        c1: 50.0,
        c4: 50.0,
        leg_rest_length: 0.3,
        k3: 11.0,
        c3: 0.6,
        k_ground: 7.5e4,
        c_ground: 110.0,
        swing_clearance_window: 2.0 * core::f64::consts::PI / 180.0,
        swing_retraction: 0.05,
        retraction_time: 0.02,
        gravity: GRAVITY,
    };

    /// Total mass, kg.
    pub fn total_mass(&self) -> f64 {
        self.m0 + self.m1 + self.m2 + self.m3 + self.m4 + self.m5
    }

    /// Front assembly inertia about the spine joint, eq. (22): `J3 + m3 (r3 - d3)^2`.
    pub fn front_inertia_about_spine(&self) -> f64 {
        self.j3 + self.m3 * (self.r3 - self.d3) * (self.r3 - self.d3)
    }

    /// Rear assembly inertia about the spine joint, eq. (23): `J2 + m2 (r2 - d2)^2`.
    pub fn rear_inertia_about_spine(&self) -> f64 {
        self.j2 + self.m2 * (self.r2 - self.d2) * (self.r2 - self.d2)
    }

    /// Effective spine inertia, eq. (21): `J_r J_f / (J_r + J_f)`.
    pub fn spine_effective_inertia(&self) -> f64 {
        let jr = self.rear_inertia_about_spine();
        let jf = self.front_inertia_about_spine();
        jr * jf / (jr + jf)
    }

    /// Radial leg force of eq. (15), positive when the spring pushes the toe away
    /// from the hip: `f = -k (r - rest_length) - c rdot`, `rest_length` being
    /// rL0 or the 4-bar's retracted length ([`Self::spring_rest_length`]).
    /// `front` selects leg 4.
    pub fn leg_force(&self, front: bool, r: f64, r_dot: f64, rest_length: f64) -> f64 {
        let (k, c) = if front {
            (self.k4, self.c4)
        } else {
            (self.k1, self.c1)
        };
        -k * (r - rest_length) - c * r_dot
    }

    /// The leg spring's rest length: rL0 when the 4-bar has the leg
    /// `extended`, `rL0 - swing_retraction` when it holds the toe retracted.
    pub fn spring_rest_length(&self, extended: bool) -> f64 {
        if extended {
            self.leg_rest_length
        } else {
            self.leg_rest_length - self.swing_retraction
        }
    }
}

/// The 4-bar's clearance test (paper Sec. IV-A): true when a swinging leg at
/// `angle` is within `window` of its commanded touchdown `target`, so that the
/// linkage has it extended to its full length. Generic over the float type so
/// that the simulator (f64) and the firmware (f32) decide alike.
pub fn within_clearance_window<T: Float>(angle: T, target: T, window: T) -> bool {
    (angle - target).abs() <= window
}

impl Default for ModelParams {
    fn default() -> Self {
        Self::CANID
    }
}

/// Gains of the low-level controllers (SPEC section 3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ControlGains {
    /// Spine reference-model natural frequency, rad/s (eq. 25).
    pub spine_natural_frequency: f64,
    /// Spine reference-model damping ratio.
    pub spine_damping_ratio: f64,
    /// Leg swing reference-model natural frequency, rad/s (eq. 26).
    pub leg_natural_frequency: f64,
    /// Leg swing reference-model damping ratio.
    pub leg_damping_ratio: f64,
}

impl ControlGains {
    /// The paper's gains: spine wn = 25 rad/s, legs wn = 30 pi rad/s, zeta = 1.
    pub const PAPER: ControlGains = ControlGains {
        spine_natural_frequency: 25.0,
        spine_damping_ratio: 1.0,
        leg_natural_frequency: 30.0 * core::f64::consts::PI,
        leg_damping_ratio: 1.0,
    };

    /// `(Kp, Kd) = (wn^2, 2 zeta wn)` of eq. (25) for the spine.
    pub fn spine_pd(&self) -> (f64, f64) {
        let w = self.spine_natural_frequency;
        (w * w, 2.0 * self.spine_damping_ratio * w)
    }

    /// `(Kp, Kd)` for the legs.
    pub fn leg_pd(&self) -> (f64, f64) {
        let w = self.leg_natural_frequency;
        (w * w, 2.0 * self.leg_damping_ratio * w)
    }
}

impl Default for ControlGains {
    fn default() -> Self {
        Self::PAPER
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn body_coms_lie_outboard_of_the_hips() {
        // SPEC section 2: 0.288 m and 0.289 m from the spine joint.
        let p = ModelParams::CANID;
        assert!((p.r2 - p.d2 - 0.288).abs() < 1e-12);
        assert!((p.r3 - p.d3 - 0.289).abs() < 1e-12);
    }

    #[test]
    fn leg_force_pushes_when_compressed() {
        let p = ModelParams::CANID;
        let rest = p.leg_rest_length;
        assert!(p.leg_force(false, 0.25, 0.0, rest) > 0.0);
        assert!(p.leg_force(true, 0.35, 0.0, rest) < 0.0);
        assert!((p.leg_force(false, 0.3, -1.0, rest) - 50.0).abs() < 1e-12);
        // Retracted, the same length pulls the toe in.
        assert!(p.leg_force(false, 0.27, 0.0, p.spring_rest_length(false)) < 0.0);
    }

    #[test]
    fn spine_effective_inertia_matches_eq_21() {
        let p = ModelParams::CANID;
        let jr = 0.0145 + 4.4 * 0.288 * 0.288;
        let jf = 0.015 + 4.5 * 0.289 * 0.289;
        assert!((p.spine_effective_inertia() - jr * jf / (jr + jf)).abs() < 1e-12);
    }
}
