//! The 4-DOF controller (paper Sec. III-A): touchdown angles set in flight,
//! and a PD law on the body angle acting through the rear hip in stance,
//! tracking the reference trajectory of Fig. 3.
//!
//! Only Fig. 3's caption survives, so its shape is ours (the reasons are in
//! `docs/four-dof-model.md`). With `t` the time since the rear touchdown
//! and `th0` the body angle then:
//!
//! ```text
//! th_ref(t) = th0 + k1 t                                   0 <= t < t_switch
//! th_ref(t) = dth + (th0 + k1 t_switch - dth) e^(-k2 (t - t_switch))   t >= t_switch
//! ```
//!
//! a ramp at the rate k1 from where the body is at touchdown, then an
//! exponential approach at the rate k2 to the absolute angle `dth`
//! (Delta_theta, measured from the horizontal). It is continuous, so the
//! servo never kicks, and it ends at an absolute angle, so a pitch error at
//! touchdown is not carried into the next step.

use super::model::{Coordinates, TH2};
use serde::Serialize;

/// Number of controller parameters (`u1..u6`).
pub const CONTROL_DIM: usize = 6;

/// A controller `u = [u1 .. u6]` (paper Sec. III-A).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Controller {
    /// u1: the rear leg's touchdown angle, absolute (hip to toe, from +x), rad.
    pub rear_touchdown: f64,
    /// u2: the front leg's touchdown angle, absolute, rad.
    pub front_touchdown: f64,
    /// u3 = k1: the reference's initial rate, rad/s.
    pub k1: f64,
    /// u4 = k2: the rate of the reference's final approach, 1/s.
    pub k2: f64,
    /// u5 = t_switch: when the reference switches, s after rear touchdown.
    pub t_switch: f64,
    /// u6 = Delta_theta: the absolute body angle the reference ends at, rad.
    pub delta_theta: f64,
}

/// The admissible box's lower corner: legs pointing below the horizontal
/// at touchdown (at most 80 deg from straight down), `k2 >= 0` (the
/// reference approaches Delta_theta rather than flee it) and `t_switch >= 0`
/// (else the reference would jump at touchdown).
pub const LOWER_BOUNDS: [f64; CONTROL_DIM] = [
    -170.0 * DEG,
    -170.0 * DEG,
    f64::NEG_INFINITY,
    0.0,
    0.0,
    f64::NEG_INFINITY,
];

/// The admissible box's upper corner.
pub const UPPER_BOUNDS: [f64; CONTROL_DIM] = [
    -10.0 * DEG,
    -10.0 * DEG,
    f64::INFINITY,
    f64::INFINITY,
    f64::INFINITY,
    f64::INFINITY,
];

/// One degree, rad.
pub const DEG: f64 = core::f64::consts::PI / 180.0;

/// The nearest admissible point (the projection onto the box).
pub fn project(u: &[f64; CONTROL_DIM]) -> [f64; CONTROL_DIM] {
    core::array::from_fn(|k| u[k].clamp(LOWER_BOUNDS[k], UPPER_BOUNDS[k]))
}

/// The parameter names, in the order of [`Controller::to_vector`].
pub const CONTROL_NAMES: [&str; CONTROL_DIM] = [
    "rear_touchdown_rad",
    "front_touchdown_rad",
    "k1_rad_per_s",
    "k2_per_s",
    "t_switch_s",
    "delta_theta_rad",
];

impl Controller {
    /// `[u1, .., u6]`.
    pub fn to_vector(&self) -> [f64; CONTROL_DIM] {
        [
            self.rear_touchdown,
            self.front_touchdown,
            self.k1,
            self.k2,
            self.t_switch,
            self.delta_theta,
        ]
    }

    /// The controller of `[u1, .., u6]`.
    pub fn from_vector(u: &[f64; CONTROL_DIM]) -> Controller {
        Controller {
            rear_touchdown: u[0],
            front_touchdown: u[1],
            k1: u[2],
            k2: u[3],
            t_switch: u[4],
            delta_theta: u[5],
        }
    }

