//! Link faults injected between the nodes, for testing the checks and the
//! watchdogs: a [`FaultyLink`] wraps any [`FirmwareLink`] (in-process or
//! SocketCAN) and, inside a time window, drops, delays, duplicates,
//! corrupts, replays or adds frames, or silences the bus, in one direction.
//! Several faults act together, each in its own direction and window, in
//! series in the order given (a frame the first one passes on reaches the
//! second).

use crate::link::{FirmwareLink, LinkError, TickKind};
use canid_firmware::FirmwareNode;
use canid_firmware_host::HostPlanner;
use canid_shared::protocol::{CanFrame, MessageKind, Node};
use std::collections::VecDeque;

/// What happens to the frames in the window.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultKind {
    /// The frames are not delivered.
    Drop,
    /// The frames are delivered this many µs late (in order).
    Delay(u64),
    /// Every frame is delivered twice.
    Duplicate,
    /// One data bit of every frame is flipped (the CRC then fails).
    Corrupt,
    /// After every frame, the same message's newest frame at least 100 ms
    /// old is sent again (valid CRC, old counter).
    Replay,
    /// After every frame, the same message's newest frame sent at least
    /// this many of its periods earlier (1..=15: for a 1 kHz message that
    /// many ms) is sent again: `replay=15` sends a frame whose 4-bit counter
    /// is one ahead of the live one's.
    ReplayPeriods(u8),
    /// A frame with an id canid does not define follows every frame.
    Unknown,
    /// Nothing at all is delivered in this direction.
    Silence,
}

/// Which way the fault acts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Direction {
    /// On the sensor frames, before the firmware.
    ToFirmware,
    /// On the firmware's frames, before the motor drivers.
    ToDrivers,
}

/// One fault: what, on which frames, when.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fault {
    /// What happens.
    pub kind: FaultKind,
    /// Only this message (all messages when `None`).
    pub message: Option<MessageKind>,
    /// Which way.
    pub direction: Direction,
    /// Window start, simulated µs.
    pub start_us: u64,
    /// Window length, µs.
    pub duration_us: u64,
}

impl Fault {
    /// Parses `KIND[:MESSAGE]@START_MS+DURATION_MS[:DIRECTION]`, with KIND
    /// one of drop, delay=MS, duplicate, corrupt, replay, replay=N (N
    /// periods back, 1..=15), unknown, silence, MESSAGE a message name (Imu,
    /// LegSensors, MotorCommand, ...) and DIRECTION to-firmware or
    /// to-drivers (`direction` when left out). Times are ms with up to three
    /// decimals ([`milliseconds_as_us`](crate::arguments::milliseconds_as_us)).
    /// Refused, as they would do something else than they say: silence with
    /// a message (use drop), and a message that does not travel in the
    /// fault's direction (MotorCommand and LegTargets go to the drivers, the
    /// rest to the firmware).
    pub fn parse(text: &str, direction: Direction) -> Result<Fault, String> {
        let usage = || {
            format!("'{text}': expected KIND[:MESSAGE]@START_MS+DURATION_MS[:DIRECTION], e.g. silence@1000+20, drop:LegSensors@500+5 or delay=3:MotorCommand@500+20:to-drivers (KIND: drop, delay=MS, duplicate, corrupt, replay, replay=N, unknown, silence; DIRECTION: to-firmware, to-drivers)")
        };
        let (what, when) = text.split_once('@').ok_or_else(usage)?;
        let (when, direction) = match when.split_once(':') {
            None => (when, direction),
            Some((when, d)) => (
                when,
                match d.trim() {
                    "to-firmware" => Direction::ToFirmware,
                    "to-drivers" => Direction::ToDrivers,
                    _ => return Err(usage()),
                },
            ),
        };
        let (start, duration) = when.split_once('+').ok_or_else(usage)?;
        let ms = |s: &str| -> Result<u64, String> {
            if s.trim().is_empty() {
                return Err(usage());
            }
            crate::arguments::milliseconds_as_us(s)
        };
        let (kind, message) = match what.split_once(':') {
            Some((k, m)) => (k, Some(m)),
            None => (what, None),
        };
        let kind = match kind.trim() {
            "drop" => FaultKind::Drop,
            "duplicate" => FaultKind::Duplicate,
            "corrupt" => FaultKind::Corrupt,
            "replay" => FaultKind::Replay,
            "unknown" => FaultKind::Unknown,
            "silence" => FaultKind::Silence,
            k => match (k.strip_prefix("delay="), k.strip_prefix("replay=")) {
                (Some(d), _) => FaultKind::Delay(ms(d)?),
                (_, Some(n)) => match n.trim().parse::<u8>() {
                    Ok(n @ 1..=15) => FaultKind::ReplayPeriods(n),
                    _ => return Err(format!("'{n}': replay=N takes 1 to 15 periods")),
                },
                _ => return Err(usage()),
            },
        };
        let message = match message {
            None => None,
            Some(name) => Some(
                canid_shared::protocol::MESSAGES
                    .iter()
                    .find(|m| m.name.eq_ignore_ascii_case(name.trim()))
                    .map(|m| m.kind)
                    .ok_or_else(|| {
                        let names: Vec<&str> = canid_shared::protocol::MESSAGES
                            .iter()
                            .map(|m| m.name)
                            .collect();
                        format!(
                            "'{name}': not a canid message name (one of {})",
                            names.join(", ")
                        )
                    })?,
            ),
        };
        if let Some(m) = message {
            if kind == FaultKind::Silence {
                return Err(format!(
                    "'{text}': silence stops every message; for one message use drop:{}",
                    m.spec().name
                ));
            }
            // Each message travels one way: the firmware sends the commands
            // and receives the rest.
            let from_firmware = m.spec().sender == Node::Firmware;
            if from_firmware != (direction == Direction::ToDrivers) {
                return Err(format!(
                    "'{text}': {} travels {}, not {}",
                    m.spec().name,
                    if from_firmware {
                        "to-drivers"
                    } else {
                        "to-firmware"
                    },
                    if from_firmware {
                        "to-firmware"
                    } else {
                        "to-drivers"
                    },
                ));
            }
        }
        Ok(Fault {
            kind,
            message,
            direction,
            start_us: ms(start)?,
            duration_us: ms(duration)?,
        })
    }

