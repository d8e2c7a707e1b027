//! A recorded bus replayed through the firmware node: every logged frame
//! the firmware did not send goes to [`FirmwareNode::handle_frame`] on the
//! node's own clock, the frames the node transmits are collected, and they
//! are compared in order with the frames the firmware sent in the log (the
//! first difference is kept). The same code runs on a host (`canid-host-sim
//! replay`) and on the emulated Cortex-M (`canid-firmware-replay`).
//!
//! # Clocks
//! A lockstep run (`bound` in-process or over CAN with `--timing
//! lockstep`) clocks the firmware by the sensor cycles it served
//! ([`FirmwareNode::lockstep_time_us`]), whatever the log's stamps say:
//! [`ReplayClock::Lockstep`] replays it exactly. A run on the simulated
//! clock (`bound --fault`) or in real time clocks it by time;
//! [`ReplayClock::Log`] takes the log's stamps as the node's clock and runs
//! the fallback timer's ticks that come due between frames. That is exact
//! for the simulated clock; for a real-time capture the stamps are the
//! capture's, not the firmware's, so watchdog decisions near a bound may
//! differ. On that clock the stamps must not go back, nor come more than
//! [`MAX_STAMP_GAP_US`] after the last frame the node was given: the
//! timer's ticks through a silence are work (and frames) in proportion to
//! its length, so a line stamped years ahead would run for ever. (The
//! firmware's own frames in the log are compared, not given to the node,
//! and run no ticks: many of them 59 s apart would otherwise add up to a
//! silence of any length.) Such a line is refused ([`StampError`]) before
//! the node sees it.

use crate::bus::{FirmwareNode, Trigger};
use crate::navigator::ApexPlanner;
use canid_shared::protocol::candump::LogLine;
use canid_shared::protocol::{CanFrame, MessageKind, Node};
use canid_shared::CommandFrame;
use embedded_can::nb::Can;
use heapless::{Deque, Vec};

/// The node's clock in a replay.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReplayClock {
    /// One control period per sensor cycle served (lockstep runs).
    Lockstep,
    /// The log's time stamps, with the fallback timer's ticks between frames.
    Log,
}

/// The longest silence, µs, a log replayed on the log clock may have: from
/// the last frame given to the node to the next line, 60 s, 60 000
/// fallback-timer ticks (a few milliseconds of replay and about 2.5 MB of
/// commands). A live firmware sends a MotorCommand
/// every control period, so a log of one has no gap longer than a few
/// periods; a minute without a frame is a capture that was stopped, or a
/// stamp that is wrong.
pub const MAX_STAMP_GAP_US: u64 = 60_000_000;

/// What is wrong with a line's stamp on the log clock.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StampErrorKind {
    /// Earlier than the line before: the firmware's clock cannot go back.
    Backward,
    /// More than [`MAX_STAMP_GAP_US`] after the last frame given to the
    /// node (the log's first line before any).
    Jump,
}

/// A line refused on the log clock: its stamp and the one it was checked
/// against (the line before's for [`StampErrorKind::Backward`], the last
/// frame given to the node's for [`StampErrorKind::Jump`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StampError {
    /// What is wrong.
    pub kind: StampErrorKind,
    /// The stamp it was checked against, µs.
    pub previous_us: u64,
    /// This line's stamp, µs.
    pub time_us: u64,
}

/// Seconds with six decimals, as a candump stamp.
struct Stamp(u64);

impl core::fmt::Display for Stamp {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{}.{:06} s", self.0 / 1_000_000, self.0 % 1_000_000)
    }
}

impl core::fmt::Display for StampError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let (now, before) = (Stamp(self.time_us), Stamp(self.previous_us));
        match self.kind {
            StampErrorKind::Backward => write!(
                f,
                "stamp {now} is earlier than the line before's ({before}): the log clock cannot go back"
            ),
            StampErrorKind::Jump => write!(
                f,
                "stamp {now} is {} after the last frame given to the firmware ({before}): more than the log clock's bound of {} s of silence",
                Stamp(self.time_us - self.previous_us),
                MAX_STAMP_GAP_US / 1_000_000
            ),
        }
    }
}

