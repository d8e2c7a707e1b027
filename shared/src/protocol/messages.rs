//! The message set: who sends what, on which id, at which rate, in which bits.
//! `docs/can-protocol.md` describes it and `shared/canid.dbc` is generated from
//! these tables (`cargo run -p canid-host-sim -- dbc`).

use super::signal::{SignalKind, SignalSpec};

/// A node on the bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Node {
    /// The control firmware.
    Firmware,
    /// The rear hip motor driver (with its joint encoder).
    RearHipDriver,
    /// The front hip motor driver (with its joint encoder).
    FrontHipDriver,
    /// The spine motor driver.
    SpineDriver,
    /// The IMU board: one gyro and attitude filter per body segment.
    Imu,
    /// The leg-length sensors and foot contact switches.
    LegSensors,
    /// The state estimator (hip height and velocity).
    StateEstimator,
    /// The terrain sensor (the next two gaps ahead).
    TerrainSensor,
}

impl Node {
    /// Every node.
    pub const ALL: [Node; 8] = [
        Node::Firmware,
        Node::RearHipDriver,
        Node::FrontHipDriver,
        Node::SpineDriver,
        Node::Imu,
        Node::LegSensors,
        Node::StateEstimator,
        Node::TerrainSensor,
    ];

    /// The node's name in the DBC file.
    pub const fn name(self) -> &'static str {
        match self {
            Node::Firmware => "FIRMWARE",
            Node::RearHipDriver => "REAR_HIP_DRIVER",
            Node::FrontHipDriver => "FRONT_HIP_DRIVER",
            Node::SpineDriver => "SPINE_DRIVER",
            Node::Imu => "IMU",
            Node::LegSensors => "LEG_SENSORS",
            Node::StateEstimator => "STATE_ESTIMATOR",
            Node::TerrainSensor => "TERRAIN_SENSOR",
        }
    }
}

/// When a message is sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transmission {
    /// Every `period_us` microseconds, in the cycles where
    /// `time % period_us == offset_us` (offsets spread the slow messages
    /// over different cycles).
    Periodic {
        /// Period, µs.
        period_us: u32,
        /// Phase within the period, µs (a multiple of the control period).
        offset_us: u32,
    },
    /// Every `period_us` and, in addition, at once when `event` happens.
    PeriodicAndEvent {
        /// Period, µs.
        period_us: u32,
        /// Phase within the period, µs.
        offset_us: u32,
        /// The event, for the documentation.
        event: &'static str,
        /// The most events per second the bus budget allows for.
        max_events_per_s: u32,
    },
}

impl Transmission {
    /// The period, µs.
    pub const fn period_us(&self) -> u32 {
        match *self {
            Transmission::Periodic { period_us, .. } => period_us,
            Transmission::PeriodicAndEvent { period_us, .. } => period_us,
        }
    }

    /// The phase within the period, µs.
    pub const fn offset_us(&self) -> u32 {
        match *self {
            Transmission::Periodic { offset_us, .. } => offset_us,
            Transmission::PeriodicAndEvent { offset_us, .. } => offset_us,
        }
    }

    /// True when the periodic frame is due in control cycle `cycle`.
    pub const fn due_in_cycle(&self, cycle: u64) -> bool {
        (cycle * CONTROL_PERIOD_US as u64) % self.period_us() as u64 == self.offset_us() as u64
    }

    /// True when a sender that powered up in cycle 0 sends its periodic
    /// frame in `cycle`: at once in cycle 0, then on its schedule from one
    /// period after power-up on (two frames of a message are never closer
    /// than its period, which receivers rely on).
    pub const fn due_after_power_up(&self, cycle: u64) -> bool {
        cycle == 0
            || (self.due_in_cycle(cycle)
                && cycle * CONTROL_PERIOD_US as u64 >= self.period_us() as u64)
    }

    /// Frames per second at most (periodic plus budgeted events).
    pub fn max_frames_per_s(&self) -> f64 {
        match *self {
            Transmission::Periodic { period_us, .. } => 1e6 / period_us as f64,
            Transmission::PeriodicAndEvent {
                period_us,
                max_events_per_s,
                ..
            } => 1e6 / period_us as f64 + max_events_per_s as f64,
        }
    }
}