    fn active(&self, now_us: u64) -> bool {
        now_us >= self.start_us && now_us < self.start_us + self.duration_us
    }

    fn applies(&self, frame: &CanFrame) -> bool {
        self.kind == FaultKind::Silence
            || self
                .message
                .is_none_or(|m| m.spec().id == frame.standard_id())
    }
}

/// Counters of what the injector did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FaultStats {
    /// Frames the fault touched (dropped, delayed, duplicated, ...).
    pub touched: u32,
    /// Frames added (duplicates, unknown ids).
    pub added: u32,
}

/// A link with faults in it.
pub struct FaultyLink<L> {
    inner: L,
    stages: Vec<Stage>,
}

/// One fault and what it keeps: the frames it delays, the frames it saw
/// (for replays), its counters.
struct Stage {
    fault: Fault,
    delayed: VecDeque<(u64, CanFrame)>,
    history: VecDeque<(u64, CanFrame)>,
    stats: FaultStats,
}

/// How far back a plain replay reaches, µs.
const REPLAY_AGE_US: u64 = 100_000;

/// How long frames are kept for replays, µs (15 LegTargets periods of
/// 100 ms fit).
const HISTORY_US: u64 = 2_000_000;

impl<L: FirmwareLink> FaultyLink<L> {
    /// `inner` with `fault` in it.
    pub fn new(inner: L, fault: Fault) -> Self {
        Self::with_faults(inner, vec![fault])
    }

    /// `inner` with every one of `faults` in it, each in its own direction,
    /// in series in the given order: on the way to the firmware the first
    /// fault acts first, and so on the way back to the drivers.
    pub fn with_faults(inner: L, faults: Vec<Fault>) -> Self {
        FaultyLink {
            inner,
            stages: faults
                .into_iter()
                .map(|fault| Stage {
                    fault,
                    delayed: VecDeque::new(),
                    history: VecDeque::new(),
                    stats: FaultStats::default(),
                })
                .collect(),
        }
    }

    /// What each fault did, in the order given.
    pub fn stats(&self) -> Vec<FaultStats> {
        self.stages.iter().map(|s| s.stats).collect()
    }

    /// The frames after every fault acting in `direction`, in order.
    fn distort(&mut self, direction: Direction, frames: &[CanFrame], now_us: u64) -> Vec<CanFrame> {
        let mut frames = frames.to_vec();
        for stage in &mut self.stages {
            if stage.fault.direction == direction {
                frames = stage.distort(&frames, now_us);
            }
        }
        frames
    }
}