/// True for the ids of the messages the firmware sends (its commands in a
/// log); every other frame on the bus is one the firmware receives.
pub fn sent_by_firmware(frame: &CanFrame) -> bool {
    MessageKind::from_id(frame.standard_id()).is_some_and(|k| k.spec().sender == Node::Firmware)
}

/// Frames one control tick can transmit, and more.
const CAPTURE_FRAMES: usize = 8;

/// Produced frames waiting for the log's frame to be compared with.
const PENDING_FRAMES: usize = 32;

/// The bus the replayed node transmits on: it keeps the frames.
#[derive(Debug, Default)]
struct Capture {
    frames: Vec<CanFrame, CAPTURE_FRAMES>,
}

impl Can for Capture {
    type Frame = CanFrame;
    type Error = core::convert::Infallible;

    fn transmit(&mut self, frame: &CanFrame) -> nb::Result<Option<CanFrame>, Self::Error> {
        // Full: the node retries a bounded number of times and counts it.
        self.frames
            .push(*frame)
            .map(|_| None)
            .map_err(|_| nb::Error::WouldBlock)
    }

    fn receive(&mut self) -> nb::Result<CanFrame, Self::Error> {
        Err(nb::Error::WouldBlock)
    }
}

/// A frame the replayed firmware sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Produced {
    /// The time of the log frame whose tick sent it, µs (log stamps).
    pub time_us: u64,
    /// The frame.
    pub frame: CanFrame,
}

/// The first place where the replay and the log part.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Difference {
    /// Which firmware frame, counted from 0 in the log's order.
    pub index: u32,
    /// The log's line number (from 1) of the frame the log has there, if any.
    pub log_line: Option<u32>,
    /// What the log has there (`None`: the log ended first).
    pub expected: Option<Produced>,
    /// What the replay sent there (`None`: it sent nothing more).
    pub produced: Option<Produced>,
}

/// What a replay did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ReplaySummary {
    /// Log lines read.
    pub lines: u32,
    /// Frames given to the node.
    pub fed: u32,
    /// Control ticks the node ran.
    pub ticks: u32,
    /// Frames the node sent.
    pub produced: u32,
    /// Firmware frames in the log.
    pub logged: u32,
    /// Firmware frames compared equal, in order, before any difference.
    pub matched: u32,
    /// FNV-1a (64 bit) of every tick's command as computed, before the
    /// codec: the five f32 bit patterns in order (or one 0xFF byte for a
    /// tick without a command). Equal digests on two machines mean the
    /// same f32 arithmetic, bit for bit.
    pub command_digest: u64,
    /// The first difference, if any.
    pub first_difference: Option<Difference>,
}

impl ReplaySummary {
    /// True when the replay sent exactly the firmware frames of the log.
    pub fn identical(&self) -> bool {
        self.first_difference.is_none()
    }
}

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
const FNV_PRIME: u64 = 0x0000_0100_0000_01b3;

fn fnv(mut h: u64, bytes: &[u8]) -> u64 {
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(FNV_PRIME);
    }
    h
}

/// The firmware node replaying a log, line by line.
#[derive(Debug)]
pub struct Replay<P> {
    /// The node being replayed.
    pub node: FirmwareNode<P>,
    clock: ReplayClock,
    capture: Capture,
    pending: Deque<Produced, PENDING_FRAMES>,
    summary: ReplaySummary,
    /// The last line's stamp (log clock).
    last_stamp_us: Option<u64>,
    /// The stamp of the last frame given to the node, or the first line's
    /// before any (log clock).
    last_fed_us: Option<u64>,
}

impl<P: ApexPlanner> Replay<P> {
    /// A replay through `node` on `clock`.
    pub fn new(node: FirmwareNode<P>, clock: ReplayClock) -> Self {
        Replay {
            node,
            clock,
            capture: Capture::default(),
            pending: Deque::new(),
            summary: ReplaySummary {
                command_digest: FNV_OFFSET,
                ..ReplaySummary::default()
            },
            last_stamp_us: None,
            last_fed_us: None,
        }
    }

