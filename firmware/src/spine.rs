//! Spine control, paper eqs. (20)-(25).
//!
//! A two-link free-body model of the spine, `J_eff th_sp'' = -k3 th_sp - c3
//! th_sp' + tau_sp` (eq. 20), is cancelled and replaced by the second-order
//! reference model of eq. (25). The torque runs in every phase.
//!
//! Eq. (21) takes the two bodies as pivoting about a fixed spine joint. A
//! joint that is free to move (in flight, and within a tick through the leg
//! and ground springs) lets each body turn about nearly its own centre of
//! mass: the spine torque then sees [`free_spine_inertia`], about a
//! twentieth of eq. (21)'s `J_eff`. Against it eq. (24)'s derivative term
//! closes a loop crossing over near `J_eff Kd / J_free`, which a loop delay
//! of about a millisecond destabilizes (docs/robustness.md, "Latency: the
//! spine's true inertia"). [`SpineControl::for_delay`] lowers the inertia
//! eq. (24) is evaluated with for a loop that has a known delay.
use canid_shared::ModelParams;

/// Phase, rad, that eq. (24)'s loop may lose to the delay at its crossover
/// `J Kd / J_free`, with `J` the inertia [`SpineControl::for_delay`] picks.
const SPINE_DELAY_PHASE: f64 = 1.2;

/// The inertia the spine torque sees when the joint is free to move: the
/// two bodies, each with its legs lumped at its hip, free in the plane and
/// straight, `1 / (e^T M^-1 e)` with `M` their mass matrix in (joint
/// height, rear angle, front angle) and `e` the spine angle, kg m^2.
pub fn free_spine_inertia(p: &ModelParams) -> f64 {
    // One body with its leg at the hip: mass, its centre's distance from
    // the spine joint, inertia about that centre.
    let body = |m: f64, j: f64, com: f64, leg: f64, hip: f64| {
        let mass = m + leg;
        let c = (m * com + leg * hip) / mass;
        (
            mass,
            c,
            j + m * (com - c) * (com - c) + leg * (hip - c) * (hip - c),
        )
    };
    let (ma, ca, ia) = body(p.m2, p.j2, p.r2 - p.d2, p.m0 + p.m1, p.r2);
    let (mb, cb, ib) = body(p.m3, p.j3, p.r3 - p.d3, p.m4 + p.m5, p.r3);
    // M = [[ma + mb, -ma ca, mb cb], [-ma ca, ma ca^2 + ia, 0],
    //      [mb cb, 0, mb cb^2 + ib]]; e^T M^-1 e by cofactors.
    let (m00, m01, m02) = (ma + mb, -ma * ca, mb * cb);
    let (m11, m22) = (ma * ca * ca + ia, mb * cb * cb + ib);
    let det = m00 * m11 * m22 - m01 * m01 * m22 - m02 * m02 * m11;
    let inv11 = (m00 * m22 - m02 * m02) / det;
    let inv22 = (m00 * m11 - m01 * m01) / det;
    let inv12 = m01 * m02 / det;
    1.0 / (inv11 + inv22 - 2.0 * inv12)
}

/// Spine controller constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpineControl {
    /// Spine spring k3, N m/rad (the model's, cancelled by the law).
    pub k3: f32,
    /// Spine damping c3, N m s/rad.
    pub c3: f32,
    /// J_eff of eq. (21), kg m^2.
    pub effective_inertia: f32,
    /// Kp = wn^2.
    pub kp: f32,
    /// Kd = 2 zeta wn.
    pub kd: f32,
}

impl SpineControl {
    /// The inertia to evaluate eq. (24) with for a loop delay of `delay`
    /// seconds (sensor sample to torque, the hold of the tick included):
    /// the loop `(J / J_free) (Kp + Kd s) e^(-s delay) / s^2` crosses over
    /// near `J Kd / J_free`, so `J = SPINE_DELAY_PHASE J_free / (Kd delay)`,
    /// within `[J_free, J_eff]` (eq. 21's `J_eff` for a short delay, the
    /// paper's reference model on the true inertia for a long one).
    pub fn for_delay(p: &ModelParams, kd: f64, delay: f64) -> f64 {
        let free = free_spine_inertia(p);
        let eq21 = p.spine_effective_inertia();
        (SPINE_DELAY_PHASE * free / (kd * delay)).clamp(free, eq21.max(free))
    }

    /// Eq. (24): `tau_sp = k3 th_sp + c3 th_sp' + J_eff (-Kp th_sp - Kd th_sp')`,
    /// with `th_sp = th3 - th2`.
    pub fn torque(&self, spine_angle: f32, spine_rate: f32) -> f32 {
        self.k3 * spine_angle
            + self.c3 * spine_rate
            + self.effective_inertia * (-self.kp * spine_angle - self.kd * spine_rate)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cancels_the_passive_spine_and_imposes_the_reference_model() {
        let s = SpineControl {
            k3: 11.0,
            c3: 0.6,
            effective_inertia: 0.2,
            kp: 625.0,
            kd: 50.0,
        };
        let (th, w) = (0.1_f32, -0.3_f32);
        // Closed loop of eq. (20): J th'' = -k3 th - c3 w + tau = J (-Kp th - Kd w).
        let acc = (-s.k3 * th - s.c3 * w + s.torque(th, w)) / s.effective_inertia;
        assert!((acc - (-s.kp * th - s.kd * w)).abs() < 1e-3);
    }

    #[test]
    fn the_free_joint_inertia_is_far_below_eq_21() {
        let p = ModelParams::CANID;
        let free = free_spine_inertia(&p);
        // The plant's own mass matrix agrees (host-sim/tests/latency.rs).
        assert!((free - 0.0080).abs() < 1e-4, "{free}");
        assert!(SpineControl::for_delay(&p, 50.0, 1e-4) == p.spine_effective_inertia());
        assert!(SpineControl::for_delay(&p, 50.0, 1.0) == free);
        let j = SpineControl::for_delay(&p, 50.0, 5.5e-3);
        assert!((j - 1.2 * free / (50.0 * 5.5e-3)).abs() < 1e-12);
    }
}