impl Stage {
    /// Applies the fault to `frames` at `now_us`.
    fn distort(&mut self, frames: &[CanFrame], now_us: u64) -> Vec<CanFrame> {
        let mut out = Vec::with_capacity(frames.len() + 2);
        // Delayed frames come due first, in order.
        while let Some(&(due, f)) = self.delayed.front() {
            if due > now_us {
                break;
            }
            out.push(f);
            self.delayed.pop_front();
        }
        for f in frames {
            self.history.push_back((now_us, *f));
        }
        while self
            .history
            .front()
            .is_some_and(|(t, _)| now_us.saturating_sub(*t) > HISTORY_US)
        {
            self.history.pop_front();
        }
        for f in frames {
            if !(self.fault.active(now_us) && self.fault.applies(f)) {
                out.push(*f);
                continue;
            }
            self.stats.touched = self.stats.touched.saturating_add(1);
            match self.fault.kind {
                FaultKind::Drop | FaultKind::Silence => {}
                // A zero delay delivers the frame where it is.
                FaultKind::Delay(0) => out.push(*f),
                FaultKind::Delay(d) => self.delayed.push_back((now_us + d, *f)),
                FaultKind::Duplicate => {
                    out.push(*f);
                    out.push(*f);
                    self.stats.added = self.stats.added.saturating_add(1);
                }
                FaultKind::Corrupt => {
                    let mut data = f.bytes().to_vec();
                    let last = data.len() - 1;
                    data[last] ^= 0x04;
                    out.extend(CanFrame::standard(f.standard_id(), &data));
                }
                FaultKind::Replay | FaultKind::ReplayPeriods(_) => {
                    let age_us = match self.fault.kind {
                        FaultKind::ReplayPeriods(n) => MessageKind::from_id(f.standard_id())
                            .map_or(0, |k| {
                                u64::from(n) * u64::from(k.spec().transmission.period_us())
                            }),
                        _ => REPLAY_AGE_US,
                    };
                    let old = self.history.iter().rev().find(|(t, o)| {
                        o.standard_id() == f.standard_id()
                            && now_us.saturating_sub(*t) >= age_us.max(1)
                    });
                    out.push(*f);
                    if let Some((_, o)) = old {
                        out.push(*o);
                        self.stats.added = self.stats.added.saturating_add(1);
                    }
                }
                FaultKind::Unknown => {
                    out.push(*f);
                    out.extend(CanFrame::standard(0x7F0, &[0xDE, 0xAD, 0xBE, 0xEF]));
                    self.stats.added = self.stats.added.saturating_add(1);
                }
            }
        }
        out
    }

    fn report(&self) -> String {
        use crate::arguments::format_ms;
        format!(
            "fault {:?} on {} {:?} from {} ms for {} ms: {} frames touched, {} added",
            self.fault.kind,
            self.fault
                .message
                .map(|m| m.spec().name)
                .unwrap_or("every message"),
            self.fault.direction,
            format_ms(self.fault.start_us),
            format_ms(self.fault.duration_us),
            self.stats.touched,
            self.stats.added
        )
    }
}

impl<L: FirmwareLink> FirmwareLink for FaultyLink<L> {
    fn exchange(
        &mut self,
        frames: &[CanFrame],
        kind: TickKind,
        sim_time_us: u64,
        answer: &mut Vec<CanFrame>,
    ) -> Result<(), LinkError> {
        let frames = self.distort(Direction::ToFirmware, frames, sim_time_us);
        let mut raw = Vec::new();
        self.inner.exchange(&frames, kind, sim_time_us, &mut raw)?;
        answer.extend(self.distort(Direction::ToDrivers, &raw, sim_time_us));
        Ok(())
    }

    fn local_firmware(&mut self) -> Option<&mut FirmwareNode<HostPlanner>> {
        self.inner.local_firmware()
    }

    fn panel(&self) -> Option<&crate::panel::HostPanel> {
        self.inner.panel()
    }

