//! The firmware as a node on the CAN bus: every received frame goes through
//! the checked [`Inbox`]; a control tick assembles a [`SensorFrame`] only from
//! fresh messages, runs the [`Firmware`] through its [`RobotLink`] boundary and
//! transmits the motor command. Generic over [`embedded_can::nb::Can`], so the
//! loopback bus, SocketCAN and a board's CAN peripheral drive the same code.
//!
//! # When ticks run
//! The Imu frame, sent last in every 1 ms sensor cycle, triggers a control
//! tick ([`Trigger::Cycle`]); a LegSensors frame flagged as a contact event
//! triggers an extra one at once ([`Trigger::ContactEvent`], the contact
//! interrupt). In real time a timer runs a tick when no Imu frame has come for
//! [`FALLBACK_TICK_US`] (and every control period after), so silence is seen.
//!
//! # Watchdog and safe state
//! A tick uses a message only while it is fresh (`MessageSpec::max_age_us`:
//! 1.5 ms for the 1 kHz messages, so one lost frame is bridged by the previous
//! one; 2.5 ms for the 500 Hz state estimate). If any of the Imu, hip
//! encoder, leg sensor or state estimate messages is stale the tick sends
//! [`SAFE_COMMAND`] — zero torque on all three
//! motors, the legs and spine left to their springs — and clears the planned
//! controller sequence; no command is ever built from stale data. The
//! firmware has one path into this safe state: a sample refused for a
//! non-finite value ("not available" on the wire) takes it too. The next
//! tick comes at the latest [`FALLBACK_TICK_US`] after the last one, so the
//! zero-torque command is on the bus at most 1.5 ms after the failed
//! message went stale: `1.5 ms + 1 ms` after its last valid frame when a
//! sensor cycle's frames arrive together (the fallback timer's first tick
//! then still sees it fresh, the next one 1 ms later does not), at most
//! `1.5 ms + 1.5 ms` when they scatter. [`NodeStats`] checks both on the
//! node's own clock. Control resumes at the first tick whose sample is
//! complete and fresh. A stale terrain message only hides the gap (the
//! planner then sees none) and is counted.

use crate::controller::SAFE_COMMAND;
use crate::navigator::ApexPlanner;
use crate::{Firmware, RobotLink};
use canid_shared::protocol::stream::SendCounter;
use canid_shared::protocol::{
    sensor, CanFrame, Inbox, LegTargets, LinkStats, Message, MessageKind, MotorCommand, Node,
    CONTROL_PERIOD_US, SAFE_STATE_PHASE,
};
use canid_shared::{CommandFrame, SensorFrame};
use embedded_can::nb::Can;

/// A real-time tick runs on the timer when no Imu frame has triggered one
/// for this long, µs; then every control period while the silence lasts.
pub const FALLBACK_TICK_US: u64 = 1500;

/// Transmit attempts on a full transmit queue before the frame is dropped
/// (and counted).
const TRANSMIT_ATTEMPTS: u32 = 64;

/// What started a control tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Trigger {
    /// The Imu frame closed a sensor cycle.
    Cycle,
    /// A contact switch changed (LegSensors event frame).
    ContactEvent,
    /// The real-time fallback timer: no Imu frame in time.
    Timer,
}

/// The node's counters (the firmware's own are in `FirmwareStatus`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NodeStats {
    /// Ticks started by an Imu frame.
    pub cycle_ticks: u32,
    /// Ticks started by a contact event frame.
    pub event_ticks: u32,
    /// Ticks started by the fallback timer.
    pub timer_ticks: u32,
    /// Stale-message findings at ticks, per message in `MESSAGES` order
    /// (the safe state itself is counted in `FirmwareStatus`).
    pub stale: [u32; canid_shared::protocol::MESSAGES.len()],
    /// Frames dropped because the transmit queue stayed full or failed.
    pub transmit_failures: u32,
    /// Commands other than the safe one sent while a required message was
    /// older than its bound: checked at every tick, independently of the
    /// sample assembly; 0 unless the watchdog is broken.
    pub stale_commands: u32,
    /// The longest time from the last valid frame of a message to the safe
    /// state its staleness caused, µs on the node's clock: a timing figure
    /// (a host process that does not get the CPU ticks late).
    pub max_safe_latency_us: u32,
    /// The longest time from when a message went stale (its last valid
    /// frame plus its bound) to the safe state, less the time the ticks ran
    /// after the fallback timer was due (a host process that did not get the
    /// CPU): what the tick schedule gives, whatever the process's
    /// scheduling. At most [`FALLBACK_TICK_US`] (the next tick comes at the
    /// latest that long after the last one) unless the watchdog is broken.
    pub max_safe_after_stale_us: u32,
}

