//! Fuzz harnesses: each takes arbitrary bytes, drives one decoder with
//! them and checks what must hold whatever the input (no panic, and the
//! invariants below); a broken invariant panics, which is what a fuzzer
//! reports. The same functions run
//!
//! * briefly in the test suite, from seeded pseudo-random inputs and the
//!   committed corpus (`tests/seeded.rs`, `corpus/`), and
//! * for as long as one likes under cargo-fuzz (`fuzz/libfuzzer`, nightly):
//!   `cargo +nightly fuzz run codec --fuzz-dir fuzz/libfuzzer fuzz/corpus/codec`.
//!
//! Harnesses:
//! * [`codec`]: frames through `Message::decode`, a re-encode, and a
//!   receiving [`Inbox`](canid_shared::protocol::Inbox).
//! * [`firmware_node`]: frames and timer ticks into a
//!   [`FirmwareNode`](canid_firmware::FirmwareNode); every command it sends
//!   must decode, be finite, within the actuators' range, and zero in the
//!   safe state.
//! * [`table`]: `MeshTable::parse` of the bytes, with their CRC made valid
//!   (else nothing gets past the checksum), then reads and a plan.
//! * [`replay_log`]: a `candump -l` log made of the bytes (random stamps
//!   with jumps forward and back, ids and lengths) through the firmware's
//!   replay on either clock: refused stamps exactly where they must be,
//!   the work of a line bounded, the counters consistent.

// A harness reports a broken invariant by panicking: that is what a fuzzer
// (and a test) catches.
#![allow(clippy::panic)]

pub mod input;

mod codec;
mod node;
mod replay_log;
mod table;

pub use codec::codec;
pub use node::{firmware_node, NodeRun};
pub use replay_log::{replay_log, ReplayRun};
pub use table::table;
