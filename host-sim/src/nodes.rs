//! The simulator's side of the bus: the sensor nodes (IMU, hip encoders, leg
//! sensors, state estimator, terrain sensor) that turn the simulated robot
//! into frames, and the motor drivers that turn received commands into
//! torques, with the same checks and watchdog the firmware has.

use canid_plant::model::Actuation;
use canid_shared::protocol::sensor::{sensor_message, SENSOR_CYCLE_ORDER};
use canid_shared::protocol::stream::SendCounter;
use canid_shared::protocol::{
    CanFrame, Inbox, LinkStats, Message, MessageKind, Node, MESSAGES, SAFE_STATE_PHASE,
};
use canid_shared::{CommandFrame, ControllerId, SensorFrame};

/// The sensor nodes' transmit side.
#[derive(Debug, Clone, Default)]
pub struct SensorNodes {
    counters: [SendCounter; MESSAGES.len()],
    /// The control period (its grid index) of the last contact-event frame.
    last_event_period: Option<u64>,
}

impl SensorNodes {
    /// The next frame of `kind` for the sample `s`. A periodic frame takes
    /// the message's next counter; a contact-event frame repeats the
    /// counter of the period it is sent in (protocol version 2, see
    /// `canid_shared::protocol::stream`).
    fn encode(
        &mut self,
        kind: MessageKind,
        s: &SensorFrame,
        contact_event: bool,
    ) -> Option<CanFrame> {
        let message = sensor_message(kind, s, contact_event)?;
        let counter = &mut self.counters[kind.index()];
        Some(message.encode(if contact_event {
            counter.event()
        } else {
            counter.periodic()
        }))
    }

    /// The frames of periodic sensor cycle `cycle` for the sample `s`. In
    /// cycle 0 every node sends (its first frame after power-up); after that
    /// each message follows its period and offset, from one period after
    /// power-up on (so two frames of a message are never closer than its
    /// period: the terrain sensor's next frame after cycle 0 is in cycle
    /// 21, not 1).
    pub fn cycle_frames(&mut self, s: &SensorFrame, cycle: u64, out: &mut Vec<CanFrame>) {
        for kind in SENSOR_CYCLE_ORDER {
            if kind.spec().transmission.due_after_power_up(cycle) {
                out.extend(self.encode(kind, s, false));
            }
        }
    }

    /// The leg sensors' out-of-cycle frame at a contact switch edge in the
    /// control period `period` (the grid interval `[period, period + 1)` ms);
    /// false when none goes out. The bus has room for one event frame per
    /// cycle (`bus_load::contact_event_bits`), so the node sends at most one
    /// per period: a later edge in the same period is reported by the next
    /// cycle's LegSensors frame. This also bounds how fast a chattering
    /// contact switch can flip the firmware between its stance and swing
    /// laws.
    pub fn contact_event(&mut self, s: &SensorFrame, period: u64, out: &mut Vec<CanFrame>) -> bool {
        if self.last_event_period == Some(period) {
            return false;
        }
        self.last_event_period = Some(period);
        out.extend(self.encode(MessageKind::LegSensors, s, true));
        true
    }
}

/// The motor drivers' counters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DriverStats {
    /// Ticks at which the drivers had no fresh command and applied zero torque.
    pub safe_ticks: u32,
    /// Commands received flagged as the firmware's safe state.
    pub firmware_safe_commands: u32,
}

/// What the drivers apply at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Applied {
    /// Torques and targets for the model.
    pub actuation: Actuation,
    /// The same in the firmware's terms (as decoded from the bus).
    pub command: CommandFrame,
    /// The controller the firmware reported.
    pub controller: ControllerId,
    /// The firmware's phase code (3: its safe state, or no fresh command).
    pub phase: u8,
}

/// The three motor drivers: they apply the newest MotorCommand while it is
/// fresh (1.5 ms, so one lost command is bridged), and zero torque after;
/// the swing targets stay as last received.
#[derive(Debug, Clone)]
pub struct MotorDrivers {
    inbox: Inbox,
    last_controller: ControllerId,
    /// Counters.
    pub stats: DriverStats,
}

impl Default for MotorDrivers {
    fn default() -> Self {
        MotorDrivers {
            inbox: Inbox::for_receivers(&[
                Node::RearHipDriver,
                Node::FrontHipDriver,
                Node::SpineDriver,
            ]),
            last_controller: ControllerId::PRIMARY,
            stats: DriverStats::default(),
        }
    }
}

impl MotorDrivers {
    /// Checks and keeps one received frame.
    pub fn receive(&mut self, frame: &CanFrame, now_us: u64) -> Option<Message> {
        let received = self.inbox.accept_frame(frame, now_us).ok()?;
        if let Message::MotorCommand(c) = received.message {
            if c.phase == SAFE_STATE_PHASE {
                self.stats.firmware_safe_commands =
                    self.stats.firmware_safe_commands.saturating_add(1);
            }
        }
        Some(received.message)
    }

    /// What the checks accepted and refused.
    pub fn link_stats(&self) -> LinkStats {
        self.inbox.stats
    }