/// The firmware with its bus state.
#[derive(Debug)]
pub struct FirmwareNode<P> {
    /// The control firmware.
    pub firmware: Firmware<P>,
    inbox: Inbox,
    command_counter: SendCounter,
    targets_counter: SendCounter,
    /// The targets last sent, and the cycle of the last periodic send.
    sent_targets: Option<(LegTargets, u64)>,
    cycles: u64,
    last_tick_us: Option<u64>,
    last_trigger_was_timer: bool,
    /// How long after the fallback timer was due the ticks ran, summed
    /// over the ticks since the last one that came in time, µs.
    lateness_us: u64,
    stats: NodeStats,
    last_command: Option<CommandFrame>,
}

/// The messages a control tick cannot do without.
const REQUIRED: [MessageKind; 5] = [
    MessageKind::Imu,
    MessageKind::RearHipEncoder,
    MessageKind::FrontHipEncoder,
    MessageKind::LegSensors,
    MessageKind::StateEstimate,
];

/// The terrain messages: each used while fresh, none required (a stale
/// one hides its gap, and is counted).
const TERRAIN: [MessageKind; 2] = [MessageKind::TerrainAhead, MessageKind::TerrainBeyond];

impl<P: ApexPlanner> FirmwareNode<P> {
    /// The same node for arrival times that scatter around the senders'
    /// periods (a wall clock): see [`Inbox::with_min_spacing`].
    pub fn with_min_spacing(mut self, min_spacing_us: u32) -> Self {
        self.inbox = self.inbox.with_min_spacing(min_spacing_us);
        self
    }

    /// A node around `firmware`, with nothing received yet, for exact
    /// arrival times (the lockstep and the simulated clock).
    pub fn new(firmware: Firmware<P>) -> Self {
        FirmwareNode {
            firmware,
            inbox: Inbox::for_receivers(&[Node::Firmware]),
            command_counter: SendCounter::default(),
            targets_counter: SendCounter::default(),
            sent_targets: None,
            cycles: 0,
            last_tick_us: None,
            last_trigger_was_timer: false,
            lateness_us: 0,
            stats: NodeStats::default(),
            last_command: None,
        }
    }

    /// Sensor cycles served (Imu-triggered ticks).
    pub fn cycles(&self) -> u64 {
        self.cycles
    }

    /// The clock of a lockstep run, µs: one control period per sensor cycle
    /// served (frames of cycle k arrive at k periods and are used at once).
    pub fn lockstep_time_us(&self) -> u64 {
        self.cycles * CONTROL_PERIOD_US as u64
    }

    /// What the inbox accepted and refused.
    pub fn link_stats(&self) -> LinkStats {
        self.inbox.stats
    }

    /// The node's own counters.
    pub fn stats(&self) -> NodeStats {
        self.stats
    }

    /// The command the last control tick computed, before it was encoded
    /// (the f32 values; `None` before the first tick).
    pub fn last_command(&self) -> Option<CommandFrame> {
        self.last_command
    }

    /// True while the last tick commanded the safe state (stale or missing
    /// data, or a sample refused for a non-finite value).
    pub fn in_safe_state(&self) -> bool {
        self.firmware.status().safe_state
    }

    /// Checks and keeps one received frame; returns the tick it triggers.
    pub fn receive<F: embedded_can::Frame>(&mut self, frame: &F, now_us: u64) -> Option<Trigger> {
        match self.inbox.accept(frame, now_us).ok()?.message {
            Message::Imu(_) => Some(Trigger::Cycle),
            Message::LegSensors(l) if l.contact_event => Some(Trigger::ContactEvent),
            _ => None,
        }
    }

