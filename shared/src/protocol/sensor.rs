//! Which message carries which field of the [`SensorFrame`]: the one mapping
//! the sensor nodes (simulated or real) encode with and the firmware
//! assembles its sample from.

use super::codec::{HipEncoder, Imu, LegSensors, Message, StateEstimate};
use super::messages::MessageKind;
use crate::frames::SensorFrame;

/// The sensor messages in the order of a sensor cycle on the bus: the slow
/// ones first, the Imu last, because its arrival starts the firmware's
/// control tick.
pub const SENSOR_CYCLE_ORDER: [MessageKind; 7] = [
    MessageKind::StateEstimate,
    MessageKind::TerrainAhead,
    MessageKind::TerrainBeyond,
    MessageKind::RearHipEncoder,
    MessageKind::FrontHipEncoder,
    MessageKind::LegSensors,
    MessageKind::Imu,
];

/// The message `kind` with its fields taken from `s` (`contact_event`
/// flags a LegSensors frame sent out of cycle); `None` for a message that
/// carries no sensor data.
pub fn sensor_message(kind: MessageKind, s: &SensorFrame, contact_event: bool) -> Option<Message> {
    Some(match kind {
        MessageKind::Imu => Message::Imu(Imu {
            rear_angle: s.rear_body_angle,
            front_angle: s.front_body_angle,
            rear_rate: s.rear_body_rate,
            front_rate: s.front_body_rate,
        }),
        MessageKind::RearHipEncoder => Message::RearHipEncoder(HipEncoder {
            angle: s.rear_hip_joint,
            rate: s.rear_hip_joint_rate,
        }),
        MessageKind::FrontHipEncoder => Message::FrontHipEncoder(HipEncoder {
            angle: s.front_hip_joint,
            rate: s.front_hip_joint_rate,
        }),
        MessageKind::LegSensors => Message::LegSensors(LegSensors {
            contact: s.contact,
            contact_event,
            rear_length: s.rear_leg_length,
            front_length: s.front_leg_length,
            rear_rate: s.rear_leg_rate,
            front_rate: s.front_leg_rate,
        }),
        MessageKind::StateEstimate => Message::StateEstimate(StateEstimate {
            hip_height: s.hip_height,
            hip_velocity_x: s.hip_velocity_x,
            hip_velocity_y: s.hip_velocity_y,
        }),
        MessageKind::TerrainAhead => Message::TerrainAhead(s.terrain),
        MessageKind::TerrainBeyond => Message::TerrainBeyond(s.terrain_beyond),
        MessageKind::MotorCommand | MessageKind::LegTargets => return None,
    })
}

/// Writes the fields `message` carries into `s` (other messages leave it
/// as it is).
pub fn apply(s: &mut SensorFrame, message: &Message) {
    match message {
        Message::Imu(m) => {
            s.rear_body_angle = m.rear_angle;
            s.front_body_angle = m.front_angle;
            s.rear_body_rate = m.rear_rate;
            s.front_body_rate = m.front_rate;
        }
        Message::RearHipEncoder(m) => {
            s.rear_hip_joint = m.angle;
            s.rear_hip_joint_rate = m.rate;
        }
        Message::FrontHipEncoder(m) => {
            s.front_hip_joint = m.angle;
            s.front_hip_joint_rate = m.rate;
        }
        Message::LegSensors(m) => {
            s.contact = m.contact;
            s.rear_leg_length = m.rear_length;
            s.front_leg_length = m.front_length;
            s.rear_leg_rate = m.rear_rate;
            s.front_leg_rate = m.front_rate;
        }
        Message::StateEstimate(m) => {
            s.hip_height = m.hip_height;
            s.hip_velocity_x = m.hip_velocity_x;
            s.hip_velocity_y = m.hip_velocity_y;
        }
        Message::TerrainAhead(t) => s.terrain = *t,
        Message::TerrainBeyond(t) => s.terrain_beyond = *t,
        Message::MotorCommand(_) | Message::LegTargets(_) => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Contact, TerrainAhead};

    #[test]
    fn the_sensor_messages_carry_every_field_once() {
        let s = SensorFrame {
            rear_body_angle: 0.1,
            front_body_angle: 0.2,
            rear_body_rate: 0.3,
            front_body_rate: 0.4,
            rear_hip_joint: 0.5,
            front_hip_joint: 0.6,
            rear_hip_joint_rate: 0.7,
            front_hip_joint_rate: 0.8,
            rear_leg_length: 0.9,
            front_leg_length: 1.0,
            rear_leg_rate: 1.1,
            front_leg_rate: 1.2,
            contact: Contact {
                rear: true,
                front: false,
            },
            hip_height: 1.3,
            hip_velocity_x: 1.4,
            hip_velocity_y: 1.5,
            terrain: Some(TerrainAhead {
                distance_to_near_edge: 1.6,
                width: 1.7,
                gap_number: 5,
            }),
            terrain_beyond: Some(TerrainAhead {
                distance_to_near_edge: 1.8,
                width: 1.9,
                gap_number: 6,
            }),
        };
        let mut back = SensorFrame::default();
        for kind in SENSOR_CYCLE_ORDER {
            apply(&mut back, &sensor_message(kind, &s, false).unwrap());
        }
        assert_eq!(back, s);
        assert!(sensor_message(MessageKind::MotorCommand, &s, false).is_none());
    }
}
