//! Spine control, paper eqs. (20)-(25).
//!
//! A two-link free-body model of the spine, `J_eff th_sp'' = -k3 th_sp - c3
//! th_sp' + tau_sp` (eq. 20), is cancelled and replaced by the second-order
//! reference model of eq. (25). The torque runs in every phase.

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
}
