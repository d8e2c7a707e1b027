//! What crosses between the robot (or the simulator) and the firmware.
//!
//! The [`SensorFrame`] holds only what a robot measures (SPEC section 3): body
//! angles and rates (one IMU per body segment), hip joint angles and rates
//! (encoders, relative to the body segment the hip is on), leg lengths and rates
//! (leg-length sensors), foot contact switches, the state estimator's hip height
//! and velocity, and the terrain sensor's view of the next two gaps. Nothing else
//! crosses from the simulator to the firmware.
//!
//! The [`CommandFrame`] is what the firmware sends the three motor drivers.

use serde::{Deserialize, Serialize};

/// Foot contact switches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Contact {
    /// Rear toe on the ground.
    pub rear: bool,
    /// Front toe on the ground.
    pub front: bool,
}

impl Contact {
    /// Neither toe touches the ground.
    pub fn is_flight(&self) -> bool {
        !self.rear && !self.front
    }
}

/// The terrain sensor's report of one gap: the next gap the rear hip has
/// not passed ([`SensorFrame::terrain`]), or the one after it
/// ([`SensorFrame::terrain_beyond`]).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TerrainAhead {
    /// Horizontal distance from the front hip to the gap's near edge, m
    /// (negative once the front hip is past the near edge).
    pub distance_to_near_edge: f32,
    /// Gap width, m.
    pub width: f32,
    /// The gap's number along the course, mod [`GAP_NUMBERS`]: the gap a
    /// TerrainBeyond frame reports belongs with the TerrainAhead frame's
    /// when its number is one more (the two frames go out 4 ms apart, and
    /// the sensor's view may change between them).
    pub gap_number: u8,
}

/// How many gap numbers the terrain messages tell apart (a 3-bit code).
pub const GAP_NUMBERS: u8 = 8;

impl TerrainAhead {
    /// True when `beyond` is numbered as the gap after this one (numbers
    /// taken mod [`GAP_NUMBERS`], as the 3-bit code carries them).
    pub fn is_followed_by(&self, beyond: &TerrainAhead) -> bool {
        beyond.gap_number % GAP_NUMBERS == self.gap_number.wrapping_add(1) % GAP_NUMBERS
    }

    /// True when both numbers are finite.
    pub fn is_finite(&self) -> bool {
        self.distance_to_near_edge.is_finite() && self.width.is_finite()
    }
}

/// One sample of everything the firmware may know about the robot.
///
/// Angles are absolute (from +x, counter-clockwise) except the hip joint
/// encoders, which read the leg relative to its body segment:
/// `rear_hip_joint = th1 - th2`, `front_hip_joint = th4 - th3`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct SensorFrame {
    /// Rear body pitch th2, rad (rear IMU).
    pub rear_body_angle: f32,
    /// Front body pitch th3, rad (front IMU).
    pub front_body_angle: f32,
    /// Rear body pitch rate, rad/s.
    pub rear_body_rate: f32,
    /// Front body pitch rate, rad/s.
    pub front_body_rate: f32,
    /// Rear hip encoder, th1 - th2, rad.
    pub rear_hip_joint: f32,
    /// Front hip encoder, th4 - th3, rad.
    pub front_hip_joint: f32,
    /// Rear hip encoder rate, rad/s.
    pub rear_hip_joint_rate: f32,
    /// Front hip encoder rate, rad/s.
    pub front_hip_joint_rate: f32,
    /// Rear leg length r1, m.
    pub rear_leg_length: f32,
    /// Front leg length r4, m.
    pub front_leg_length: f32,
    /// Rear leg length rate, m/s.
    pub rear_leg_rate: f32,
    /// Front leg length rate, m/s.
    pub front_leg_rate: f32,
    /// Foot contact switches.
    pub contact: Contact,
    /// Estimated rear hip height y1, m.
    pub hip_height: f32,
    /// Estimated rear hip forward velocity, m/s.
    pub hip_velocity_x: f32,
    /// Estimated rear hip vertical velocity, m/s.
    pub hip_velocity_y: f32,
    /// The next gap ahead, if the terrain sensor sees one.
    pub terrain: Option<TerrainAhead>,
    /// The gap after the next one, if the terrain sensor sees it (its
    /// distance also from the front hip).
    pub terrain_beyond: Option<TerrainAhead>,
}

