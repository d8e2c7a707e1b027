//! A robot unlike the firmware's model ([`LoopEffects`]): the effects path
//! with nothing in it is the plain loop bit for bit, latency delays the
//! firmware's first command by exactly that latency, and sensor noise is
//! seeded.

// Test helpers outside #[test] functions may panic: that is a test failure.
#![allow(clippy::expect_used)]

use canid_firmware::FirmwareConfig;
use canid_host_sim::closed_loop::{ClosedLoop, TickSample};
use canid_host_sim::effects::{JointMotor, LoopEffects, SignalNoise};
use canid_plant::{Model, SimConfig, Terrain};
use canid_shared::{CommandFrame, ControllerId, ModelParams};

/// The trajectory of `steps` steps of u1 with `effects`.
fn run(effects: LoopEffects, steps: usize) -> Vec<TickSample> {
    let start = canid_host_sim::cycles::committed_u1().expect("committed limit cycle");
    let mut cl = ClosedLoop::new(
        Model::new(ModelParams::CANID),
        Terrain::flat(),
        SimConfig::default(),
        &FirmwareConfig::default(),
        &start,
        ControllerId::PRIMARY,
    )
    .with_effects(effects)
    .with_trajectory();
    for _ in 0..steps {
        cl.run_step().expect("u1 bounds");
    }
    cl.trajectory.take().expect("trajectory on")
}

/// The time of the first tick at which the drivers apply a command.
fn first_command(trajectory: &[TickSample]) -> f64 {
    trajectory
        .iter()
        .find(|s| s.command != CommandFrame::default())
        .expect("a command arrives")
        .time
}

/// The state's bits at every tick.
fn bits(trajectory: &[TickSample]) -> Vec<(u64, Vec<u64>)> {
    trajectory
        .iter()
        .map(|s| (s.time.to_bits(), s.x.iter().map(|v| v.to_bits()).collect()))
        .collect()
}

#[test]
fn the_effects_path_with_nothing_in_it_is_the_plain_loop_bit_for_bit() {
    // A torque limit no command reaches takes the loop through the effects
    // path (the in-flight queue, the motors) without changing anything.
    let mut effects = LoopEffects::default();
    effects.motors[2] = JointMotor {
        torque_limit: 1e9,
        bandwidth_hz: None,
    };
    assert_ne!(effects, LoopEffects::default());
    let plain = run(LoopEffects::default(), 2);
    let through = run(effects, 2);
    assert!(plain.len() > 500, "{} ticks", plain.len());
    assert_eq!(bits(&plain), bits(&through));
}

#[test]
fn latency_delays_the_first_command_by_exactly_that_latency() {
    let nominal = first_command(&run(LoopEffects::default(), 1));
    assert_eq!(nominal, 0.0, "the first tick commands at once");
    for (sensor_us, command_us) in [(3000, 0), (1000, 2000), (0, 2000)] {
        let effects = LoopEffects {
            sensor_latency_us: sensor_us,
            command_latency_us: command_us,
            ..LoopEffects::default()
        };
        let first = first_command(&run(effects, 1));
        let total = (sensor_us + command_us) as f64 * 1e-6;
        assert!(
            (first - total).abs() < 1e-9,
            "latency {sensor_us} + {command_us} us: first command at {first} s"
        );
    }
}

#[test]
fn sensor_noise_is_seeded_and_changes_the_run() {
    let noisy = |seed| {
        let mut effects = LoopEffects::default();
        // The rear body's pitch, which the spine's control feeds back:
        // 0.1 deg, about an IMU's attitude noise.
        effects.noise.signals[0] = SignalNoise {
            std: 0.0017,
            bias: 0.0,
        };
        effects.noise.seed = seed;
        bits(&run(effects, 1))
    };
    let plain = bits(&run(LoopEffects::default(), 1));
    let (a, b, c) = (noisy(5), noisy(5), noisy(6));
    // Compared as booleans: a failure's message is then short.
    assert!(a == b, "the same seed gave two runs");
    assert!(a != c, "two seeds gave one run");
    assert!(a != plain, "noise changed nothing");
}
