//! Typed messages to and from protected frames: the one codec the firmware,
//! the simulator's nodes and the tools use.

use super::frame::CanFrame;
use super::messages::{MessageKind, MessageSpec};
use super::signal::load_word;
use crate::e2e;
use crate::frames::{Contact, TerrainAhead};
use crate::SharedError;

/// Torques for the three motor drivers.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotorCommand {
    /// The controller of the current step (index into `CONTROLLERS`; the 3
    /// bits hold all eight).
    pub controller: u8,
    /// The firmware's gait phase (`GaitPhase::code`: 0 descending, 1
    /// stance, 2 ascending), or [`SAFE_STATE_PHASE`] in the safe state.
    pub phase: u8,
    /// Rear hip torque, N m.
    pub rear_hip_torque: f32,
    /// Front hip torque, N m.
    pub front_hip_torque: f32,
    /// Spine torque, N m.
    pub spine_torque: f32,
}

/// The swing touchdown angles the hip drivers' clearance model aims at.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LegTargets {
    /// Rear leg touchdown angle, rad (absolute).
    pub rear: f32,
    /// Front leg touchdown angle, rad (absolute).
    pub front: f32,
}

/// Leg lengths, rates and the contact switches.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LegSensors {
    /// Contact switches.
    pub contact: Contact,
    /// Sent out of cycle because a contact switch changed.
    pub contact_event: bool,
    /// Rear leg length r1, m.
    pub rear_length: f32,
    /// Front leg length r4, m.
    pub front_length: f32,
    /// Rear leg length rate, m/s.
    pub rear_rate: f32,
    /// Front leg length rate, m/s.
    pub front_rate: f32,
}

/// Body pitch angles and rates.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Imu {
    /// Rear body pitch th2, rad.
    pub rear_angle: f32,
    /// Front body pitch th3, rad.
    pub front_angle: f32,
    /// Rear body pitch rate, rad/s.
    pub rear_rate: f32,
    /// Front body pitch rate, rad/s.
    pub front_rate: f32,
}

/// One hip encoder: the leg angle relative to its body segment.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HipEncoder {
    /// Joint angle, rad.
    pub angle: f32,
    /// Joint rate, rad/s.
    pub rate: f32,
}

/// The state estimator's hip height and velocity.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StateEstimate {
    /// Rear hip height y1, m.
    pub hip_height: f32,
    /// Rear hip forward velocity, m/s.
    pub hip_velocity_x: f32,
    /// Rear hip vertical velocity, m/s.
    pub hip_velocity_y: f32,
}

/// One message with its content.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Message {
    /// See [`MotorCommand`].
    MotorCommand(MotorCommand),
    /// See [`LegTargets`].
    LegTargets(LegTargets),
    /// See [`LegSensors`].
    LegSensors(LegSensors),
    /// See [`Imu`].
    Imu(Imu),
    /// The rear hip encoder.
    RearHipEncoder(HipEncoder),
    /// The front hip encoder.
    FrontHipEncoder(HipEncoder),
    /// See [`StateEstimate`].
    StateEstimate(StateEstimate),
    /// The next gap, or none in view.
    TerrainAhead(Option<TerrainAhead>),
    /// The gap after the next one, or none in view.
    TerrainBeyond(Option<TerrainAhead>),
}

/// A frame that passed its CRC: the message and its rolling counter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Received {
    /// The content.
    pub message: Message,
    /// The E2E counter (0..=15).
    pub counter: u8,
}

const MAX_SIGNALS: usize = 7;

/// Runs `$body` with `$spec` bound to the constant [`MessageSpec`] of
/// `$kind`, one match arm per message. Why: with the spec a constant, the
/// compiler unrolls [`pack`]'s and [`unpack`]'s signal loops and folds each
/// signal's shifts, masks, ranges and factor into the code, a codec
/// specialised per message from the one table (the table walked at run
/// time was a sixth of a closed-loop stride); the operations, and so the
/// bytes and values, are the same.
macro_rules! with_spec {
    ($kind:expr, |$spec:ident| $body:expr) => {
        with_spec!(@arms $kind, $spec, $body;
            MotorCommand, LegTargets, LegSensors, Imu, RearHipEncoder,
            FrontHipEncoder, StateEstimate, TerrainAhead, TerrainBeyond)
    };
    (@arms $kind:expr, $spec:ident, $body:expr; $($name:ident),*) => {
        match $kind {
            $(MessageKind::$name => {
                const SPEC: &MessageSpec = MessageKind::$name.spec();
                let $spec = SPEC;
                $body
            })*
        }
    };
}

