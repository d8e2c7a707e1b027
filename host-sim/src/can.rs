//! The closed loop over SocketCAN: the simulator is the sensor nodes and the
//! motor drivers, the firmware is another process (`canid-firmware-host`) on the
//! same interface.
//!
//! * Lockstep: after a tick's sensor frames the simulator waits for the
//!   firmware's MotorCommand before it integrates on; the run is the
//!   in-process run, frame for frame.
//! * Real time: sensor cycles go out on the wall clock every 1 ms; the
//!   drivers apply what has arrived by [`COMMAND_DEADLINE`] after the cycle's
//!   Imu frame, and the run reports the sensor-to-command latency.

use crate::link::{FirmwareLink, LinkError, TickKind};
use canid_shared::protocol::{CanFrame, MessageKind, CONTROL_PERIOD_US};
use socketcan::{CanSocket, Socket};
use std::time::{Duration, Instant};

/// How the two processes keep time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Timing {
    /// The simulator waits for each tick's command (deterministic).
    Lockstep,
    /// Both sides run on their own clocks at 1 kHz.
    Realtime,
}

/// In real time, the drivers take the command that arrived this long after
/// the cycle's sensor frames; a later one is a deadline miss.
pub const COMMAND_DEADLINE: Duration = Duration::from_micros(500);

/// Real-time timing figures.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RealTimeStats {
    /// Sensor-to-command latency of every answered cycle, µs.
    pub latencies_us: Vec<u32>,
    /// Cycles with no command by the deadline.
    pub deadline_misses: u32,
    /// Commands that arrived after their cycle's deadline (counted, not
    /// delivered to the drivers).
    pub late_commands: u32,
    /// Cycles the simulator itself started late (over one period behind).
    pub late_cycles: u32,
    /// Sensor cycles sent.
    pub cycles: u32,
    /// The command deadline in wall-clock µs.
    pub deadline_us: u32,
}

impl RealTimeStats {
    /// The latency at quantile `q` (0..=1), µs.
    pub fn latency_quantile(&self, q: f64) -> Option<u32> {
        let mut v = self.latencies_us.clone();
        if v.is_empty() {
            return None;
        }
        v.sort_unstable();
        let i = ((v.len() - 1) as f64 * q).round() as usize;
        Some(v[i.min(v.len() - 1)])
    }

    /// One line for the run report.
    pub fn summary(&self) -> String {
        let q = |x| {
            self.latency_quantile(x)
                .map(|v| format!("{v}"))
                .unwrap_or_else(|| "-".into())
        };
        format!(
            "real time: {} cycles, sensor-to-command latency p50 {} us, p99 {} us, max {} us; {} deadline misses ({} us), {} late commands, {} late simulator cycles",
            self.cycles,
            q(0.5),
            q(0.99),
            q(1.0),
            self.deadline_misses,
            self.deadline_us,
            self.late_commands,
            self.late_cycles
        )
    }
}

/// The simulator's end of a SocketCAN interface.
pub struct CanLink {
    socket: CanSocket,
    timing: Timing,
    time_scale: f64,
    answer_timeout: Duration,
    start: Option<Instant>,
    cycle: u64,
    /// Real-time figures (real-time mode only).
    pub stats: RealTimeStats,
}

impl std::fmt::Debug for CanLink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CanLink")
            .field("timing", &self.timing)
            .field("cycle", &self.cycle)
            .finish_non_exhaustive()
    }
}

fn transport(e: impl std::fmt::Display) -> LinkError {
    LinkError::Transport(e.to_string())
}

impl CanLink {
    /// Opens `interface`; in lockstep a tick without an answer within
    /// `answer_timeout` ends the run. Real time runs slowed by `time_scale`
    /// (0 < s <= 1, 1 for real time itself): a control period then takes
    /// `1 ms / s` of wall time, and the command deadline `500 us / s`. For
    /// machines that cannot simulate the robot in real time (an emulated
    /// CPU); the firmware must run with the same scale. Latencies are
    /// reported in wall-clock microseconds.
    pub fn open(
        interface: &str,
        timing: Timing,
        answer_timeout: Duration,
        time_scale: f64,
    ) -> Result<CanLink, LinkError> {
        let socket = canid_firmware_host::can::open_can(interface).map_err(LinkError::Transport)?;
        Ok(CanLink {
            socket,
            timing,
            time_scale,
            answer_timeout,
            start: None,
            cycle: 0,
            stats: RealTimeStats {
                deadline_us: (COMMAND_DEADLINE.as_secs_f64() * 1e6 / time_scale) as u32,
                ..RealTimeStats::default()
            },
        })
    }

    fn send(&self, frames: &[CanFrame]) -> Result<(), LinkError> {
        for f in frames {
            let frame: socketcan::CanFrame = f
                .to_frame()
                .ok_or_else(|| LinkError::Transport("frame does not convert".into()))?;
            self.socket.write_frame_insist(&frame).map_err(transport)?;
        }
        Ok(())
    }