    /// True inside the admissible box [`LOWER_BOUNDS`], [`UPPER_BOUNDS`].
    pub fn is_admissible(&self) -> bool {
        let u = self.to_vector();
        (0..CONTROL_DIM).all(|k| u[k] >= LOWER_BOUNDS[k] && u[k] <= UPPER_BOUNDS[k])
    }

    /// The touchdown angle of leg `index` (0 rear, 1 front), rad.
    pub fn touchdown_angle(&self, index: usize) -> f64 {
        if index == 0 {
            self.rear_touchdown
        } else {
            self.front_touchdown
        }
    }

    /// Fig. 3's reference `t` seconds after the rear touchdown, at which the
    /// body angle was `touchdown_angle`.
    pub fn reference(&self, t: f64, touchdown_angle: f64) -> f64 {
        let ramp = touchdown_angle + self.k1 * t.min(self.t_switch);
        if t < self.t_switch {
            ramp
        } else {
            self.delta_theta + (ramp - self.delta_theta) * (-self.k2 * (t - self.t_switch)).exp()
        }
    }
}

/// The body-angle PD law's gains.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PitchServo {
    /// Kp, N m/rad.
    pub kp: f64,
    /// Kd, N m s/rad.
    pub kd: f64,
}

impl PitchServo {
    /// The paper's gains: Kp = 4000, Kd = 120.
    pub const PAPER: PitchServo = PitchServo {
        kp: 4000.0,
        kd: 120.0,
    };

    /// The torque of the rear hip motor on the rear leg (CCW positive), N m.
    ///
    /// The body segment feels the reaction, `Kp (th_ref - th_b) - Kd
    /// th_b'`: a restoring, damping law. The paper prints `tau1 = -Kp
    /// (th_ref - th_b) - Kd th_b'`, whose two terms cannot both stabilise
    /// under any sign convention for tau1; we keep the sign of its P term
    /// (tau1 on the leg) and make the D term damp (see the doc).
    pub fn rear_hip_torque(&self, reference: f64, z: &Coordinates, zd: &Coordinates) -> f64 {
        let on_body = self.kp * (reference - body_angle(z)) - self.kd * body_rate(zd);
        -on_body
    }
}

/// The body angle th_b the servo controls: the rear body segment's, th2,
/// the segment the rear hip motor acts on (see the doc for why not the
/// hip-to-hip line).
pub fn body_angle(z: &Coordinates) -> f64 {
    z[TH2]
}

/// The rate of [`body_angle`], rad/s.
pub fn body_rate(zd: &Coordinates) -> f64 {
    zd[TH2]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reference_is_continuous_and_ends_at_delta_theta() {
        let u = Controller {
            rear_touchdown: -1.2,
            front_touchdown: -1.1,
            k1: 2.0,
            k2: 30.0,
            t_switch: 0.05,
            delta_theta: -0.1,
        };
        let th0 = 0.2;
        assert_eq!(u.reference(0.0, th0), th0);
        let before = u.reference(0.05 - 1e-12, th0);
        let after = u.reference(0.05, th0);
        assert!((before - after).abs() < 1e-10, "{before} vs {after}");
        assert!((after - 0.3).abs() < 1e-12);
        assert!((u.reference(5.0, th0) - u.delta_theta).abs() < 1e-12);
        assert_eq!(Controller::from_vector(&u.to_vector()), u);
    }

    #[test]
    fn the_servo_restores_and_damps_through_the_reaction_on_the_body() {
        let z = [0.0, 0.3, 0.1, 0.1];
        // Body above the reference: the body must feel a CW (negative)
        // torque, so the leg a positive one.
        let tau = PitchServo::PAPER.rear_hip_torque(0.0, &z, &[0.0; 4]);
        assert!((tau - 400.0).abs() < 1e-9, "{tau}");
        // Pitching up at the reference: the damping acts against the rate.
        let tau = PitchServo::PAPER.rear_hip_torque(0.1, &z, &[0.0, 0.0, 2.0, 0.0]);
        assert!((tau - 240.0).abs() < 1e-9, "{tau}");
    }
}