    /// What the drivers apply from `now_us` on.
    pub fn applied(&mut self, now_us: u64) -> Applied {
        let targets = self.latest_targets();
        let command = match self.inbox.fresh(MessageKind::MotorCommand, now_us) {
            Some(Message::MotorCommand(c)) => Some(*c),
            _ => None,
        };
        let (torques, phase) = match command {
            Some(c) => {
                if let Ok(id) = ControllerId::new(c.controller) {
                    self.last_controller = id;
                }
                (
                    [c.rear_hip_torque, c.front_hip_torque, c.spine_torque],
                    c.phase,
                )
            }
            None => {
                self.stats.safe_ticks = self.stats.safe_ticks.saturating_add(1);
                ([0.0; 3], SAFE_STATE_PHASE)
            }
        };
        let command = CommandFrame {
            rear_hip_torque: torques[0],
            front_hip_torque: torques[1],
            spine_torque: torques[2],
            rear_leg_target: targets[0],
            front_leg_target: targets[1],
        };
        Applied {
            actuation: Actuation {
                rear_hip: f64::from(torques[0]),
                front_hip: f64::from(torques[1]),
                spine: f64::from(torques[2]),
                leg_targets: [f64::from(targets[0]), f64::from(targets[1])],
            },
            command,
            controller: self.last_controller,
            phase,
        }
    }

    fn latest_targets(&self) -> [f32; 2] {
        match self.inbox.latest(MessageKind::LegTargets) {
            Some(Message::LegTargets(t)) => [t.rear, t.front],
            _ => [0.0, 0.0],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use canid_shared::protocol::MotorCommand;
    use canid_shared::TerrainAhead;

    #[test]
    fn periodic_frames_advance_the_counter_and_events_repeat_it() {
        let mut nodes = SensorNodes::default();
        let s = SensorFrame::default();
        let mut frames = Vec::new();
        let mut terrain_cycles = Vec::new();
        for cycle in 0..45 {
            frames.clear();
            nodes.cycle_frames(&s, cycle, &mut frames);
            let id = MessageKind::TerrainAhead.spec().id;
            if frames.iter().any(|f| f.standard_id() == id) {
                terrain_cycles.push(cycle);
            }
        }
        // Never two terrain frames within its 20 ms period.
        assert_eq!(terrain_cycles, [0, 21, 41]);
        let beyond_id = MessageKind::TerrainBeyond.spec().id;
        let mut nodes = SensorNodes::default();
        let gap = |d: f32| TerrainAhead {
            distance_to_near_edge: d,
            width: 0.2,
            gap_number: 1,
        };
        let mut beyond = Vec::new();
        for cycle in 0..30 {
            // The view moves every cycle; each TerrainBeyond frame reports
            // its own cycle's reading (the firmware ages it by its own age).
            let s = SensorFrame {
                terrain_beyond: Some(gap(cycle as f32)),
                ..SensorFrame::default()
            };
            frames.clear();
            nodes.cycle_frames(&s, cycle, &mut frames);
            for f in frames.iter().filter(|f| f.standard_id() == beyond_id) {
                let Ok(r) = Message::decode(f) else {
                    panic!("decodes")
                };
                let Message::TerrainBeyond(Some(t)) = r.message else {
                    panic!("a gap")
                };
                beyond.push((cycle, t.distance_to_near_edge.round()));
            }
        }
        assert_eq!(beyond, [(0, 0.0), (25, 25.0)]);
        let counter = |f: &CanFrame| f.bytes()[1] & 0x0F;
        let legs = |frames: &[CanFrame]| {
            *frames
                .iter()
                .find(|f| f.standard_id() == MessageKind::LegSensors.spec().id)
                .unwrap()
        };
        let last = counter(&legs(&frames));
        let mut event = Vec::new();
        // An edge in the period before cycle 45 goes out with the period's
        // counter; a second edge in the same period waits for the cycle.
        assert!(nodes.contact_event(&s, 45, &mut event));
        assert!(!nodes.contact_event(&s, 45, &mut event));
        assert_eq!(event.iter().map(counter).collect::<Vec<_>>(), [last]);
        frames.clear();
        nodes.cycle_frames(&s, 45, &mut frames);
        assert_eq!(counter(&legs(&frames)), (last + 1) & 0x0F);
    }

    #[test]
    fn counters_saturate_instead_of_overflowing() {
        let mut drivers = MotorDrivers {
            stats: DriverStats {
                safe_ticks: u32::MAX,
                firmware_safe_commands: u32::MAX,
            },
            ..MotorDrivers::default()
        };
        let safe = Message::MotorCommand(MotorCommand {
            phase: SAFE_STATE_PHASE,
            ..MotorCommand::default()
        });
        assert!(drivers.receive(&safe.encode(0), 0).is_some());
        drivers.applied(10_000);
        assert_eq!(drivers.stats.safe_ticks, u32::MAX);
        assert_eq!(drivers.stats.firmware_safe_commands, u32::MAX);
    }
}