    /// Reads one frame, waiting at most `timeout`; `None` on timeout.
    fn read(&self, timeout: Duration) -> Result<Option<CanFrame>, LinkError> {
        if timeout.is_zero() {
            return Ok(None);
        }
        // SO_RCVTIMEO has microsecond resolution (poll's is milliseconds).
        self.socket.set_read_timeout(timeout).map_err(transport)?;
        match self.socket.read_frame() {
            // Error, remote and extended frames are no canid messages; the
            // drivers' checks would refuse them, so they are passed on as
            // "unknown" only when they convert.
            Ok(f) => Ok(CanFrame::from_frame(&f).or(Some(FOREIGN))),
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                Ok(None)
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => Ok(None),
            Err(e) => Err(transport(e)),
        }
    }

    fn drain(&self, answer: &mut Vec<CanFrame>) -> Result<(), LinkError> {
        self.socket.set_nonblocking(true).map_err(transport)?;
        let result = loop {
            match self.socket.read_frame() {
                Ok(f) => answer.push(CanFrame::from_frame(&f).unwrap_or(FOREIGN)),
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => break Ok(()),
                Err(e) => break Err(transport(e)),
            }
        };
        self.socket.set_nonblocking(false).map_err(transport)?;
        result
    }
}

/// Stands in for a received frame that is not a classic data frame (error,
/// remote or extended-id frames): an id canid does not define, so the
/// drivers count it as unknown.
const FOREIGN: CanFrame = CanFrame::FOREIGN;

impl CanLink {
    /// Collects frames until the MotorCommand (the end of the firmware's
    /// answer: LegTargets go before it) or the deadline; when it came.
    fn await_command(
        &self,
        deadline: Instant,
        answer: &mut Vec<CanFrame>,
    ) -> Result<Option<Instant>, LinkError> {
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.read(left)? {
                Some(f) => {
                    answer.push(f);
                    if is_command(&f) {
                        return Ok(Some(Instant::now()));
                    }
                }
                None => return Ok(None),
            }
        }
    }
}

fn is_command(f: &CanFrame) -> bool {
    f.standard_id() == MessageKind::MotorCommand.spec().id
}

impl FirmwareLink for CanLink {
    fn exchange(
        &mut self,
        frames: &[CanFrame],
        kind: TickKind,
        _sim_time_us: u64,
        answer: &mut Vec<CanFrame>,
    ) -> Result<(), LinkError> {
        match self.timing {
            Timing::Lockstep => {
                self.send(frames)?;
                let deadline = Instant::now() + self.answer_timeout;
                loop {
                    let left = deadline.saturating_duration_since(Instant::now());
                    match self.read(left)? {
                        Some(f) => {
                            answer.push(f);
                            if is_command(&f) {
                                return Ok(());
                            }
                        }
                        None => {
                            return Err(LinkError::NoAnswer {
                                waited_ms: self.answer_timeout.as_millis() as u64,
                            })
                        }
                    }
                }
            }
            Timing::Realtime => {
                if kind == TickKind::ContactEvent {
                    // The contact interrupt's tick: its command is awaited
                    // like a cycle's (not counted in the cycle figures).
                    self.send(frames)?;
                    let deadline = Instant::now() + COMMAND_DEADLINE.div_f64(self.time_scale);
                    self.await_command(deadline, answer)?;
                    return Ok(());
                }
                let start = *self.start.get_or_insert_with(Instant::now);
                let period =
                    Duration::from_secs_f64(CONTROL_PERIOD_US as f64 * 1e-6 / self.time_scale);
                let due = start + period * self.cycle as u32;
                let now = Instant::now();
                if now < due {
                    std::thread::sleep(due - now);
                } else if now - due > period {
                    self.stats.late_cycles = self.stats.late_cycles.saturating_add(1);
                }
                // Whatever came since the last deadline is late. A late
                // command is counted and not delivered: the drivers apply a
                // command only in its own cycle (delivered now it would
                // reach them at this cycle's time, beside this cycle's own
                // command, as a second command in one period).
                let before = answer.len();
                self.drain(answer)?;
                let drained = answer.split_off(before);
                let late = drained.iter().filter(|f| is_command(f)).count();
                answer.extend(drained.into_iter().filter(|f| !is_command(f)));
                self.stats.late_commands = self
                    .stats
                    .late_commands
                    .saturating_add(u32::try_from(late).unwrap_or(u32::MAX));
                self.send(frames)?;
                let sent = Instant::now();
                self.cycle += 1;
                self.stats.cycles = self.stats.cycles.saturating_add(1);
                let deadline = sent + COMMAND_DEADLINE.div_f64(self.time_scale);
                match self.await_command(deadline, answer)? {
                    Some(at) => self
                        .stats
                        .latencies_us
                        .push(at.duration_since(sent).as_micros().min(u32::MAX as u128) as u32),
                    None => {
                        self.stats.deadline_misses = self.stats.deadline_misses.saturating_add(1)
                    }
                }
                Ok(())
            }
        }
    }

    fn report(&self) -> Option<String> {
        (self.timing == Timing::Realtime).then(|| {
            if self.time_scale == 1.0 {
                self.stats.summary()
            } else {
                format!(
                    "{} [time scale {}: one control period is {:.1} ms of wall time, latencies in wall-clock us]",
                    self.stats.summary(),
                    self.time_scale,
                    1.0 / self.time_scale
                )
            }
        })
    }
}