/// The MotorCommand phase value of the safe state (zero torque, stale data).
pub const SAFE_STATE_PHASE: u8 = 3;

/// The largest torque a MotorCommand carries, N m (13-bit signed torques
/// at 0.04 N m: raw +-4095): the range of the motor drivers, which the
/// firmware limits its torques to.
pub const MAX_TORQUE: f32 = 163.8;

fn flag(v: bool) -> f32 {
    if v {
        1.0
    } else {
        0.0
    }
}

/// A terrain message's gap from its values (gap_seen, gap_number,
/// distance, width).
fn terrain(v: &[f32; MAX_SIGNALS]) -> Option<TerrainAhead> {
    (v[0] != 0.0).then_some(TerrainAhead {
        distance_to_near_edge: v[2],
        width: v[3],
        gap_number: v[1] as u8,
    })
}

impl Message {
    /// Which message this is.
    pub fn kind(&self) -> MessageKind {
        match self {
            Message::MotorCommand(_) => MessageKind::MotorCommand,
            Message::LegTargets(_) => MessageKind::LegTargets,
            Message::LegSensors(_) => MessageKind::LegSensors,
            Message::Imu(_) => MessageKind::Imu,
            Message::RearHipEncoder(_) => MessageKind::RearHipEncoder,
            Message::FrontHipEncoder(_) => MessageKind::FrontHipEncoder,
            Message::StateEstimate(_) => MessageKind::StateEstimate,
            Message::TerrainAhead(_) => MessageKind::TerrainAhead,
            Message::TerrainBeyond(_) => MessageKind::TerrainBeyond,
        }
    }

    /// What the frame says of itself where the message has a flag for it:
    /// LegSensors' `contact_event` (sent out of cycle), else none.
    pub fn event_flag(&self) -> Option<bool> {
        match self {
            Message::LegSensors(l) => Some(l.contact_event),
            _ => None,
        }
    }

    /// The signal values in the order of the spec's signal list, zero past
    /// its end. Each message fills the whole array itself: copying a list
    /// of its own length in was a `memcpy` call per frame.
    fn values(&self) -> [f32; MAX_SIGNALS] {
        match self {
            Message::MotorCommand(m) => [
                f32::from(m.controller & 0x07),
                f32::from(m.phase & 0x03),
                m.rear_hip_torque,
                m.front_hip_torque,
                m.spine_torque,
                0.0,
                0.0,
            ],
            Message::LegTargets(m) => [m.rear, m.front, 0.0, 0.0, 0.0, 0.0, 0.0],
            Message::LegSensors(m) => [
                flag(m.contact.rear),
                flag(m.contact.front),
                flag(m.contact_event),
                m.rear_length,
                m.front_length,
                m.rear_rate,
                m.front_rate,
            ],
            Message::Imu(m) => [
                m.rear_angle,
                m.front_angle,
                m.rear_rate,
                m.front_rate,
                0.0,
                0.0,
                0.0,
            ],
            Message::RearHipEncoder(m) | Message::FrontHipEncoder(m) => {
                [m.angle, m.rate, 0.0, 0.0, 0.0, 0.0, 0.0]
            }
            Message::StateEstimate(m) => [
                m.hip_height,
                m.hip_velocity_x,
                m.hip_velocity_y,
                0.0,
                0.0,
                0.0,
                0.0,
            ],
            Message::TerrainAhead(t) | Message::TerrainBeyond(t) => match t {
                Some(t) => [
                    1.0,
                    f32::from(t.gap_number % crate::frames::GAP_NUMBERS),
                    t.distance_to_near_edge,
                    t.width,
                    0.0,
                    0.0,
                    0.0,
                ],
                None => [0.0; MAX_SIGNALS],
            },
        }
    }

