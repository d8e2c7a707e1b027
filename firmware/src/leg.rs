//! Swing-leg control, paper eq. (26).
//!
//! Each leg in flight is a rigid pendulum about its hip without gravity, with
//! inertia `m_leg d^2 + m_toe r^2`; the torque imposes the reference model of
//! eq. (25) towards the active controller's touchdown angle.

/// Constants of one leg's swing controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingControl {
    /// Leg mass (m1 or m4), kg.
    pub leg_mass: f32,
    /// Leg mass offset from the hip (d1 or d4), m.
    pub leg_mass_offset: f32,
    /// Toe mass (m0 or m5), kg.
    pub toe_mass: f32,
    /// Kp = wn^2.
    pub kp: f32,
    /// Kd = 2 zeta wn.
    pub kd: f32,
}

impl SwingControl {
    /// Eq. (26): `tau = (m_leg d^2 + m_toe r^2) (-Kp (th - th_des) - Kd th')`,
    /// `th` the absolute leg angle, `r` the measured leg length.
    pub fn torque(&self, angle: f32, rate: f32, target: f32, leg_length: f32) -> f32 {
        let inertia = self.leg_mass * self.leg_mass_offset * self.leg_mass_offset
            + self.toe_mass * leg_length * leg_length;
        inertia * (-self.kp * (angle - target) - self.kd * rate)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drives_the_leg_towards_its_target() {
        let c = SwingControl {
            leg_mass: 0.57,
            leg_mass_offset: 0.1,
            toe_mass: 0.043,
            kp: 8883.0,
            kd: 188.5,
        };
        // Behind the target (more negative): positive (counter-clockwise) torque.
        assert!(c.torque(-2.0, 0.0, -1.0, 0.3) > 0.0);
        assert!(c.torque(-1.0, 0.0, -2.0, 0.3) < 0.0);
        assert_eq!(c.torque(-1.0, 0.0, -1.0, 0.3), 0.0);
        // Rate damping opposes motion.
        assert!(c.torque(-1.0, 5.0, -1.0, 0.3) < 0.0);
    }
}