    /// The counters so far.
    pub fn summary(&self) -> ReplaySummary {
        self.summary
    }

    fn differ(&mut self, d: Difference) {
        if self.summary.first_difference.is_none() {
            self.summary.first_difference = Some(d);
        }
    }

    /// After a tick: its command into the digest, its frames out.
    fn ticked(&mut self, time_us: u64, sink: &mut impl FnMut(&Produced)) {
        self.summary.ticks = self.summary.ticks.saturating_add(1);
        let h = self.summary.command_digest;
        self.summary.command_digest = match self.node.last_command() {
            Some(CommandFrame {
                rear_hip_torque,
                front_hip_torque,
                spine_torque,
                rear_leg_target,
                front_leg_target,
            }) => [
                rear_hip_torque,
                front_hip_torque,
                spine_torque,
                rear_leg_target,
                front_leg_target,
            ]
            .iter()
            .fold(h, |h, v| fnv(h, &v.to_bits().to_le_bytes())),
            None => fnv(h, &[0xFF]),
        };
        for frame in core::mem::take(&mut self.capture.frames) {
            let p = Produced { time_us, frame };
            self.summary.produced = self.summary.produced.saturating_add(1);
            sink(&p);
            if self.pending.push_back(p).is_err() {
                // More frames than the log has shown in a long while.
                let index = self.summary.logged;
                self.differ(Difference {
                    index,
                    log_line: None,
                    expected: None,
                    produced: Some(p),
                });
            }
        }
    }

    /// One log line (its number counted from 1): a firmware frame is
    /// compared with the next one the replay sent; any other frame goes to
    /// the node, and `sink` sees every frame the node sends. Returns the
    /// ticks the line ran. On the log clock a stamp earlier than the line
    /// before's, or more than [`MAX_STAMP_GAP_US`] after the last frame
    /// given to the node, is refused and the line is not replayed (the
    /// lockstep clock takes no stamps).
    pub fn line(
        &mut self,
        number: u32,
        line: &LogLine<'_>,
        sink: &mut impl FnMut(&Produced),
    ) -> Result<u32, StampError> {
        if self.clock == ReplayClock::Log {
            let t = line.time_us;
            let refused = |kind, previous_us| StampError {
                kind,
                previous_us,
                time_us: t,
            };
            match (self.last_stamp_us, self.last_fed_us) {
                (Some(p), _) if t < p => return Err(refused(StampErrorKind::Backward, p)),
                (_, Some(f)) if t.saturating_sub(f) > MAX_STAMP_GAP_US => {
                    return Err(refused(StampErrorKind::Jump, f))
                }
                _ => {}
            }
            self.last_stamp_us = Some(t);
            if self.last_fed_us.is_none() || !Self::compared(line) {
                self.last_fed_us = Some(t);
            }
        }
        Ok(self.replay_line(number, line, sink))
    }

    /// True for a line of the firmware's own: compared, not given to the
    /// node.
    fn compared(line: &LogLine<'_>) -> bool {
        line.classic && sent_by_firmware(&line.frame)
    }