    fn from_values(kind: MessageKind, v: &[f32; MAX_SIGNALS]) -> Message {
        match kind {
            MessageKind::MotorCommand => Message::MotorCommand(MotorCommand {
                controller: v[0] as u8,
                phase: v[1] as u8,
                rear_hip_torque: v[2],
                front_hip_torque: v[3],
                spine_torque: v[4],
            }),
            MessageKind::LegTargets => Message::LegTargets(LegTargets {
                rear: v[0],
                front: v[1],
            }),
            MessageKind::LegSensors => Message::LegSensors(LegSensors {
                contact: Contact {
                    rear: v[0] != 0.0,
                    front: v[1] != 0.0,
                },
                contact_event: v[2] != 0.0,
                rear_length: v[3],
                front_length: v[4],
                rear_rate: v[5],
                front_rate: v[6],
            }),
            MessageKind::Imu => Message::Imu(Imu {
                rear_angle: v[0],
                front_angle: v[1],
                rear_rate: v[2],
                front_rate: v[3],
            }),
            MessageKind::RearHipEncoder => Message::RearHipEncoder(HipEncoder {
                angle: v[0],
                rate: v[1],
            }),
            MessageKind::FrontHipEncoder => Message::FrontHipEncoder(HipEncoder {
                angle: v[0],
                rate: v[1],
            }),
            MessageKind::StateEstimate => Message::StateEstimate(StateEstimate {
                hip_height: v[0],
                hip_velocity_x: v[1],
                hip_velocity_y: v[2],
            }),
            MessageKind::TerrainAhead => Message::TerrainAhead(terrain(v)),
            MessageKind::TerrainBeyond => Message::TerrainBeyond(terrain(v)),
        }
    }

    /// The protected frame of this message with rolling counter `counter`
    /// (mod 16): signals quantized and packed, counter and CRC-8 written.
    pub fn encode(&self, counter: u8) -> CanFrame {
        let values = self.values();
        with_spec!(self.kind(), |spec| pack(spec, &values, counter))
    }

    /// The message a received frame carries, after the length and CRC
    /// checks. Unknown ids, wrong lengths, bad CRCs and codes beyond their
    /// values are errors; the counter is the
    /// caller's to check (see [`super::stream::StreamCheck`]).
    pub fn decode(frame: &CanFrame) -> Result<Received, SharedError> {
        let id = frame.standard_id();
        let kind = MessageKind::from_id(id).ok_or(SharedError::UnknownMessage(id))?;
        with_spec!(kind, |spec| unpack(spec, frame))
    }
}

/// The protected frame of a message of `spec` with signal values `values`.
#[inline(always)]
fn pack(spec: &MessageSpec, values: &[f32; MAX_SIGNALS], counter: u8) -> CanFrame {
    let mut word = 0;
    for (signal, &value) in spec.signals.iter().zip(values) {
        word = signal.insert_raw(word, signal.quantize(value));
    }
    // Lengths in the table are 2..=8 and ids 11-bit (tested), so
    // neither protection nor the frame can fail (protect_word checks the
    // length in debug builds).
    let word = e2e::protect_word(spec.data_id, counter, word, spec.len as usize);
    CanFrame::from_parts(spec.id, spec.len, word.to_le_bytes())
}

/// [`Message::decode`] of a frame whose id is `spec`'s.
#[inline(always)]
fn unpack(spec: &MessageSpec, frame: &CanFrame) -> Result<Received, SharedError> {
    let id = spec.id;
    let data = frame.bytes();
    if data.len() != spec.len as usize {
        return Err(SharedError::MessageLength {
            id,
            expected: spec.len,
            found: data.len() as u8,
        });
    }
    let counter = e2e::check(spec.data_id, data)?;
    let word = load_word(data);
    let mut values = [0.0; MAX_SIGNALS];
    for (signal, value) in spec.signals.iter().zip(values.iter_mut()) {
        let raw = signal.extract_raw(word);
        if !signal.defines(raw) {
            return Err(SharedError::UndefinedValue {
                id,
                signal: signal.name,
                raw,
            });
        }
        *value = signal.physical(raw);
    }
    Ok(Received {
        message: Message::from_values(spec.kind, &values),
        counter,
    })
}