    /// When the real-time fallback timer runs next (no tick yet: never).
    pub fn timer_due_at(&self) -> Option<u64> {
        let t = self.last_tick_us?;
        Some(if self.last_trigger_was_timer {
            t + CONTROL_PERIOD_US as u64
        } else {
            t + FALLBACK_TICK_US
        })
    }

    /// [`FirmwareNode::receive`], then the control tick the frame triggers,
    /// if any; returns that trigger.
    pub fn handle_frame<C: Can>(
        &mut self,
        frame: &C::Frame,
        now_us: u64,
        bus: &mut C,
    ) -> Option<Trigger> {
        let trigger = self.receive(frame, now_us)?;
        self.control_tick(trigger, now_us, bus);
        Some(trigger)
    }

    /// True when the real-time fallback timer is due at `now_us`.
    pub fn timer_due(&self, now_us: u64) -> bool {
        self.timer_due_at().is_some_and(|due| now_us >= due)
    }

    /// True when the newest frame of `kind` is no older than its bound.
    fn within_bound(&self, kind: MessageKind, now_us: u64) -> bool {
        self.inbox
            .age_us(kind, now_us)
            .is_some_and(|age| age <= u64::from(kind.spec().max_age_us))
    }

    /// The sensor sample of fresh messages at `now_us`, or the first
    /// required message that is stale or missing.
    ///
    /// The terrain frames come every 20 ms, and a gap's distance is from
    /// the front hip when the sensor read it (when it sent the frame): up
    /// to 4 cm behind at 2 m/s. Each terrain frame's distance is advanced
    /// to `now_us` by the estimated forward hip velocity times that
    /// frame's age. What it changed in the gap sweep: docs/planner.md,
    /// "Terrain distances aged by the hip velocity".
    pub fn sample(&self, now_us: u64) -> Result<SensorFrame, MessageKind> {
        let fresh = |kind| self.inbox.fresh(kind, now_us).ok_or(kind);
        let mut s = SensorFrame::default();
        for kind in REQUIRED {
            sensor::apply(&mut s, fresh(kind)?);
        }
        for kind in TERRAIN {
            if let Some(terrain) = self.inbox.fresh(kind, now_us) {
                sensor::apply(&mut s, terrain);
            }
        }
        let travelled = |kind| {
            let age_us = self.inbox.age_us(kind, now_us).unwrap_or(0);
            s.hip_velocity_x * age_us as f32 * 1e-6
        };
        let (ahead, beyond) = (
            travelled(MessageKind::TerrainAhead),
            travelled(MessageKind::TerrainBeyond),
        );
        if let Some(t) = s.terrain.as_mut() {
            t.distance_to_near_edge -= ahead;
        }
        if let Some(t) = s.terrain_beyond.as_mut() {
            t.distance_to_near_edge -= beyond;
        }
        Ok(s)
    }