    fn replay_line(
        &mut self,
        number: u32,
        line: &LogLine<'_>,
        sink: &mut impl FnMut(&Produced),
    ) -> u32 {
        self.summary.lines = self.summary.lines.saturating_add(1);
        if Self::compared(line) {
            let expected = Produced {
                time_us: line.time_us,
                frame: line.frame,
            };
            let index = self.summary.logged;
            self.summary.logged = self.summary.logged.saturating_add(1);
            let produced = self.pending.pop_front();
            if produced.map(|p| p.frame) == Some(line.frame) {
                if self.summary.first_difference.is_none() {
                    self.summary.matched = self.summary.matched.saturating_add(1);
                }
            } else {
                self.differ(Difference {
                    index,
                    log_line: Some(number),
                    expected: Some(expected),
                    produced,
                });
            }
            return 0;
        }
        self.summary.fed = self.summary.fed.saturating_add(1);
        let mut ticks = 0;
        let now = match self.clock {
            ReplayClock::Lockstep => self.node.lockstep_time_us(),
            ReplayClock::Log => {
                // Timer ticks that came due while the bus was quiet run
                // first, at their own times (as the simulated clock does).
                while self.node.cycles() > 0 {
                    match self.node.timer_due_at() {
                        Some(due) if due <= line.time_us => {
                            self.node
                                .control_tick(Trigger::Timer, due, &mut self.capture);
                            self.ticked(line.time_us, sink);
                            ticks += 1;
                        }
                        _ => break,
                    }
                }
                line.time_us
            }
        };
        if self
            .node
            .handle_frame(&line.frame, now, &mut self.capture)
            .is_some()
        {
            self.ticked(line.time_us, sink);
            ticks += 1;
        }
        ticks
    }

    /// The summary at the end of the log: frames the replay sent that the
    /// log does not have are a difference too (the node stays readable).
    pub fn finish(&mut self) -> ReplaySummary {
        if let Some(p) = self.pending.pop_front() {
            let index = self.summary.logged;
            self.differ(Difference {
                index,
                log_line: None,
                expected: None,
                produced: Some(p),
            });
        }
        self.summary
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Firmware, FirmwareConfig};
    use canid_shared::protocol::candump::parse_line;
    use canid_shared::protocol::{HipEncoder, Imu, LegSensors, Message, StateEstimate};
    use std::string::String;
    use std::vec::Vec as StdVec;

    /// A lockstep log of `cycles` sensor cycles with the firmware's answers,
    /// made by a node as `bound` makes one.
    fn recorded(cycles: u8) -> StdVec<String> {
        let mut node = FirmwareNode::new(Firmware::new(&FirmwareConfig::default()));
        let mut lines = StdVec::new();
        for k in 0..cycles {
            let t = u64::from(k) * 1000;
            let frames: StdVec<CanFrame> = [
                Message::StateEstimate(StateEstimate {
                    hip_height: 0.3,
                    hip_velocity_x: 2.0,
                    hip_velocity_y: -0.1,
                }),
                Message::RearHipEncoder(HipEncoder {
                    angle: -1.0,
                    rate: 0.1 * f32::from(k),
                }),
                Message::FrontHipEncoder(HipEncoder {
                    angle: -1.2,
                    rate: 0.0,
                }),
                Message::LegSensors(LegSensors {
                    rear_length: 0.3,
                    front_length: 0.3,
                    ..LegSensors::default()
                }),
                Message::Imu(Imu::default()),
            ]
            .iter()
            .map(|m| m.encode(k & 0x0F))
            .collect();
            let mut capture = Capture::default();
            for f in &frames {
                node.handle_frame(f, node.lockstep_time_us(), &mut capture);
            }
            for f in frames.iter().chain(capture.frames.iter()) {
                let mut s = String::new();
                canid_shared::protocol::candump::write_line(&mut s, t, "loopback", f).unwrap();
                lines.push(s);
            }
        }
        lines
    }

    /// Replays `lines` on the log clock, the stamp of line index `at`
    /// replaced by `time_us`: the error and the line it came at, if any.
    fn replay_log_clock(lines: &[String], at: usize, time_us: u64) -> Option<(u32, StampError)> {
        let mut r = Replay::new(
            FirmwareNode::new(Firmware::new(&FirmwareConfig::default())),
            ReplayClock::Log,
        );
        for (i, l) in lines.iter().enumerate() {
            let mut line = parse_line(l).unwrap();
            if i == at {
                line.time_us = time_us;
            }
            if let Err(e) = r.line(i as u32 + 1, &line, &mut |_| {}) {
                return Some((i as u32 + 1, e));
            }
        }
        None
    }