impl SensorFrame {
    /// True when every number in the frame is finite.
    pub fn is_finite(&self) -> bool {
        let t = self.terrain.unwrap_or_default();
        let b = self.terrain_beyond.unwrap_or_default();
        [
            self.rear_body_angle,
            self.front_body_angle,
            self.rear_body_rate,
            self.front_body_rate,
            self.rear_hip_joint,
            self.front_hip_joint,
            self.rear_hip_joint_rate,
            self.front_hip_joint_rate,
            self.rear_leg_length,
            self.front_leg_length,
            self.rear_leg_rate,
            self.front_leg_rate,
            self.hip_height,
            self.hip_velocity_x,
            self.hip_velocity_y,
            t.distance_to_near_edge,
            t.width,
            b.distance_to_near_edge,
            b.width,
        ]
        .iter()
        .all(|v| v.is_finite())
    }

    /// Absolute rear leg angle th1 = th2 + encoder, rad.
    pub fn rear_leg_angle(&self) -> f32 {
        self.rear_body_angle + self.rear_hip_joint
    }

    /// Absolute front leg angle th4 = th3 + encoder, rad.
    pub fn front_leg_angle(&self) -> f32 {
        self.front_body_angle + self.front_hip_joint
    }

    /// Absolute rear leg angular rate, rad/s.
    pub fn rear_leg_rate_abs(&self) -> f32 {
        self.rear_body_rate + self.rear_hip_joint_rate
    }

    /// Absolute front leg angular rate, rad/s.
    pub fn front_leg_rate_abs(&self) -> f32 {
        self.front_body_rate + self.front_hip_joint_rate
    }
}

/// The firmware's command to the three motor drivers.
///
/// Torques are relative (SPEC section 2): the rear hip torque acts `+` on th1 and
/// `-` on th2, the front hip `+` on th4 and `-` on th3, the spine `+` on th3 and
/// `-` on th2. The leg targets are the touchdown angles the swing controllers
/// aim for (absolute, rad); the drivers pass them to the leg's 4-bar clearance
/// model (see `ModelParams::swing_clearance_window`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct CommandFrame {
    /// Rear hip torque tau_rl, N m.
    pub rear_hip_torque: f32,
    /// Front hip torque tau_fl, N m.
    pub front_hip_torque: f32,
    /// Spine torque tau_sp, N m.
    pub spine_torque: f32,
    /// Commanded rear leg touchdown angle, rad (absolute).
    pub rear_leg_target: f32,
    /// Commanded front leg touchdown angle, rad (absolute).
    pub front_leg_target: f32,
}

impl CommandFrame {
    /// True when every number in the frame is finite.
    pub fn is_finite(&self) -> bool {
        [
            self.rear_hip_torque,
            self.front_hip_torque,
            self.spine_torque,
            self.rear_leg_target,
            self.front_leg_target,
        ]
        .iter()
        .all(|v| v.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gap_numbers_pair_mod_eight_whatever_the_field_holds() {
        let gap = |gap_number| TerrainAhead {
            gap_number,
            ..TerrainAhead::default()
        };
        assert!(gap(3).is_followed_by(&gap(4)));
        assert!(gap(7).is_followed_by(&gap(0)));
        assert!(!gap(3).is_followed_by(&gap(3)) && !gap(4).is_followed_by(&gap(3)));
        // Out of the code's range (a frame built in memory): no overflow.
        assert!(gap(255).is_followed_by(&gap(0)));
        assert!(gap(6).is_followed_by(&gap(15)));
    }
}