/// The messages canid defines.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MessageKind {
    /// Firmware to the three motor drivers: the torques.
    MotorCommand,
    /// Firmware to the hip drivers: the swing touchdown angles.
    LegTargets,
    /// Leg lengths, rates and contact switches.
    LegSensors,
    /// Body pitch angles and rates.
    Imu,
    /// Rear hip encoder.
    RearHipEncoder,
    /// Front hip encoder.
    FrontHipEncoder,
    /// Estimated hip height and velocity.
    StateEstimate,
    /// The next gap ahead.
    TerrainAhead,
    /// The gap after the next one.
    TerrainBeyond,
}

/// One message's definition.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MessageSpec {
    /// Which message.
    pub kind: MessageKind,
    /// Name, as in the DBC file.
    pub name: &'static str,
    /// 11-bit CAN id (lower wins arbitration).
    pub id: u16,
    /// Data bytes.
    pub len: u8,
    /// The E2E data id the CRC covers (never on the wire).
    pub data_id: u16,
    /// Sender.
    pub sender: Node,
    /// Receivers.
    pub receivers: &'static [Node],
    /// When it is sent.
    pub transmission: Transmission,
    /// How old the newest accepted frame may be before a receiver calls the
    /// message stale, µs.
    pub max_age_us: u32,
    /// The signals after the E2E header (CRC in byte 0, counter in bits 8..12).
    pub signals: &'static [SignalSpec],
}

const fn signal(
    name: &'static str,
    start: u8,
    bits: u8,
    signed: bool,
    factor: f32,
    unit: &'static str,
) -> SignalSpec {
    SignalSpec {
        name,
        start,
        bits,
        signed,
        factor,
        unit,
        kind: SignalKind::Number,
    }
}

const fn flag(name: &'static str, start: u8) -> SignalSpec {
    SignalSpec {
        kind: SignalKind::Flag,
        ..signal(name, start, 1, false, 1.0, "")
    }
}

const fn code(name: &'static str, start: u8, bits: u8, values: u16) -> SignalSpec {
    SignalSpec {
        kind: SignalKind::Code { values },
        ..signal(name, start, bits, false, 1.0, "")
    }
}

/// The E2E CRC: byte 0 of every frame.
pub const CRC_SIGNAL: SignalSpec = code("crc", 0, 8, 256);
/// The E2E rolling counter: bits 8..12 of every frame.
pub const COUNTER_SIGNAL: SignalSpec = code("counter", 8, 4, 16);

/// The control period: the base rate of the bus, µs.
pub const CONTROL_PERIOD_US: u32 = 1000;

/// The E2E data id of a CAN id: 0xCA00 XOR the id (distinct per message,
/// so a frame moved to another id fails its CRC).
pub const fn data_id(id: u16) -> u16 {
    0xCA00 ^ id
}

const DRIVERS: &[Node] = &[Node::RearHipDriver, Node::FrontHipDriver, Node::SpineDriver];
const HIP_DRIVERS: &[Node] = &[Node::RearHipDriver, Node::FrontHipDriver];
const FIRMWARE: &[Node] = &[Node::Firmware];

/// The signals of both terrain messages (TerrainAhead, TerrainBeyond).
const TERRAIN_SIGNALS: &[SignalSpec] = &[
    flag("gap_seen", 12),
    code("gap_number", 13, 3, 8),
    signal("distance_to_near_edge", 16, 16, true, 0.001, "m"),
    signal("gap_width", 32, 16, false, 0.001, "m"),
];

