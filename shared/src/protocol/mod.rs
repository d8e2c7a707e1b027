//! The CAN wire protocol (SPEC section 8, `docs/can-protocol.md`): classic
//! frames with 11-bit ids, fixed-point signals, and AUTOSAR-style E2E
//! protection (CRC-8 SAE J1850 and a 4-bit rolling counter) on every frame.
//!
//! * [`messages`]: who sends which message, on which id, how often, in which bits.
//! * [`signal`]: fixed-point quantization and little-endian bit packing.
//! * [`codec`]: typed messages to and from protected [`CanFrame`]s.
//! * [`sensor`]: which message carries which sensor field.
//! * [`inbox`]: the checked receiving side with freshness.
//! * [`stream`]: one message's counter read with its period (replays).
//! * [`frame`]: the frame type, an [`embedded_can::Frame`].
//! * `dbc` (with `std`): the DBC text of the message set.
//! * [`bus_load`]: worst-case wire lengths and the bus utilisation.
//! * [`candump`]: the `candump -l` log line, read and written.

pub mod bus_load;
pub mod candump;
pub mod codec;
#[cfg(any(test, feature = "std"))]
pub mod dbc;
pub mod frame;
pub mod inbox;
pub mod messages;
pub mod sensor;
pub mod signal;
pub mod stream;

pub use codec::{
    HipEncoder, Imu, LegSensors, LegTargets, Message, MotorCommand, Received, StateEstimate,
    MAX_TORQUE, SAFE_STATE_PHASE,
};
pub use frame::{worst_case_bits, CanFrame};
pub use inbox::{Inbox, LinkStats, Refusal};
pub use messages::{MessageKind, MessageSpec, Node, Transmission, CONTROL_PERIOD_US, MESSAGES};
pub use signal::{SignalKind, SignalSpec};