    #[test]
    fn a_jump_or_a_backward_stamp_is_refused_under_the_log_clock() {
        let lines = recorded(20);
        let at = 50;
        let t = parse_line(&lines[at]).unwrap().time_us;
        assert_eq!(replay_log_clock(&lines, at, t), None);
        // Forward within the bound: replayed (the later lines are then
        // earlier than it).
        let (line, e) = replay_log_clock(&lines, at, t + MAX_STAMP_GAP_US).unwrap();
        assert_eq!((line, e.previous_us), (at as u32 + 2, t + MAX_STAMP_GAP_US));
        assert_eq!(e.kind, StampErrorKind::Backward);
        // Beyond it, at the line itself, before any tick ran for it.
        let (line, e) = replay_log_clock(&lines, at, t + MAX_STAMP_GAP_US + 1).unwrap();
        assert_eq!((line, e.kind), (at as u32 + 1, StampErrorKind::Jump));
        let (line, e) = replay_log_clock(&lines, at, u64::MAX).unwrap();
        assert_eq!((line, e.kind), (at as u32 + 1, StampErrorKind::Jump));
        let (line, e) = replay_log_clock(&lines, at, 0).unwrap();
        assert_eq!((line, e.kind), (at as u32 + 1, StampErrorKind::Backward));
        assert!(std::format!("{e}").contains("earlier"), "{e}");
        // The firmware's own frames give the node nothing: ten of them 40 s
        // apart are a silence of 400 s, refused at the one past 60 s.
        let mut r = Replay::new(
            FirmwareNode::new(Firmware::new(&FirmwareConfig::default())),
            ReplayClock::Log,
        );
        let mut refused = None;
        for (i, l) in lines.iter().take(40).enumerate() {
            r.line(i as u32 + 1, &parse_line(l).unwrap(), &mut |_| {})
                .unwrap();
        }
        let last = parse_line(&lines[39]).unwrap().time_us;
        let command =
            Message::MotorCommand(canid_shared::protocol::MotorCommand::default()).encode(0);
        let mut text = String::new();
        canid_shared::protocol::candump::write_line(&mut text, 0, "loopback", &command).unwrap();
        for k in 1..=10u64 {
            let mut line = parse_line(&text).unwrap();
            line.time_us = last + k * 40_000_000;
            if let Err(e) = r.line(40 + k as u32, &line, &mut |_| {}) {
                refused = Some((k, e.kind));
                break;
            }
        }
        assert_eq!(refused, Some((2, StampErrorKind::Jump)));
    }

    fn replay(lines: &[String]) -> (ReplaySummary, usize) {
        let mut r = Replay::new(
            FirmwareNode::new(Firmware::new(&FirmwareConfig::default())),
            ReplayClock::Lockstep,
        );
        let mut produced = 0;
        for (i, l) in lines.iter().enumerate() {
            r.line(i as u32 + 1, &parse_line(l).unwrap(), &mut |_| {
                produced += 1
            })
            .unwrap();
        }
        (r.finish(), produced)
    }

    #[test]
    fn a_log_replays_to_the_same_frames_and_a_changed_command_is_named() {
        let lines = recorded(20);
        let (s, produced) = replay(&lines);
        assert!(s.identical(), "{s:?}");
        assert_eq!((s.ticks, s.produced as usize), (20, produced));
        assert_eq!(s.logged, s.matched);
        assert!(s.logged >= 20);
        // Change one command byte in the log: that frame is named.
        let mut edited = lines.clone();
        let (i, line) = edited
            .iter_mut()
            .enumerate()
            .filter(|(_, l)| l.contains(&format!(" {:03X}#", MessageKind::MotorCommand.spec().id)))
            .nth(7)
            .unwrap();
        let last = line.pop().unwrap();
        line.push(if last == '0' { '1' } else { '0' });
        let (s, _) = replay(&edited);
        let d = s.first_difference.unwrap();
        assert_eq!(d.log_line, Some(i as u32 + 1));
        assert!(d.expected.is_some() && d.produced.is_some());
        // A log cut before its last command: the replay's extra frame.
        let (s, _) = replay(&lines[..lines.len() - 1]);
        let d = s.first_difference.unwrap();
        assert_eq!((d.log_line, d.expected), (None, None));
    }
}