    fn report(&self) -> Option<String> {
        let mut lines: Vec<String> = self.inner.report().into_iter().collect();
        lines.extend(self.stages.iter().map(Stage::report));
        (!lines.is_empty()).then(|| lines.join("\n"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use canid_shared::protocol::{Imu, Message};

    /// A link that answers nothing.
    struct Mute;

    impl FirmwareLink for Mute {
        fn exchange(
            &mut self,
            _: &[CanFrame],
            _: TickKind,
            _: u64,
            _: &mut Vec<CanFrame>,
        ) -> Result<(), LinkError> {
            Ok(())
        }
    }

    #[test]
    fn faults_that_would_do_something_else_are_refused() {
        let to_firmware = |s| Fault::parse(s, Direction::ToFirmware);
        let to_drivers = |s| Fault::parse(s, Direction::ToDrivers);
        // Silence is every message; with a message name it would be a drop.
        assert!(to_firmware("silence:Imu@0+10").is_err());
        assert!(to_firmware("silence@0+10").is_ok());
        // A message only travels one way.
        assert!(to_firmware("drop:MotorCommand@0+10").is_err());
        assert!(to_firmware("corrupt:LegTargets@0+10").is_err());
        assert!(to_drivers("drop:Imu@0+10").is_err());
        assert!(to_drivers("drop:MotorCommand@0+10").is_ok());
        assert!(to_firmware("drop:Imu@0+10").is_ok());
        let e = to_firmware("drop:MotorCommand@0+10").unwrap_err();
        assert!(e.contains("to-drivers"), "{e}");
    }

    #[test]
    fn a_zero_delay_delivers_every_frame_in_place() {
        let fault = Fault::parse("delay=0@0+10", Direction::ToFirmware).unwrap();
        let mut link = FaultyLink::new(Mute, fault);
        let frames: Vec<CanFrame> = (0..3u8)
            .map(|k| Message::Imu(Imu::default()).encode(k))
            .collect();
        assert_eq!(link.distort(Direction::ToFirmware, &frames, 0), frames);
        assert_eq!(link.distort(Direction::ToFirmware, &frames, 1000), frames);
    }

    #[test]
    fn counters_saturate_instead_of_overflowing() {
        let fault = Fault::parse("duplicate@0+10", Direction::ToFirmware).unwrap();
        let mut link = FaultyLink::new(Mute, fault);
        link.stages[0].stats = FaultStats {
            touched: u32::MAX,
            added: u32::MAX,
        };
        let frame = Message::Imu(Imu::default()).encode(0);
        let out = link.distort(Direction::ToFirmware, &[frame], 0);
        assert_eq!(out.len(), 2);
        assert_eq!(link.stats()[0].touched, u32::MAX);
        assert_eq!(link.stats()[0].added, u32::MAX);
    }

    /// A link that keeps what reached it and answers one MotorCommand a
    /// tick.
    #[derive(Default)]
    struct Echo {
        received: Vec<(u64, CanFrame)>,
        counter: u8,
    }

    impl FirmwareLink for Echo {
        fn exchange(
            &mut self,
            frames: &[CanFrame],
            _: TickKind,
            now_us: u64,
            answer: &mut Vec<CanFrame>,
        ) -> Result<(), LinkError> {
            self.received.extend(frames.iter().map(|f| (now_us, *f)));
            answer.push(
                Message::MotorCommand(canid_shared::protocol::MotorCommand::default())
                    .encode(self.counter),
            );
            self.counter = self.counter.wrapping_add(1) & 0x0F;
            Ok(())
        }
    }

    #[test]
    fn several_faults_act_together_each_in_its_direction() {
        let faults = [
            "drop:Imu@0+2",
            "duplicate:MotorCommand@1+2:to-drivers",
            "unknown@3+1",
        ]
        .map(|f| Fault::parse(f, Direction::ToFirmware).unwrap());
        assert_eq!(faults[1].direction, Direction::ToDrivers);
        let mut link = FaultyLink::with_faults(Echo::default(), faults.to_vec());
        let mut answers = Vec::new();
        for k in 0..5u8 {
            let imu = Message::Imu(Imu::default()).encode(k);
            let mut answer = Vec::new();
            link.exchange(&[imu], TickKind::Cycle, u64::from(k) * 1000, &mut answer)
                .unwrap();
            answers.push(answer.len());
        }
        // Imu dropped at 0 and 1 ms; an unknown frame after it at 3 ms.
        let received: Vec<u64> = link.inner.received.iter().map(|(t, _)| *t).collect();
        assert_eq!(received, [2000, 3000, 3000, 4000]);
        // Commands doubled at 1 and 2 ms.
        assert_eq!(answers, [1, 2, 2, 1, 1]);
        let touched: Vec<u32> = link.stats().iter().map(|s| s.touched).collect();
        assert_eq!(touched, [2, 2, 1]);
        let report = link.report().unwrap();
        assert_eq!(report.lines().count(), 3, "{report}");
    }

    #[test]
    fn replay_n_sends_the_frame_n_periods_old_after_every_live_one() {
        // Imu every 1 ms: from the third frame on, the one 3 ms older
        // follows each live one; the first three have none that old.
        let fault = Fault::parse("replay=3:Imu@0+100", Direction::ToFirmware).unwrap();
        let mut link = FaultyLink::new(Mute, fault);
        let frames: Vec<CanFrame> = (0..10u8)
            .map(|k| Message::Imu(Imu::default()).encode(k))
            .collect();
        for (k, f) in frames.iter().enumerate() {
            let out = link.distort(Direction::ToFirmware, &[*f], k as u64 * 1000);
            let want: Vec<CanFrame> = match k.checked_sub(3) {
                Some(old) => vec![*f, frames[old]],
                None => vec![*f],
            };
            assert_eq!(out, want, "frame {k}");
        }
        assert_eq!(
            link.stats()[0],
            FaultStats {
                touched: 10,
                added: 7
            }
        );
    }
}
