//! What a robot's loop has that the firmware's model does not, beside the
//! plant's own parameters and its floor: latency on the way to the
//! firmware and on the way back, noise and bias on every sensor signal,
//! and motors with a torque limit and a bandwidth. The closed loop
//! applies them ([`crate::ClosedLoop::with_effects`]); the firmware keeps
//! its nominal model and knows nothing of them.

use canid_shared::random::Random;
use canid_shared::SensorFrame;

/// The sensor signals noise and bias apply to, by their names in a plant
/// file's `[noise]` table: the continuous fields of [`SensorFrame`], in
/// its order.
pub const SIGNALS: [&str; 15] = [
    "rear_body_angle",
    "front_body_angle",
    "rear_body_rate",
    "front_body_rate",
    "rear_hip_joint",
    "front_hip_joint",
    "rear_hip_joint_rate",
    "front_hip_joint_rate",
    "rear_leg_length",
    "front_leg_length",
    "rear_leg_rate",
    "front_leg_rate",
    "hip_height",
    "hip_velocity_x",
    "hip_velocity_y",
];

/// The joints a motor drives, by their names in a plant file's `[motor]`
/// table, in [`canid_plant::Actuation`]'s order.
pub const JOINTS: [&str; 3] = ["rear_hip", "front_hip", "spine"];

/// One signal's error: white noise of standard deviation `std` and a
/// constant `bias`, in the signal's unit.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SignalNoise {
    /// Standard deviation of the white noise.
    pub std: f64,
    /// Constant offset.
    pub bias: f64,
}

/// Noise and bias on every sensor signal, drawn from one seeded stream
/// (the same seed, the same noise: runs stay deterministic).
#[derive(Debug, Clone, PartialEq)]
pub struct SensorNoise {
    /// Each signal's error, in [`SIGNALS`] order.
    pub signals: [SignalNoise; 15],
    /// The seed of the draws.
    pub seed: u64,
}

impl SensorNoise {
    /// No noise on any signal.
    pub fn none() -> SensorNoise {
        SensorNoise {
            signals: [SignalNoise::default(); 15],
            seed: 0,
        }
    }

    /// True when some signal has noise or bias.
    pub fn is_active(&self) -> bool {
        self.signals.iter().any(|s| s.std != 0.0 || s.bias != 0.0)
    }
}

/// The mutable view of a frame's signals, in [`SIGNALS`] order.
fn signals_of(s: &mut SensorFrame) -> [&mut f32; 15] {
    [
        &mut s.rear_body_angle,
        &mut s.front_body_angle,
        &mut s.rear_body_rate,
        &mut s.front_body_rate,
        &mut s.rear_hip_joint,
        &mut s.front_hip_joint,
        &mut s.rear_hip_joint_rate,
        &mut s.front_hip_joint_rate,
        &mut s.rear_leg_length,
        &mut s.front_leg_length,
        &mut s.rear_leg_rate,
        &mut s.front_leg_rate,
        &mut s.hip_height,
        &mut s.hip_velocity_x,
        &mut s.hip_velocity_y,
    ]
}

/// Adds each signal's bias and a fresh noise draw from `draws` to `frame`.
/// A signal without noise takes no draw, so adding noise to one signal
/// leaves the others' draws as they were.
pub fn add_noise(noise: &SensorNoise, draws: &mut Random, frame: &mut SensorFrame) {
    for (value, n) in signals_of(frame).into_iter().zip(&noise.signals) {
        let mut error = n.bias;
        if n.std != 0.0 {
            error += n.std * draws.normal();
        }
        if error != 0.0 {
            *value = (f64::from(*value) + error) as f32;
        }
    }
}

/// One joint's motor: the torque it can give, and how fast it follows its
/// driver's command (first order, `bandwidth_hz` at -3 dB; `None`: at
/// once).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointMotor {
    /// The largest |torque| it gives, N m.
    pub torque_limit: f64,
    /// Its -3 dB bandwidth, Hz.
    pub bandwidth_hz: Option<f64>,
}

