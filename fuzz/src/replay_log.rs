//! A bus log replayed through the firmware, as `canid-host-sim replay` and
//! the emulated Cortex-M replay one.

use crate::input::Bytes;
use canid_firmware::bus::FALLBACK_TICK_US;
use canid_firmware::replay::{
    sent_by_firmware, Produced, Replay, ReplayClock, StampErrorKind, MAX_STAMP_GAP_US,
};
use canid_firmware::{Firmware, FirmwareConfig, FirmwareNode};
use canid_shared::protocol::candump::{parse_line, write_line};
use canid_shared::protocol::CONTROL_PERIOD_US;
use canid_shared::ControllerId;

/// The latest stamp a `candump -l` line is read with: 12 digits of
/// seconds (`parse_line` refuses more; `write_line` writes any u64).
const LAST_READABLE_US: u64 = 999_999_999_999_999_999;

/// The next stamp after `t`, as the next byte (and, for an absolute
/// stamp, the eight after it) says: mostly small steps (0 to 1.91 ms, as a
/// live bus has), sometimes a jump forward by 2^k µs (1 µs to 4.5 years,
/// across the log clock's bound), back by 2^k ms, or any readable stamp.
fn next_stamp(input: &mut Bytes<'_>, t: u64) -> Option<u64> {
    let b = input.byte()?;
    let t = Some(match b {
        0..=191 => t.saturating_add(u64::from(b) * 10),
        192..=239 => t.saturating_add(1 << (b - 192)),
        240..=251 => t.saturating_sub(1000 << (b - 240)),
        _ => {
            let mut v = 0u64;
            for _ in 0..8 {
                v = v << 8 | u64::from(input.byte()?);
            }
            v
        }
    });
    t.map(|t| t.min(LAST_READABLE_US))
}

/// Builds a `candump -l` log from the bytes (a clock byte, then a stamp
/// and a frame per line: any id, length and data, raw or with a valid
/// CRC) and replays it line by line through a firmware node started as
/// every host run starts it, on the clock the first byte picks. Checks,
/// whatever the log:
///
/// * every written line reads back as the same stamp and frame;
/// * a stamp is refused only on the log clock, only when it is earlier
///   than the line before's or more than [`MAX_STAMP_GAP_US`] after the
///   last frame given to the node, and every such stamp is refused (the
///   replay then stops, as the host's);
/// * one line runs at most one tick on the lockstep clock, and on the log
///   clock at most the timer's ticks in the silence it ends, plus two;
/// * the node sends only firmware frames, and the counters agree (lines
///   = frames fed + firmware frames, matched <= logged, identical means
///   every logged frame matched).
pub fn replay_log(data: &[u8]) -> ReplayRun {
    let mut input = Bytes(data);
    let clock = match input.byte() {
        Some(b) if b & 1 == 1 => ReplayClock::Log,
        _ => ReplayClock::Lockstep,
    };
    let mut firmware = Firmware::new(&FirmwareConfig::default());
    firmware.start_at_apex(ControllerId::PRIMARY);
    let mut replay = Replay::new(FirmwareNode::new(firmware), clock);
    let mut run = ReplayRun::default();
    let mut last: Option<u64> = None;
    // The stamp of the last frame given to the node (the first line's
    // before any): what the log clock's silence is measured from.
    let mut last_fed: Option<u64> = None;
    let mut t = 0u64;
    let mut text = String::new();
    let mut number = 0u32;
    while let Some(stamp) = next_stamp(&mut input, t) {
        let Some(frame) = input.any_frame() else {
            break;
        };
        t = stamp;
        text.clear();
        if write_line(&mut text, t, "can0", &frame).is_err() {
            panic!("a line that does not format: {t} {frame:?}");
        }
        let line = match parse_line(&text) {
            Ok(l) => l,
            Err(e) => panic!("'{text}' does not read back: {e}"),
        };
        assert_eq!((line.time_us, line.frame), (t, frame), "{text}");
        number += 1;
        let expected = match (clock, last, last_fed) {
            (ReplayClock::Log, Some(p), _) if t < p => Some(StampErrorKind::Backward),
            (ReplayClock::Log, _, Some(f)) if t - f > MAX_STAMP_GAP_US => {
                Some(StampErrorKind::Jump)
            }
            _ => None,
        };
        let fed = !sent_by_firmware(&frame);
        let mut sent = 0u32;
        let result = replay.line(number, &line, &mut |p: &Produced| {
            assert!(sent_by_firmware(&p.frame), "the node sent {:?}", p.frame);
            sent += 1;
        });
        match result {
            Ok(ticks) => {
                assert_eq!(expected, None, "line {number} ({text}) was not refused");
                let gap = last_fed.map_or(0, |f| t.saturating_sub(f));
                let most = match clock {
                    ReplayClock::Lockstep => 1,
                    ReplayClock::Log => {
                        gap / u64::from(CONTROL_PERIOD_US) + FALLBACK_TICK_US / 1000 + 2
                    }
                };
                assert!(
                    u64::from(ticks) <= most,
                    "line {number}: {ticks} ticks, gap {gap} us"
                );
                run.ticks += u64::from(ticks);
                run.sent += u64::from(sent);
            }
            Err(e) => {
                assert_eq!(Some(e.kind), expected, "line {number} ({text}): {e}");
                let against = match e.kind {
                    StampErrorKind::Backward => last,
                    StampErrorKind::Jump => last_fed,
                };
                assert_eq!((e.time_us, Some(e.previous_us)), (t, against), "{e}");
                run.refused = 1;
                break;
            }
        }
        last = Some(t);
        if fed || last_fed.is_none() {
            last_fed = Some(t);
        }
    }
    let s = replay.finish();
    assert_eq!(s.lines, s.fed + s.logged, "{s:?}");
    assert!(s.matched <= s.logged, "{s:?}");
    if s.identical() {
        assert_eq!(s.matched, s.logged, "{s:?}");
    }
    assert_eq!(u64::from(s.produced), run.sent, "{s:?}");
    run.lines = s.lines;
    run.matched = s.matched;
    run
}

/// What one harness run did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ReplayRun {
    /// Lines replayed.
    pub lines: u32,
    /// 1 when a stamp was refused (the replay stopped there).
    pub refused: u32,
    /// Control ticks the node ran.
    pub ticks: u64,
    /// Frames the node sent.
    pub sent: u64,
    /// Firmware frames of the log the replay sent, in order.
    pub matched: u32,
}