/// Every message, in id order.
pub const MESSAGES: [MessageSpec; 9] = [
    MessageSpec {
        kind: MessageKind::MotorCommand,
        name: "MotorCommand",
        id: 0x080,
        len: 7,
        data_id: data_id(0x080),
        sender: Node::Firmware,
        receivers: DRIVERS,
        transmission: Transmission::PeriodicAndEvent {
            period_us: CONTROL_PERIOD_US,
            offset_us: 0,
            event: "a contact-event control tick",
            max_events_per_s: 20,
        },
        max_age_us: 1500,
        signals: &[
            code(
                "controller",
                12,
                3,
                crate::controller::CONTROLLERS.len() as u16,
            ),
            code("phase", 15, 2, 4),
            signal("rear_hip_torque", 17, 13, true, 0.04, "N.m"),
            signal("front_hip_torque", 30, 13, true, 0.04, "N.m"),
            signal("spine_torque", 43, 13, true, 0.04, "N.m"),
        ],
    },
    MessageSpec {
        kind: MessageKind::LegTargets,
        name: "LegTargets",
        id: 0x090,
        len: 6,
        data_id: data_id(0x090),
        sender: Node::Firmware,
        receivers: HIP_DRIVERS,
        transmission: Transmission::PeriodicAndEvent {
            period_us: 100_000,
            offset_us: 3000,
            event: "a target change (at an apex)",
            max_events_per_s: 10,
        },
        max_age_us: 250_000,
        signals: &[
            signal("rear_leg_target", 16, 16, true, 0.0001, "rad"),
            signal("front_leg_target", 32, 16, true, 0.0001, "rad"),
        ],
    },
    MessageSpec {
        kind: MessageKind::LegSensors,
        name: "LegSensors",
        id: 0x100,
        len: 8,
        data_id: data_id(0x100),
        sender: Node::LegSensors,
        receivers: FIRMWARE,
        transmission: Transmission::PeriodicAndEvent {
            period_us: CONTROL_PERIOD_US,
            offset_us: 0,
            event: "a contact switch edge",
            max_events_per_s: 20,
        },
        max_age_us: 1500,
        signals: &[
            flag("rear_contact", 12),
            flag("front_contact", 13),
            flag("contact_event", 14),
            signal("rear_leg_length", 16, 12, false, 0.0001, "m"),
            signal("front_leg_length", 28, 12, false, 0.0001, "m"),
            signal("rear_leg_rate", 40, 12, true, 0.002, "m/s"),
            signal("front_leg_rate", 52, 12, true, 0.002, "m/s"),
        ],
    },
    MessageSpec {
        kind: MessageKind::Imu,
        name: "Imu",
        id: 0x110,
        len: 8,
        data_id: data_id(0x110),
        sender: Node::Imu,
        receivers: FIRMWARE,
        transmission: Transmission::Periodic {
            period_us: CONTROL_PERIOD_US,
            offset_us: 0,
        },
        max_age_us: 1500,
        signals: &[
            signal("rear_body_angle", 12, 13, true, 0.0004, "rad"),
            signal("front_body_angle", 25, 13, true, 0.0004, "rad"),
            signal("rear_body_rate", 38, 13, true, 0.004, "rad/s"),
            signal("front_body_rate", 51, 13, true, 0.004, "rad/s"),
        ],
    },
    MessageSpec {
        kind: MessageKind::RearHipEncoder,
        name: "RearHipEncoder",
        id: 0x120,
        len: 5,
        data_id: data_id(0x120),
        sender: Node::RearHipDriver,
        receivers: FIRMWARE,
        transmission: Transmission::Periodic {
            period_us: CONTROL_PERIOD_US,
            offset_us: 0,
        },
        max_age_us: 1500,
        signals: &[
            signal("rear_hip_joint", 12, 14, true, 0.0004, "rad"),
            signal("rear_hip_joint_rate", 26, 14, true, 0.008, "rad/s"),
        ],
    },
    MessageSpec {
        kind: MessageKind::FrontHipEncoder,
        name: "FrontHipEncoder",
        id: 0x121,
        len: 5,
        data_id: data_id(0x121),
        sender: Node::FrontHipDriver,
        receivers: FIRMWARE,
        transmission: Transmission::Periodic {
            period_us: CONTROL_PERIOD_US,
            offset_us: 0,
        },
        max_age_us: 1500,
        signals: &[
            signal("front_hip_joint", 12, 14, true, 0.0004, "rad"),
            signal("front_hip_joint_rate", 26, 14, true, 0.008, "rad/s"),
        ],
    },
    MessageSpec {
        kind: MessageKind::StateEstimate,
        name: "StateEstimate",
        id: 0x130,
        len: 8,
        data_id: data_id(0x130),
        sender: Node::StateEstimator,
        receivers: FIRMWARE,
        transmission: Transmission::Periodic {
            period_us: 2000,
            offset_us: 0,
        },
        max_age_us: 2500,
        signals: &[
            signal("hip_height", 16, 16, false, 0.00002, "m"),
            signal("hip_velocity_x", 32, 16, true, 0.0002, "m/s"),
            signal("hip_velocity_y", 48, 16, true, 0.0001, "m/s"),
        ],
    },
    MessageSpec {
        kind: MessageKind::TerrainAhead,
        name: "TerrainAhead",
        id: 0x140,
        len: 6,
        data_id: data_id(0x140),
        sender: Node::TerrainSensor,
        receivers: FIRMWARE,
        transmission: Transmission::Periodic {
            period_us: 20_000,
            offset_us: 1000,
        },
        max_age_us: 50_000,
        signals: TERRAIN_SIGNALS,
    },
    // Protocol version 3: the gap after the next one. It cannot share
    // TerrainAhead's cycle (that cycle and a contact event would overrun
    // the 1 ms period, `bus_load`), so it goes out 4 ms later, with the
    // reading of its own cycle; its gap_number pairs it with TerrainAhead.
    MessageSpec {
        kind: MessageKind::TerrainBeyond,
        name: "TerrainBeyond",
        id: 0x141,
        len: 6,
        data_id: data_id(0x141),
        sender: Node::TerrainSensor,
        receivers: FIRMWARE,
        transmission: Transmission::Periodic {
            period_us: 20_000,
            offset_us: 5000,
        },
        max_age_us: 50_000,
        signals: TERRAIN_SIGNALS,
    },
];

