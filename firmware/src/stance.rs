//! Rear-stance force-direction control, paper eq. (27).
//!
//! With massless legs, the ground force on a toe is the leg's radial force
//! `-f e(th)` plus the tangential force `-(tau/r) e_perp(th)` that balances
//! the hip torque. The rear hip torque is chosen so that the total ground force
//! of both legs points along th_f.

/// Eq. (27),
/// `tau_rl = r1 [f1 (cos th1 tan th_f - sin th1) + f4 (cos th4 tan th_f - sin th4)]
/// / (sin th1 tan th_f + cos th1)`,
/// evaluated in the equivalent form
/// `r1 [f1 sin(th_f - th1) + f4 sin(th_f - th4)] / cos(th1 - th_f)` (numerator
/// and denominator multiplied by cos th_f), which has no pole at th_f = 90 deg.
///
/// `f1`, `f4` are the radial leg forces of eq. (15), positive in compression.
/// Returns 0 where the denominator vanishes (the leg perpendicular to the
/// wanted force direction: no hip torque can turn the force there).
pub fn force_direction_torque(
    rear_leg_length: f32,
    rear_leg_angle: f32,
    rear_leg_force: f32,
    front_leg_angle: f32,
    front_leg_force: f32,
    force_angle: f32,
) -> f32 {
    let numerator = rear_leg_force * libm::sinf(force_angle - rear_leg_angle)
        + front_leg_force * libm::sinf(force_angle - front_leg_angle);
    let denominator = libm::cosf(rear_leg_angle - force_angle);
    if libm::fabsf(denominator) < 1e-3 {
        return 0.0;
    }
    rear_leg_length * numerator / denominator
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The ground force of a massless leg, as in the derivation above.
    fn ground_force(r: f32, th: f32, f: f32, tau: f32) -> (f32, f32) {
        let (s, c) = (th.sin(), th.cos());
        (-f * c + tau / r * s, -f * s - tau / r * c)
    }

    #[test]
    fn total_ground_force_points_along_th_f() {
        for th_f_deg in [80.0_f32, 86.0, 90.0, 95.0] {
            let th_f = th_f_deg.to_radians();
            let (r1, th1, f1) = (0.27, (-100.0_f32).to_radians(), 120.0);
            let (th4, f4) = ((-75.0_f32).to_radians(), 40.0);
            let tau = force_direction_torque(r1, th1, f1, th4, f4, th_f);
            let g1 = ground_force(r1, th1, f1, tau);
            let g4 = ground_force(1.0, th4, f4, 0.0);
            let angle = (g1.1 + g4.1).atan2(g1.0 + g4.0);
            assert!(
                (angle - th_f).abs() < 1e-4,
                "{th_f_deg}: {}",
                angle.to_degrees()
            );
        }
    }

    #[test]
    fn matches_the_papers_tangent_form() {
        let (r1, th1, f1, th4, f4, th_f) = (0.28_f32, -1.7_f32, 150.0, -1.2_f32, 30.0, 1.5_f32);
        let t = th_f.tan();
        let paper = r1 * (f1 * (th1.cos() * t - th1.sin()) + f4 * (th4.cos() * t - th4.sin()))
            / (th1.sin() * t + th1.cos());
        let ours = force_direction_torque(r1, th1, f1, th4, f4, th_f);
        assert!((paper - ours).abs() < 1e-3 * paper.abs().max(1.0));
    }
}