    /// One control tick at `now_us`: sample, control law (or safe state),
    /// transmit LegTargets (when changed or due) and the MotorCommand.
    pub fn control_tick<C: Can>(&mut self, trigger: Trigger, now_us: u64, bus: &mut C) {
        match trigger {
            Trigger::Cycle => self.stats.cycle_ticks = self.stats.cycle_ticks.saturating_add(1),
            Trigger::ContactEvent => {
                self.stats.event_ticks = self.stats.event_ticks.saturating_add(1)
            }
            Trigger::Timer => self.stats.timer_ticks = self.stats.timer_ticks.saturating_add(1),
        }
        // Any tick after the timer was due is late by that much (a frame
        // waiting in the socket while the process had no CPU triggers a
        // late tick too); a tick in time resets the count.
        let late = self
            .timer_due_at()
            .map_or(0, |due| now_us.saturating_sub(due));
        self.lateness_us = if late > 0 { self.lateness_us + late } else { 0 };
        self.last_trigger_was_timer = trigger == Trigger::Timer;
        self.last_tick_us = Some(now_us);
        let sample = self.sample(now_us);
        for kind in TERRAIN {
            if self.inbox.fresh(kind, now_us).is_none() {
                self.stats.stale[kind.index()] = self.stats.stale[kind.index()].saturating_add(1);
            }
        }
        if let Err(kind) = sample {
            self.stats.stale[kind.index()] = self.stats.stale[kind.index()].saturating_add(1);
        }
        // A stale sample reaches the firmware as none: its one safe-state
        // path (the same as for a refused sample) answers it.
        let mut link = BusLink {
            sample: sample.ok(),
            command: None,
        };
        let was_safe = self.firmware.status().safe_state;
        self.firmware.service(&mut link);
        let safe = self.firmware.status().safe_state;
        if !safe && REQUIRED.iter().any(|k| !self.within_bound(*k, now_us)) {
            self.stats.stale_commands = self.stats.stale_commands.saturating_add(1);
        }
        if let (Err(kind), true, false) = (sample, safe, was_safe) {
            if let Some(age) = self.inbox.age_us(kind, now_us) {
                let after_stale = age
                    .saturating_sub(u64::from(kind.spec().max_age_us))
                    .saturating_sub(self.lateness_us);
                let us = |v: u64| u32::try_from(v).unwrap_or(u32::MAX);
                self.stats.max_safe_latency_us = self.stats.max_safe_latency_us.max(us(age));
                self.stats.max_safe_after_stale_us =
                    self.stats.max_safe_after_stale_us.max(us(after_stale));
            }
        }
        self.last_command = link.command;
        if let Some(command) = link.command {
            self.transmit_command(&command, trigger, bus);
        }
        if trigger == Trigger::Cycle {
            self.cycles += 1;
        }
    }

    /// LegTargets (when changed or due for refresh) then the MotorCommand,
    /// with the firmware's status after the tick. Counters (protocol
    /// version 2): a sensor cycle's command and a scheduled LegTargets
    /// refresh start a new period; the commands of contact-event and timer
    /// ticks and a target change between refreshes repeat their period's
    /// counter.
    fn transmit_command<C: Can>(&mut self, command: &CommandFrame, trigger: Trigger, bus: &mut C) {
        // The safe command leaves the drivers' targets as they were.
        if *command != SAFE_COMMAND {
            let targets = LegTargets {
                rear: command.rear_leg_target,
                front: command.front_leg_target,
            };
            let schedule = MessageKind::LegTargets.spec().transmission;
            let period_cycles = u64::from(schedule.period_us() / CONTROL_PERIOD_US);
            let send = match self.sent_targets {
                // The first frame starts a period; so does a refresh on the
                // schedule, at least a period after the last one.
                None => Some((self.targets_counter.periodic(), self.cycles)),
                Some((_, refreshed))
                    if trigger == Trigger::Cycle
                        && schedule.due_after_power_up(self.cycles)
                        && self.cycles >= refreshed + period_cycles =>
                {
                    Some((self.targets_counter.periodic(), self.cycles))
                }
                Some((sent, refreshed)) if sent != targets => {
                    Some((self.targets_counter.event(), refreshed))
                }
                Some(_) => None,
            };
            if let Some((counter, refreshed)) = send {
                let frame = Message::LegTargets(targets).encode(counter);
                transmit(bus, &frame, &mut self.stats.transmit_failures);
                self.sent_targets = Some((targets, refreshed));
            }
        }
        let status = self.firmware.status();
        let frame = Message::MotorCommand(MotorCommand {
            controller: status.controller.index() as u8,
            phase: if status.safe_state {
                SAFE_STATE_PHASE
            } else {
                status.phase.code()
            },
            rear_hip_torque: command.rear_hip_torque,
            front_hip_torque: command.front_hip_torque,
            spine_torque: command.spine_torque,
        })
        .encode(if trigger == Trigger::Cycle {
            self.command_counter.periodic()
        } else {
            self.command_counter.event()
        });
        transmit(bus, &frame, &mut self.stats.transmit_failures);
    }
}

/// Transmits one frame, retrying a full queue a bounded number of times.
fn transmit<C: Can>(bus: &mut C, frame: &CanFrame, failures: &mut u32) {
    let Some(frame) = frame.to_frame::<C::Frame>() else {
        *failures = failures.saturating_add(1);
        return;
    };
    for _ in 0..TRANSMIT_ATTEMPTS {
        match bus.transmit(&frame) {
            Ok(_) => return,
            Err(nb::Error::WouldBlock) => continue,
            Err(nb::Error::Other(_)) => break,
        }
    }
    *failures = failures.saturating_add(1);
}

