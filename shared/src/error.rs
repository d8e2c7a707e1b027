//! The crate's one error type.

use core::fmt;

/// Errors of the shared crate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum SharedError {
    /// A controller index outside `0..CONTROLLERS.len()`.
    UnknownController(u8),
    /// A controller name that is not one of [`crate::CONTROLLERS`].
    UnknownControllerName,
    /// A mesh table shorter than its fixed parts.
    TableTruncated,
    /// Not a canid mesh table (wrong magic bytes).
    TableBadMagic,
    /// A mesh table of a format version this build does not read.
    TableVersion {
        /// The version found.
        found: u16,
        /// The version this build reads.
        supported: u16,
    },
    /// The table header does not decode (or, writing, the contents do not
    /// match it).
    TableHeader,
    /// The table header decodes but describes an impossible table (a
    /// sigma that is not positive, a d_thr or mu_dx that is not a positive
    /// number, a controller count naming no controller set, an unknown failure
    /// code): the reason.
    TableInconsistent(&'static str),
    /// The table's length does not match its header.
    TableLength {
        /// Bytes the header implies.
        expected: usize,
        /// Bytes present.
        found: usize,
    },
    /// The table's CRC-32 does not match its contents.
    TableChecksum {
        /// CRC stored in the table.
        stored: u32,
        /// CRC of the contents.
        computed: u32,
    },
    /// A value does not fit the table's fixed-point encoding.
    TableValueRange,
    /// A transition points at a node that does not exist.
    TableSuccessor,
    /// A CAN frame of a length E2E protection does not cover (2..=8 bytes).
    FrameLength(u8),
    /// A CAN frame whose E2E CRC does not match.
    FrameCrc {
        /// CRC in the frame.
        stored: u8,
        /// CRC of its contents.
        computed: u8,
    },
    /// A CAN id the protocol does not define.
    UnknownMessage(u16),
    /// A frame whose code signal (the MotorCommand's controller index, ...)
    /// holds a value the protocol does not define.
    UndefinedValue {
        /// The CAN id.
        id: u16,
        /// The signal.
        signal: &'static str,
        /// The raw value received.
        raw: i32,
    },
    /// A line that is not a `candump -l` log line, and why.
    CandumpLine(&'static str),
    /// A frame of a defined message with the wrong number of bytes.
    MessageLength {
        /// The CAN id.
        id: u16,
        /// Bytes the message has.
        expected: u8,
        /// Bytes received.
        found: u8,
    },
}

impl fmt::Display for SharedError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SharedError::UnknownController(i) => {
                write!(f, "unknown controller index {i} (there are 8: 0..=7)")
            }
            SharedError::UnknownControllerName => write!(
                f,
                "unknown controller name (expected one of u1, rl+5, rl-5, fl+5, fl-5, f+2, f-2, fl+10)"
            ),
            SharedError::TableTruncated => write!(f, "mesh table truncated"),
            SharedError::TableBadMagic => write!(f, "not a canid mesh table (bad magic)"),
            SharedError::TableVersion { found, supported } => write!(
                f,
                "mesh table format version {found}, this build reads version {supported}"
            ),
            SharedError::TableHeader => write!(f, "mesh table header corrupt"),
            SharedError::TableInconsistent(why) => {
                write!(f, "mesh table inconsistent: {why}")
            }
            SharedError::TableLength { expected, found } => write!(
                f,
                "mesh table length {found} bytes, header implies {expected}"
            ),
            SharedError::TableChecksum { stored, computed } => write!(
                f,
                "mesh table checksum mismatch: stored {stored:#010x}, computed {computed:#010x}"
            ),
            SharedError::TableValueRange => {
                write!(
                    f,
                    "a value does not fit the mesh table's fixed-point encoding"
                )
            }
            SharedError::TableSuccessor => {
                write!(f, "a mesh transition points at a node that does not exist")
            }
            SharedError::FrameLength(n) => {
                write!(f, "CAN frame of {n} bytes: E2E protection needs 2 to 8")
            }
            SharedError::FrameCrc { stored, computed } => write!(
                f,
                "CAN frame CRC mismatch: stored {stored:#04x}, computed {computed:#04x}"
            ),
            SharedError::UnknownMessage(id) => {
                write!(f, "CAN id {id:#05x} is not a canid message")
            }
            SharedError::UndefinedValue { id, signal, raw } => write!(
                f,
                "CAN id {id:#05x}: {signal} = {raw} is not a defined value"
            ),
            SharedError::CandumpLine(why) => {
                write!(
                    f,
                    "not a candump -l line (`(SECONDS.MICROS) IFACE ID#DATA`): {why}"
                )
            }
            SharedError::MessageLength {
                id,
                expected,
                found,
            } => write!(
                f,
                "CAN id {id:#05x}: {found} data bytes, the message has {expected}"
            ),
        }
    }
}

#[cfg(any(test, feature = "std"))]
impl std::error::Error for SharedError {}