impl Default for JointMotor {
    /// A motor that gives what it is told at once.
    fn default() -> Self {
        JointMotor {
            torque_limit: f64::INFINITY,
            bandwidth_hz: None,
        }
    }
}

/// The three motors, in [`JOINTS`] order.
pub type Motors = [JointMotor; 3];

/// The motors' torque is held for at most this long before a motor with
/// a bandwidth is brought up to date, s (a quarter of the control
/// period: a 100 Hz motor's time constant is 1.6 ms).
pub const MOTOR_UPDATE: f64 = 2.5e-4;

/// A motor's torque after `dt` of following `command` from `torque`
/// (the first-order lag's exact step for a command held over `dt`).
pub fn follow(motor: &JointMotor, torque: f64, command: f64, dt: f64) -> f64 {
    let limited = command.clamp(-motor.torque_limit, motor.torque_limit);
    match motor.bandwidth_hz {
        Some(f) => {
            let decay = (-dt * core::f64::consts::TAU * f).exp();
            limited + (torque - limited) * decay
        }
        None => limited,
    }
}

/// The loop's effects: latency both ways, sensor noise, motors.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopEffects {
    /// From sampling to the firmware: the sensor frames go on the bus this
    /// long after the state they report, µs.
    pub sensor_latency_us: u64,
    /// From the firmware's command on the bus to the torque at the joint
    /// (driver and current loop), µs.
    pub command_latency_us: u64,
    /// Noise and bias on the sensor signals.
    pub noise: SensorNoise,
    /// The motors.
    pub motors: Motors,
}

impl Default for LoopEffects {
    /// None: the loop as the firmware's model has it.
    fn default() -> Self {
        LoopEffects {
            sensor_latency_us: 0,
            command_latency_us: 0,
            noise: SensorNoise::none(),
            motors: [JointMotor::default(); 3],
        }
    }
}

impl LoopEffects {
    /// True when a motor has a bandwidth (the loop must update its torque
    /// between ticks).
    pub fn motors_lag(&self) -> bool {
        self.motors.iter().any(|m| m.bandwidth_hz.is_some())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_is_seeded_and_bias_is_added() {
        let mut noise = SensorNoise::none();
        assert!(!noise.is_active());
        noise.signals[0] = SignalNoise {
            std: 0.0,
            bias: 0.01,
        };
        noise.signals[12] = SignalNoise {
            std: 0.002,
            bias: 0.0,
        };
        assert!(noise.is_active());
        let frame = SensorFrame::default();
        let draw = |seed| {
            let mut f = frame;
            add_noise(&noise, &mut Random::new(seed), &mut f);
            f
        };
        let (a, b, c) = (draw(1), draw(1), draw(2));
        assert_eq!(a, b);
        assert_ne!(a.hip_height, c.hip_height);
        assert!((a.rear_body_angle - 0.01).abs() < 1e-7);
        assert_eq!(a.front_body_angle, 0.0);
        assert!(a.hip_height.abs() < 0.002 * 6.0);
    }

    #[test]
    fn a_motor_limits_and_lags() {
        let instant = JointMotor {
            torque_limit: 10.0,
            bandwidth_hz: None,
        };
        assert_eq!(follow(&instant, 0.0, 25.0, 1e-4), 10.0);
        assert_eq!(follow(&instant, 0.0, -25.0, 1e-4), -10.0);
        let slow = JointMotor {
            torque_limit: 100.0,
            bandwidth_hz: Some(50.0),
        };
        // After one time constant the step response is 1 - 1/e.
        let tau = 1.0 / (core::f64::consts::TAU * 50.0);
        let t = follow(&slow, 0.0, 1.0, tau);
        assert!((t - (1.0 - (-1.0f64).exp())).abs() < 1e-12);
        // In two halves as in one.
        let half = follow(&slow, follow(&slow, 0.0, 1.0, tau / 2.0), 1.0, tau / 2.0);
        assert!((half - t).abs() < 1e-12);
    }
}
