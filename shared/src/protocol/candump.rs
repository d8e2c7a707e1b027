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
///
/// Formatted by hand into one buffer: `write!` with `{:02X}` per byte was
/// a third of the cost of `bound`'s bus log (the format is that of
/// `write!(out, "({}.{:06}) {interface} {:03X}#", ...)` then `{:02X}` per
/// byte, tested against it).
pub fn write_line<W: Write>(
    out: &mut W,
    time_us: u64,
    interface: &str,
    frame: &CanFrame,
) -> fmt::Result {
    const HEX: &[u8; 16] = b"0123456789ABCDEF";
    // "(" + up to 20 digits + "." + 6 digits + ") " before the interface;
    // " " + 3 hex digits + "#" + 16 hex digits after it.
    let mut head = [0u8; 30];
    let mut n = head.len();
    let mut push_back = |digit: u8| {
        n -= 1;
        head[n] = digit;
    };
    push_back(b' ');
    push_back(b')');
    let mut micros = time_us % 1_000_000;
    for _ in 0..6 {
        push_back(b'0' + (micros % 10) as u8);
        micros /= 10;
    }
    push_back(b'.');
    let mut secs = time_us / 1_000_000;
    loop {
        push_back(b'0' + (secs % 10) as u8);
        secs /= 10;
        if secs == 0 {
            break;
        }
    }
    push_back(b'(');
    let mut tail = [0u8; 21];
    let id = frame.standard_id();
    tail[0] = b' ';
    // 11-bit ids: three hex digits.
    tail[1] = HEX[usize::from(id >> 8) & 0xF];
    tail[2] = HEX[usize::from(id >> 4) & 0xF];
    tail[3] = HEX[usize::from(id) & 0xF];
    tail[4] = b'#';
    let mut m = 5;
    for b in frame.bytes() {
        tail[m] = HEX[usize::from(b >> 4)];
        tail[m + 1] = HEX[usize::from(b & 0xF)];
        m += 2;
    }
    // Both buffers hold ASCII only.
    out.write_str(core::str::from_utf8(&head[n..]).map_err(|_| fmt::Error)?)?;
    out.write_str(interface)?;
    out.write_str(core::str::from_utf8(&tail[..m]).map_err(|_| fmt::Error)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::string::String;

    #[test]
    fn hand_formatting_writes_what_write_did() {
        let mut seed = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        let (mut ours, mut theirs) = (String::new(), String::new());
        for k in 0..20_000 {
            let time_us = match k {
                0 => 0,
                1 => u64::MAX,
                2 => 999_999,
                _ => next() >> (next() % 64),
            };
            let len = (next() % 9) as usize;
            let data: std::vec::Vec<u8> = (0..len).map(|_| next() as u8).collect();
            let frame = CanFrame::standard((next() % 0x800) as u16, &data).unwrap();
            ours.clear();
            theirs.clear();
            write_line(&mut ours, time_us, "vcan0", &frame).unwrap();
            write!(
                theirs,
                "({}.{:06}) vcan0 {:03X}#",
                time_us / 1_000_000,
                time_us % 1_000_000,
                frame.standard_id()
            )
            .unwrap();
            for b in frame.bytes() {
                write!(theirs, "{b:02X}").unwrap();
            }
            assert_eq!(ours, theirs);
        }
    }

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
