//! The crate's one error type.

/// Errors of the shared crate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum SharedError {
    /// A controller index outside `0..CONTROLLERS.len()`.
    #[error("unknown controller index {0} (there are 8: 0..=7)")]
    UnknownController(u8),
    /// A controller name that is not one of [`crate::CONTROLLERS`].
    #[error(
        "unknown controller name (expected one of u1, rl+5, rl-5, fl+5, fl-5, f+2, f-2, fl+10)"
    )]
    UnknownControllerName,
    /// A mesh table shorter than its fixed parts.
    #[error("mesh table truncated")]
    TableTruncated,
    /// Not a canid mesh table (wrong magic bytes).
    #[error("not a canid mesh table (bad magic)")]
    TableBadMagic,
    /// A mesh table of a format version this build does not read.
    #[error("mesh table format version {found}, this build reads version {supported}")]
    TableVersion {
        /// The version found.
        found: u16,
        /// The version this build reads.
        supported: u16,
    },
    /// The table header does not decode (or, writing, the contents do not
    /// match it).
    #[error("mesh table header corrupt")]
    TableHeader,
    /// The table header decodes but describes an impossible table (a
    /// sigma that is not positive, a d_thr or mu_dx that is not a positive
    /// number, a controller count naming no controller set, an unknown failure
    /// code): the reason.
    #[error("mesh table inconsistent: {0}")]
    TableInconsistent(&'static str),
    /// The table's length does not match its header.
    #[error("mesh table length {found} bytes, header implies {expected}")]
    TableLength {
        /// Bytes the header implies.
        expected: usize,
        /// Bytes present.
        found: usize,
    },
    /// The table's CRC-32 does not match its contents.
    #[error("mesh table checksum mismatch: stored {stored:#010x}, computed {computed:#010x}")]
    TableChecksum {
        /// CRC stored in the table.
        stored: u32,
        /// CRC of the contents.
        computed: u32,
    },
    /// A value does not fit the table's fixed-point encoding.
    #[error("a value does not fit the mesh table's fixed-point encoding")]
    TableValueRange,
    /// A transition points at a node that does not exist.
    #[error("a mesh transition points at a node that does not exist")]
    TableSuccessor,
    /// A CAN frame of a length E2E protection does not cover (2..=8 bytes).
    #[error("CAN frame of {0} bytes: E2E protection needs 2 to 8")]
    FrameLength(u8),
    /// A CAN frame whose E2E CRC does not match.
    #[error("CAN frame CRC mismatch: stored {stored:#04x}, computed {computed:#04x}")]
    FrameCrc {
        /// CRC in the frame.
        stored: u8,
        /// CRC of its contents.
        computed: u8,
    },
    /// A CAN id the protocol does not define.
    #[error("CAN id {0:#05x} is not a canid message")]
    UnknownMessage(u16),
    /// A frame whose code signal (the MotorCommand's controller index, ...)
    /// holds a value the protocol does not define.
    #[error("CAN id {id:#05x}: {signal} = {raw} is not a defined value")]
    UndefinedValue {
        /// The CAN id.
        id: u16,
        /// The signal.
        signal: &'static str,
        /// The raw value received.
        raw: i32,
    },
    /// A line that is not a `candump -l` log line, and why.
    #[error("not a candump -l line (`(SECONDS.MICROS) IFACE ID#DATA`): {0}")]
    CandumpLine(&'static str),
    /// A frame of a defined message with the wrong number of bytes.
    #[error("CAN id {id:#05x}: {found} data bytes, the message has {expected}")]
    MessageLength {
        /// The CAN id.
        id: u16,
        /// Bytes the message has.
        expected: u8,
        /// Bytes received.
        found: u8,
    },
}
