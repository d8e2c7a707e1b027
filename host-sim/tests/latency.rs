//! Latency: the spine's true inertia, and u1 under a loop delay the
//! firmware is told (`FirmwareConfig::loop_latency`).

// Test helpers outside #[test] functions may panic: that is a test failure.
#![allow(clippy::expect_used)]

use canid_firmware::spine::free_spine_inertia;
use canid_firmware::FirmwareConfig;
use canid_host_sim::closed_loop::ClosedLoop;
use canid_host_sim::effects::LoopEffects;
use canid_plant::model::split;
use canid_plant::{Model, SimConfig, Terrain};
use canid_shared::{ControllerId, Coordinate, ModelParams, DOF};

#[test]
fn the_spine_torque_sees_the_free_joint_inertia_not_eq_21s() {
    // 1 / (e^T M^-1 e), e the spine angle th3 - th2, from the plant's own
    // mass matrix at u1's apex: the inertia a spine torque accelerates
    // the spine angle against, with every other coordinate free.
    let start = canid_host_sim::cycles::committed_u1().expect("committed limit cycle");
    let model = Model::new(ModelParams::CANID);
    let (q, _) = split(&start.to_state(0.0));
    let m = model.mass_matrix(&q);
    let inverse = m.try_inverse().expect("a mass matrix is invertible");
    let mut e = nalgebra::SVector::<f64, DOF>::zeros();
    e[Coordinate::Th3.index()] = 1.0;
    e[Coordinate::Th2.index()] = -1.0;
    let seen = 1.0 / (e.transpose() * inverse * e)[0];
    let free = free_spine_inertia(&ModelParams::CANID);
    assert!(
        (seen - free).abs() < 0.1 * free,
        "plant {seen}, closed form {free}"
    );
    // Eq. (21)'s fixed-joint inertia is more than 20 times that.
    assert!(ModelParams::CANID.spine_effective_inertia() > 20.0 * seen);
}

/// How many of `steps` u1 steps bound with `latency_ms` of sensor latency,
/// the firmware told `told_ms`.
fn steps_bounded(latency_ms: f64, told_ms: f64, steps: usize) -> usize {
    let start = canid_host_sim::cycles::committed_u1().expect("committed limit cycle");
    let firmware = FirmwareConfig {
        loop_latency: told_ms * 1e-3,
        ..FirmwareConfig::default()
    };
    let mut cl = ClosedLoop::new(
        Model::new(ModelParams::CANID),
        Terrain::flat(),
        SimConfig::default(),
        &firmware,
        &start,
        ControllerId::PRIMARY,
    )
    .with_effects(LoopEffects {
        sensor_latency_us: (latency_ms * 1e3).round() as u64,
        ..LoopEffects::default()
    });
    (0..steps).take_while(|_| cl.run_step().is_ok()).count()
}

#[test]
fn u1_bounds_50_steps_at_5_ms_when_the_firmware_is_told() {
    // The paper's gains fall within a few steps at 5 ms; told the delay,
    // the firmware bounds the 50 steps.
    assert!(steps_bounded(5.0, 0.0, 50) < 10);
    assert_eq!(steps_bounded(5.0, 5.0, 50), 50);
    // Told more than there is is safe: 5 ms told, none there.
    assert_eq!(steps_bounded(0.0, 5.0, 50), 50);
}
