//! The `candump -l` log line: `(SECONDS.MICROS) IFACE ID#DATA`, as
//! `bound` writes its `bus.log` (stamped with simulated time) and as
//! `candump -l` captures a real bus (stamped with the wall clock).
//!
//! Reading takes every frame a SocketCAN receiver would hand on: classic
//! data frames with an 11-bit id as [`CanFrame`]s, and extended-id, remote,
//! CAN FD and error frames as [`CanFrame::FOREIGN`], the frame a transport
//! passes for them so the receiver counts them.

use super::CanFrame;
use crate::SharedError;
use core::fmt::{self, Write};

/// One line of a `candump -l` log.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LogLine<'a> {
    /// The time stamp, µs.
    pub time_us: u64,
    /// The interface name.
    pub interface: &'a str,
    /// The frame ([`CanFrame::FOREIGN`] for a frame canid never sends).
    pub frame: CanFrame,
    /// False when the line held an extended-id, remote, FD or error frame.
    pub classic: bool,
}

fn hex(s: &str, why: &'static str) -> Result<u32, SharedError> {
    if s.is_empty() || s.len() > 8 || !s.bytes().all(|b| b.is_ascii_hexdigit()) {
        return Err(SharedError::CandumpLine(why));
    }
    u32::from_str_radix(s, 16).map_err(|_| SharedError::CandumpLine(why))
}

fn time_us(stamp: &str) -> Result<u64, SharedError> {
    let bad = SharedError::CandumpLine("time stamp");
    let inner = stamp
        .strip_prefix('(')
        .and_then(|s| s.strip_suffix(')'))
        .ok_or(bad)?;
    let (secs, micros) = inner.split_once('.').ok_or(bad)?;
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    if !digits(secs) || micros.len() != 6 || !digits(micros) || secs.len() > 12 {
        return Err(bad);
    }
    let secs: u64 = secs.parse().map_err(|_| bad)?;
    let micros: u64 = micros.parse().map_err(|_| bad)?;
    Ok(secs * 1_000_000 + micros)
}

/// Reads one log line (without its line end).
pub fn parse_line(line: &str) -> Result<LogLine<'_>, SharedError> {
    let mut fields = line.split_ascii_whitespace();
    let (Some(stamp), Some(interface), Some(frame), None) =
        (fields.next(), fields.next(), fields.next(), fields.next())
    else {
        return Err(SharedError::CandumpLine("expected three fields"));
    };
    let time_us = time_us(stamp)?;
    let (id, data) = frame
        .split_once('#')
        .ok_or(SharedError::CandumpLine("no '#' in the frame"))?;
    let id_value = hex(id, "CAN id")?;
    let foreign = |classic| LogLine {
        time_us,
        interface,
        frame: CanFrame::FOREIGN,
        classic,
    };
    // An 8-digit id is extended (or an error frame); `##` is CAN FD; `R`
    // a remote frame.
    if id.len() != 3 || data.starts_with('#') || data.starts_with('R') {
        if id.len() == 8 || data.starts_with('#') || data.starts_with('R') {
            // Still check that the rest of the line is a frame.
            return Ok(foreign(false));
        }
        return Err(SharedError::CandumpLine("CAN id of 3 or 8 hex digits"));
    }
    if data.len() % 2 != 0 || data.len() > 16 {
        return Err(SharedError::CandumpLine("data of 0 to 8 whole bytes"));
    }
    let mut bytes = [0u8; 8];
    for (i, b) in bytes.iter_mut().take(data.len() / 2).enumerate() {
        *b = hex(&data[2 * i..2 * i + 2], "data bytes")? as u8;
    }
    let frame = CanFrame::standard(id_value as u16, &bytes[..data.len() / 2])
        .ok_or(SharedError::CandumpLine("11-bit id above 0x7FF"))?;
    Ok(LogLine {
        time_us,
        interface,
        frame,
        classic: true,
    })
}

/// Writes one log line (without a line end).
pub fn write_line<W: Write>(
    out: &mut W,
    time_us: u64,
    interface: &str,
    frame: &CanFrame,
) -> fmt::Result {
    write!(
        out,
        "({}.{:06}) {interface} {:03X}#",
        time_us / 1_000_000,
        time_us % 1_000_000,
        frame.standard_id()
    )?;
    for b in frame.bytes() {
        write!(out, "{b:02X}")?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::string::String;

    #[test]
    fn a_written_line_reads_back_the_same() {
        let frame = CanFrame::standard(0x10A, &[0xDE, 0xAD, 0x00, 0x7F]).unwrap();
        let mut s = String::new();
        write_line(&mut s, 12_345_678, "vcan0", &frame).unwrap();
        assert_eq!(s, "(12.345678) vcan0 10A#DEAD007F");
        let l = parse_line(&s).unwrap();
        assert_eq!(
            (l.time_us, l.interface, l.frame, l.classic),
            (12_345_678, "vcan0", frame, true)
        );
        let empty = parse_line("(0.000001) can0 7FF#").unwrap();
        assert_eq!(empty.frame.bytes(), &[] as &[u8]);
    }

    #[test]
    fn other_frame_kinds_are_foreign_and_bad_lines_are_refused() {
        for line in [
            "(1.000000) vcan0 12345678#00",
            "(1.000000) vcan0 123#R",
            "(1.000000) vcan0 123##10011",
            "(1.000000) vcan0 20000080#0000000000000000",
        ] {
            let l = parse_line(line).unwrap();
            assert_eq!((l.frame, l.classic), (CanFrame::FOREIGN, false), "{line}");
        }
        for line in [
            "",
            "(1.000000) vcan0",
            "1.000000 vcan0 123#00",
            "(1.00000) vcan0 123#00",
            "(1.000000) vcan0 123#0",
            "(1.000000) vcan0 123#000102030405060708",
            "(1.000000) vcan0 1234#00",
            "(1.000000) vcan0 800#00",
            "(1.000000) vcan0 12G#00",
            "(1.000000) vcan0 123#00 extra",
        ] {
            assert!(parse_line(line).is_err(), "{line:?}");
        }
    }
}