impl MessageKind {
    /// The message's definition.
    pub const fn spec(self) -> &'static MessageSpec {
        &MESSAGES[self.index()]
    }

    /// The index of this kind in [`MESSAGES`] (for per-message tables;
    /// `MESSAGES` holds one entry per kind, in this order, tested).
    pub const fn index(self) -> usize {
        match self {
            MessageKind::MotorCommand => 0,
            MessageKind::LegTargets => 1,
            MessageKind::LegSensors => 2,
            MessageKind::Imu => 3,
            MessageKind::RearHipEncoder => 4,
            MessageKind::FrontHipEncoder => 5,
            MessageKind::StateEstimate => 6,
            MessageKind::TerrainAhead => 7,
            MessageKind::TerrainBeyond => 8,
        }
    }

    /// The message of a CAN id, if canid defines one.
    pub fn from_id(id: u16) -> Option<MessageKind> {
        MESSAGES.iter().find(|m| m.id == id).map(|m| m.kind)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_is_consistent() {
        let mut previous = None;
        for (i, m) in MESSAGES.iter().enumerate() {
            assert_eq!(m.kind.spec().id, m.id);
            assert_eq!(m.kind.index(), i);
            assert!(m.id <= 0x7FF && m.len >= 2 && m.len <= 8);
            if let Some(p) = previous {
                assert!(m.id > p, "ids in order, no duplicates");
            }
            previous = Some(m.id);
            // Signals lie after the E2E header, inside the frame, apart.
            let mut used = 0u64;
            used |= 0xFFF;
            for s in m.signals {
                assert!(s.start >= 12 && s.end() <= m.len * 8, "{}", s.name);
                let mask = ((1u128 << s.bits) - 1) << s.start;
                assert_eq!(used & mask as u64, 0, "{} overlaps", s.name);
                used |= mask as u64;
            }
            // A frame is never longer than it needs to be.
            let last = m.signals.iter().map(|s| s.end()).max().unwrap_or(12);
            assert_eq!(m.len, last.div_ceil(8), "{}", m.name);
        }
    }

    #[test]
    fn max_torque_is_the_largest_torque_a_command_carries() {
        for s in &MessageKind::MotorCommand.spec().signals[2..] {
            assert!(s.name.ends_with("_torque"));
            assert_eq!(s.physical(s.raw_range().1), super::super::MAX_TORQUE);
            assert_eq!(s.quantize(super::super::MAX_TORQUE), s.raw_range().1);
        }
    }
}