/// The [`RobotLink`] of one tick: the assembled sample in, the command kept
/// for the node to transmit.
struct BusLink {
    sample: Option<SensorFrame>,
    command: Option<CommandFrame>,
}

impl RobotLink for BusLink {
    fn receive_sensors(&mut self) -> Option<SensorFrame> {
        self.sample.take()
    }

    fn send_command(&mut self, command: &CommandFrame) {
        self.command = Some(*command);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{FirmwareConfig, NoPlanner};
    use canid_shared::protocol::{HipEncoder, Imu, LegSensors, StateEstimate};
    use std::vec::Vec;

    /// A bus that keeps what the node transmits.
    #[derive(Default)]
    struct Recorder(Vec<CanFrame>);

    impl Can for Recorder {
        type Frame = CanFrame;
        type Error = core::convert::Infallible;

        fn transmit(&mut self, f: &CanFrame) -> nb::Result<Option<CanFrame>, Self::Error> {
            self.0.push(*f);
            Ok(None)
        }

        fn receive(&mut self) -> nb::Result<CanFrame, Self::Error> {
            Err(nb::Error::WouldBlock)
        }
    }

    fn cycle(leg_sensors: bool) -> Vec<CanFrame> {
        let mut frames = vec![
            Message::StateEstimate(StateEstimate {
                hip_height: 0.3,
                hip_velocity_x: 2.0,
                hip_velocity_y: -0.1,
            }),
            Message::RearHipEncoder(HipEncoder {
                angle: -1.0,
                rate: 0.0,
            }),
            Message::FrontHipEncoder(HipEncoder {
                angle: -1.2,
                rate: 0.0,
            }),
        ];
        if leg_sensors {
            frames.push(Message::LegSensors(LegSensors {
                rear_length: 0.3,
                front_length: 0.3,
                ..LegSensors::default()
            }));
        }
        frames.push(Message::Imu(Imu::default()));
        frames.iter().map(|m| m.encode(0)).collect()
    }

    fn commands(bus: &Recorder) -> Vec<MotorCommand> {
        bus.0
            .iter()
            .filter_map(|f| match Message::decode(f).ok()?.message {
                Message::MotorCommand(c) => Some(c),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn a_complete_cycle_triggers_one_tick_with_targets_and_a_command() {
        let mut node = FirmwareNode::new(Firmware::new(&FirmwareConfig::default()));
        let mut bus = Recorder::default();
        for f in cycle(true) {
            if let Some(t) = node.handle_frame(&f, 0, &mut bus) {
                assert_eq!(t, Trigger::Cycle);
            }
        }
        assert_eq!(node.cycles(), 1);
        // LegTargets first, then the MotorCommand.
        assert_eq!(bus.0.len(), 2);
        assert_eq!(bus.0[0].standard_id(), MessageKind::LegTargets.spec().id);
        let c = commands(&bus);
        assert!(c[0].phase != SAFE_STATE_PHASE && c[0].rear_hip_torque != 0.0);
    }

    #[test]
    fn a_missing_message_gives_the_safe_command_and_counts_it() {
        let mut node = FirmwareNode::new(Firmware::new(&FirmwareConfig::default()));
        let mut bus = Recorder::default();
        for f in cycle(false) {
            node.handle_frame(&f, 0, &mut bus);
        }
        let c = commands(&bus);
        assert_eq!(c.len(), 1);
        assert_eq!(c[0].phase, SAFE_STATE_PHASE);
        assert_eq!(
            (
                c[0].rear_hip_torque,
                c[0].front_hip_torque,
                c[0].spine_torque
            ),
            (0.0, 0.0, 0.0)
        );
        assert!(node.in_safe_state());
        assert_eq!(node.stats().stale[MessageKind::LegSensors.index()], 1);
        // No targets go out with the safe command.
        assert_eq!(bus.0.len(), 1);
    }

    #[test]
    fn the_fallback_timer_runs_after_1_5_ms_then_every_period() {
        let mut node = FirmwareNode::new(Firmware::new(&FirmwareConfig::default()));
        let mut bus = Recorder::default();
        assert_eq!(node.timer_due_at(), None);
        node.control_tick(Trigger::Cycle, 10_000, &mut bus);
        assert_eq!(node.timer_due_at(), Some(11_500));
        assert!(!node.timer_due(11_499) && node.timer_due(11_500));
        node.control_tick(Trigger::Timer, 11_500, &mut bus);
        assert_eq!(node.timer_due_at(), Some(12_500));
    }

    /// Complete cycle `k` (counters k) with `edit` applied to its messages.
    fn edited_cycle(k: u8, edit: impl Fn(&mut Message)) -> Vec<CanFrame> {
        let mut messages = vec![
            Message::StateEstimate(StateEstimate {
                hip_height: 0.3,
                hip_velocity_x: 2.0,
                hip_velocity_y: -0.1,
            }),
            Message::TerrainAhead(None),
            Message::TerrainBeyond(None),
            Message::RearHipEncoder(HipEncoder {
                angle: -1.0,
                rate: 0.0,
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
        ];
        for m in &mut messages {
            edit(m);
        }
        messages.iter().map(|m| m.encode(k)).collect()
    }

    fn run_cycle(node: &mut FirmwareNode<NoPlanner>, frames: &[CanFrame]) -> MotorCommand {
        let mut bus = Recorder::default();
        let now = node.lockstep_time_us();
        for f in frames {
            node.handle_frame(f, now, &mut bus);
        }
        let c = commands(&bus);
        assert_eq!(c.len(), 1, "one command per cycle");
        c[0]
    }

    #[test]
    fn a_bad_terrain_frame_only_hides_the_gap() {
        let mut node = FirmwareNode::new(Firmware::new(&FirmwareConfig::default()));
        let frames = edited_cycle(0, |m| {
            if let Message::TerrainAhead(t) = m {
                *t = Some(canid_shared::TerrainAhead {
                    distance_to_near_edge: f32::NAN,
                    width: 0.4,
                    gap_number: 0,
                });
            }
        });
        let c = run_cycle(&mut node, &frames);
        assert!(
            c.phase != SAFE_STATE_PHASE && c.rear_hip_torque != 0.0,
            "{c:?}"
        );
        assert!(!node.in_safe_state());
        assert_eq!(node.firmware.status().bad_terrain, 1);
    }

    #[test]
    fn a_terrain_reading_is_advanced_by_the_hip_velocity_over_its_age() {
        let mut node = FirmwareNode::new(Firmware::new(&FirmwareConfig::default()));
        let mut bus = Recorder::default();
        let terrain = |m: &mut Message| {
            if let Message::TerrainAhead(t) = m {
                *t = Some(canid_shared::TerrainAhead {
                    distance_to_near_edge: 1.0,
                    width: 0.2,
                    gap_number: 0,
                });
            }
        };
        let beyond = |m: &mut Message| {
            if let Message::TerrainBeyond(t) = m {
                *t = Some(canid_shared::TerrainAhead {
                    distance_to_near_edge: 2.0,
                    width: 0.2,
                    gap_number: 1,
                });
            }
        };
        // TerrainAhead in cycle 0 only, TerrainBeyond in cycle 4 only;
        // cycles 1..=10 bring the rest.
        let terrain_ids =
            [MessageKind::TerrainAhead, MessageKind::TerrainBeyond].map(|k| k.spec().id);
        for k in 0..=10u8 {
            let frames = match k {
                0 => edited_cycle(k, terrain),
                4 => edited_cycle(k, beyond),
                _ => edited_cycle(k, |_| {}),
            };
            for f in frames {
                let sent_terrain = match k {
                    0 => f.standard_id() == terrain_ids[0],
                    4 => f.standard_id() == terrain_ids[1],
                    _ => false,
                };
                if sent_terrain || !terrain_ids.contains(&f.standard_id()) {
                    node.handle_frame(&f, u64::from(k) * 1000, &mut bus);
                }
            }
        }
        // At 2 m/s (edited_cycle's hip velocity), each by its own age:
        // 10 ms, 2 cm nearer; 6 ms, 1.2 cm nearer.
        let s = node.sample(10_000).expect("fresh");
        let (t, b) = (s.terrain.expect("a gap"), s.terrain_beyond.expect("beyond"));
        assert!((t.distance_to_near_edge - 0.98).abs() < 1e-4, "{t:?}");
        assert!((b.distance_to_near_edge - 1.988).abs() < 1e-4, "{b:?}");
    }

    #[test]
    fn a_sample_refused_for_a_nan_is_the_safe_state() {
        let mut node = FirmwareNode::new(Firmware::new(&FirmwareConfig::default()));
        node.firmware
            .schedule_mut()
            .push(canid_shared::ControllerId::new(3).unwrap())
            .unwrap();
        let frames = edited_cycle(0, |m| {
            if let Message::LegSensors(l) = m {
                l.rear_length = f32::NAN;
            }
        });
        let c = run_cycle(&mut node, &frames);
        assert_eq!(c.phase, SAFE_STATE_PHASE, "{c:?}");
        assert_eq!(
            (c.rear_hip_torque, c.front_hip_torque, c.spine_torque),
            (0.0, 0.0, 0.0)
        );
        assert!(node.in_safe_state());
        assert!(
            node.firmware.schedule_mut().is_empty(),
            "the plan is cleared"
        );
        let st = node.firmware.status();
        assert_eq!(
            (st.safe_entries, st.safe_ticks, st.rejected_samples),
            (1, 1, 1)
        );
        // And left at the next good sample.
        let c = run_cycle(&mut node, &edited_cycle(1, |_| {}));
        assert!(c.phase != SAFE_STATE_PHASE && !node.in_safe_state());
    }

    #[test]
    fn cycle_commands_advance_the_counter_and_other_ticks_repeat_it() {
        let mut node = FirmwareNode::new(Firmware::new(&FirmwareConfig::default()));
        let counters = |bus: &Recorder, id: u16| -> Vec<(u64, u8)> {
            bus.0
                .iter()
                .enumerate()
                .filter(|(_, f)| f.standard_id() == id)
                .map(|(i, f)| (i as u64, f.bytes()[1] & 0x0F))
                .collect()
        };
        let mut bus = Recorder::default();
        for k in 0..210u8 {
            let now = u64::from(k) * 1000;
            for f in edited_cycle(k & 0x0F, |_| {}) {
                node.handle_frame(&f, now, &mut bus);
            }
            if k == 5 {
                node.control_tick(Trigger::ContactEvent, now + 300, &mut bus);
                node.control_tick(Trigger::Timer, now + 600, &mut bus);
            }
        }
        let commands = counters(&bus, MessageKind::MotorCommand.spec().id);
        assert_eq!(commands.len(), 212);
        let c: Vec<u8> = commands.iter().map(|(_, c)| *c).collect();
        assert_eq!(&c[..9], &[0, 1, 2, 3, 4, 5, 5, 5, 6]);
        // LegTargets: at power-up, then on the schedule (cycle 103, 203).
        let targets = counters(&bus, MessageKind::LegTargets.spec().id);
        assert_eq!(
            targets.iter().map(|(_, c)| *c).collect::<Vec<_>>(),
            [0, 1, 2]
        );
        let cycle_of = |at: u64| commands.iter().filter(|(i, _)| *i < at).count() - 2;
        assert_eq!(cycle_of(targets[1].0), 103);
        assert_eq!(cycle_of(targets[2].0), 203);
    }

    #[test]
    fn silence_gives_the_safe_state_2_5_ms_after_the_last_frame_and_no_stale_command() {
        let mut node = FirmwareNode::new(Firmware::new(&FirmwareConfig::default()));
        let mut bus = Recorder::default();
        for k in 0..10u8 {
            for f in edited_cycle(k, |_| {}) {
                node.handle_frame(&f, u64::from(k) * 1000, &mut bus);
            }
        }
        // Then nothing: the fallback timer runs at 10.5 ms (the frames of
        // 9 ms bridge it), 11.5 ms (safe), 12.5 ms.
        let mut t = 9000;
        while t < 13_000 {
            t += 100;
            if node.timer_due(t) {
                node.control_tick(Trigger::Timer, t, &mut bus);
            }
        }
        let phases: Vec<u8> = commands(&bus).iter().map(|c| c.phase).collect();
        assert_eq!(phases.len(), 13);
        assert!(
            phases[..11].iter().all(|p| *p != SAFE_STATE_PHASE),
            "{phases:?}"
        );
        assert_eq!(&phases[11..], &[SAFE_STATE_PHASE; 2]);
        assert_eq!(node.stats().max_safe_latency_us, 2500);
        assert_eq!(node.stats().max_safe_after_stale_us, 1000);
        assert_eq!(node.stats().stale_commands, 0);
    }

    #[test]
    fn late_timer_ticks_count_against_the_process_not_the_schedule() {
        let mut node = FirmwareNode::new(Firmware::new(&FirmwareConfig::default()));
        let mut bus = Recorder::default();
        for k in 0..10u8 {
            for f in edited_cycle(k, |_| {}) {
                node.handle_frame(&f, u64::from(k) * 1000, &mut bus);
            }
        }
        // The first timer tick runs on time (10.5 ms: the frames of 9 ms
        // still bridge it); the process gets the CPU for the second one
        // 1.4 ms after it is due.
        node.control_tick(Trigger::Timer, 10_500, &mut bus);
        assert!(!node.in_safe_state());
        node.control_tick(Trigger::Timer, 11_500 + 1400, &mut bus);
        assert!(node.in_safe_state());
        assert_eq!(node.stats().max_safe_latency_us, 3900);
        assert_eq!(node.stats().max_safe_after_stale_us, 1000);
    }

    #[test]
    fn a_late_frame_triggered_tick_counts_against_the_process_too() {
        let mut node = FirmwareNode::new(Firmware::new(&FirmwareConfig::default()));
        let mut bus = Recorder::default();
        for k in 0..10u8 {
            for f in edited_cycle(k, |_| {}) {
                node.handle_frame(&f, u64::from(k) * 1000, &mut bus);
            }
        }
        // Only the Imu of the next cycle comes, and the process takes it
        // 2 ms after the timer was due (10.5 ms): the tick sees the other
        // messages 3.5 ms old.
        let imu = *edited_cycle(10, |_| {})
            .last()
            .expect("the Imu ends a cycle");
        assert_eq!(
            node.handle_frame(&imu, 12_500, &mut bus),
            Some(Trigger::Cycle)
        );
        assert!(node.in_safe_state());
        assert_eq!(node.stats().max_safe_latency_us, 3500);
        assert_eq!(node.stats().max_safe_after_stale_us, 0);
    }

    /// A bus whose transmit queue is always full.
    struct Full;

    impl Can for Full {
        type Frame = CanFrame;
        type Error = core::convert::Infallible;

        fn transmit(&mut self, _: &CanFrame) -> nb::Result<Option<CanFrame>, Self::Error> {
            Err(nb::Error::WouldBlock)
        }

        fn receive(&mut self) -> nb::Result<CanFrame, Self::Error> {
            Err(nb::Error::WouldBlock)
        }
    }

    #[test]
    fn counters_saturate_instead_of_overflowing() {
        let mut node = FirmwareNode::new(Firmware::new(&FirmwareConfig::default()));
        let max = u32::MAX;
        node.stats = NodeStats {
            cycle_ticks: max,
            event_ticks: max,
            timer_ticks: max,
            stale: [max; canid_shared::protocol::MESSAGES.len()],
            transmit_failures: max,
            stale_commands: 0,
            max_safe_latency_us: 0,
            max_safe_after_stale_us: 0,
        };
        let mut bus = Recorder::default();
        for f in cycle(false) {
            node.handle_frame(&f, 0, &mut bus);
        }
        node.control_tick(Trigger::ContactEvent, 10, &mut bus);
        node.control_tick(Trigger::Timer, 5_000, &mut Full);
        let s = node.stats();
        assert_eq!(
            (s.cycle_ticks, s.event_ticks, s.timer_ticks),
            (max, max, max)
        );
        assert_eq!(s.transmit_failures, max);
        assert!(s.stale.iter().all(|&c| c == max));
    }
}
