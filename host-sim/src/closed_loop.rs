//! The firmware in closed loop with the simulator.
//!
//! At every control tick (1 kHz, the bus's control period) the simulator's
//! state is reduced to a [`SensorFrame`], the
//! sensor nodes encode it into CAN frames, the firmware receives them over a
//! [`FirmwareLink`] (in-process over a loopback bus, or another process over
//! SocketCAN), and the motor drivers apply the torques it sends back until
//! the next tick, as on a board. Every value crosses the same codec in every
//! mode, so tables and results are made with what the board will see. Ticks lie on the grid `k * period` from time 0; in
//! addition the firmware runs one tick the instant a contact switch changes
//! (the contact inputs raise an interrupt on the board), so stance control
//! starts at touchdown rather than up to a period later. Without it the
//! apex map would jump whenever an event crossed a tick, and Newton's method
//! could not settle on a fixed point.

use crate::effects::{add_noise, follow, LoopEffects, MOTOR_UPDATE};
use crate::link::{FirmwareLink, InProcess, LinkError, TickKind};
use crate::nodes::{Applied, MotorDrivers, SensorNodes};
pub use crate::planner_state::PlannerSnapshot;
use canid_firmware::{Firmware, FirmwareConfig, FirmwareNode};
use canid_firmware_host::started_firmware;
pub use canid_firmware_host::{HostNavigator, HostPlanner};
use canid_plant::apex::ApexState;
use canid_plant::model::{split, Actuation, Leg, Model, State};
use canid_plant::sensing::sense;
use canid_plant::simulation::{Advance, ContactEvent, Failure, Linkages, SimConfig, Simulator};
use canid_plant::terrain::Terrain;
use canid_shared::kinematics::Pose;
use canid_shared::protocol::{CanFrame, CONTROL_PERIOD_US};
use canid_shared::random::Random;
use canid_shared::{CommandFrame, ControllerId, SensorFrame, DOF};
use std::collections::VecDeque;

/// The control period, s (the bus's 1 kHz cycle).
pub const CONTROL_PERIOD: f64 = CONTROL_PERIOD_US as f64 * 1e-6;

/// One logged control tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickSample {
    /// Time, s.
    pub time: f64,
    /// State at the tick.
    pub x: State,
    /// The command computed at this tick.
    pub command: CommandFrame,
    /// Contact [rear, front].
    pub contact: [bool; 2],
    /// Ground force on [rear, front] toe at the tick, N.
    pub ground_forces: [[f64; 2]; 2],
    /// Active controller.
    pub controller: ControllerId,
    /// Firmware gait phase code.
    pub phase: u8,
    /// The in-process firmware's planner after this tick (`None` when the
    /// firmware runs in another process). Not in `trajectory.csv`, which
    /// must be the same over CAN; the animation prints it.
    pub planner: Option<PlannerSnapshot>,
}

/// What one apex-to-apex step did.
#[derive(Debug, Clone, PartialEq)]
pub struct StepRecord {
    /// The controller the firmware ran in this step's stances (reported
    /// at its first touchdown that is a foothold; without one, at its last
    /// periodic tick).
    pub controller: ControllerId,
    /// Start time (apex), s.
    pub start_time: f64,
    /// End time (next apex), s.
    pub end_time: f64,
    /// Full state at the start apex.
    pub start: State,
    /// Full state at the end apex.
    pub end: State,
    /// Touchdowns in this step, in order (not counting a toe meeting again
    /// the dent it has just left).
    pub footholds: Vec<ContactEvent>,
    /// Largest |f_x| / f_y seen at a tick in stance.
    pub max_friction_ratio: f64,
    /// The linkages at the end apex, which its section state does not
    /// hold: a restart from [`StepRecord::end_apex`] that continues this
    /// run takes them ([`apex_map_with_linkages`]).
    pub end_linkages: Linkages,
}

impl StepRecord {
    /// Apex-to-apex time, s.
    pub fn period(&self) -> f64 {
        self.end_time - self.start_time
    }

    /// Rear hip advance over the step, m (our step length).
    pub fn hip_advance(&self) -> f64 {
        let x1 = canid_shared::Coordinate::X1.index();
        self.end[x1] - self.start[x1]
    }

    /// The end apex in section coordinates.
    pub fn end_apex(&self) -> ApexState {
        ApexState::from_state(&self.end)
    }
}

/// Moved to [`crate::files`] (typed errors, bounded reads).
pub use crate::files::load_table;

/// One frame on the bus, for the candump log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoggedFrame {
    /// Simulated time, µs.
    pub time_us: u64,
    /// The frame.
    pub frame: CanFrame,
}

/// The closed loop.
pub struct ClosedLoop {
    /// The simulator.
    pub sim: Simulator,
    link: Box<dyn FirmwareLink>,
    next_tick: u64,
    held: Actuation,
    nodes: SensorNodes,
    /// The motor drivers.
    pub drivers: MotorDrivers,
    applied: Option<Applied>,
    frames: Vec<CanFrame>,
    answer: Vec<CanFrame>,
    /// Why the link failed, after a [`Failure::LinkLost`].
    pub link_error: Option<LinkError>,
    /// Logged ticks, when logging is on.
    pub trajectory: Option<Vec<TickSample>>,
    /// Every frame on the bus, when logging is on.
    pub bus_log: Option<Vec<LoggedFrame>>,
    /// Whether sample and command cross the CAN codec.
    codec: Codec,
    /// Latency, noise and motors ([`ClosedLoop::with_effects`]).
    effects: Option<Effects>,
}

/// The loop's effects and their state.
#[derive(Debug, Clone)]
struct Effects {
    spec: LoopEffects,
    /// The noise draws.
    draws: Random,
    /// The firmware's frames on their way to the drivers: when they
    /// arrive, µs, in order.
    in_flight: VecDeque<(u64, Vec<CanFrame>)>,
    /// The torques the motors give now, [rear hip, front hip, spine].
    torques: [f64; 3],
    /// When the motors' torques were last brought up to date, s.
    torques_at: f64,
    /// Whether the linkages were settled at the first command to arrive.
    settled: bool,
}

/// Whether the loop's sample and command cross the CAN codec.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Codec {
    /// As on the robot: every value in the protocol's fixed point.
    OnTheBus,
    /// The in-process firmware ticked with the sample in f32 and its
    /// command applied as computed (analysis only: [`apex_map_without_codec`]).
    Bypassed,
}

impl std::fmt::Debug for ClosedLoop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ClosedLoop")
            .field("time", &self.sim.state.time)
            .field("next_tick", &self.next_tick)
            .finish_non_exhaustive()
    }
}

impl ClosedLoop {
    /// A closed loop starting at time 0 at the apex state `start` (rear hip at
    /// x = 0), with the firmware in-process and `controller` in it for the
    /// first step.
    pub fn new(
        model: Model,
        terrain: Terrain,
        config: SimConfig,
        firmware: &FirmwareConfig,
        start: &ApexState,
        controller: ControllerId,
    ) -> ClosedLoop {
        let link = InProcess::new(started_firmware(firmware, controller, None));
        ClosedLoop::with_link(model, terrain, config, start, Box::new(link))
    }

    /// A closed loop over `link` (the firmware is on the other side).
    pub fn with_link(
        model: Model,
        terrain: Terrain,
        config: SimConfig,
        start: &ApexState,
        link: Box<dyn FirmwareLink>,
    ) -> ClosedLoop {
        ClosedLoop {
            sim: Simulator::new(model, terrain, config, 0.0, start.to_state(0.0)),
            link,
            next_tick: 0,
            held: Actuation::default(),
            nodes: SensorNodes::default(),
            drivers: MotorDrivers::default(),
            applied: None,
            frames: Vec::new(),
            answer: Vec::new(),
            link_error: None,
            trajectory: None,
            bus_log: None,
            codec: Codec::OnTheBus,
            effects: None,
        }
    }

    /// The same loop on a robot with `effects`: its sensor frames reach the
    /// bus `sensor_latency_us` after the state they report (with noise and
    /// bias on each signal), the drivers get the firmware's frames
    /// `command_latency_us` after it sent them, and the motors give their
    /// commands within their torque limits and bandwidths. The firmware is
    /// the same: it keeps its nominal model. With no effect at all the
    /// loop is this one, bit for bit.
    pub fn with_effects(mut self, effects: LoopEffects) -> ClosedLoop {
        if effects != LoopEffects::default() {
            self.effects = Some(Effects {
                draws: Random::new(effects.noise.seed),
                spec: effects,
                in_flight: VecDeque::new(),
                torques: [0.0; 3],
                torques_at: self.sim.state.time,
                settled: false,
            });
        }
        self
    }

    /// The same loop with the firmware ticked directly, with the sample in
    /// f32 and its command applied as computed: no CAN codec, so no fixed
    /// point. The ticks run when they would on the bus (each sensor cycle,
    /// and the contact events the leg sensors would send), but no frame is
    /// made, logged or checked. For analysis only: the map the codec
    /// quantizes, to tell its quantization from the dynamics'
    /// non-smoothness (the stability estimate's cross-check). Needs the
    /// firmware in this process: elsewhere every tick is a lost link.
    pub fn without_codec(mut self) -> ClosedLoop {
        self.codec = Codec::Bypassed;
        self
    }

    /// The firmware, when it runs in this process.
    pub fn firmware(&mut self) -> Option<&mut Firmware<HostPlanner>> {
        self.link.local_firmware().map(|n| &mut n.firmware)
    }

    /// The firmware's bus node, when it runs in this process.
    pub fn firmware_node(&mut self) -> Option<&mut FirmwareNode<HostPlanner>> {
        self.link.local_firmware()
    }

    /// Puts a navigator (mesh table and planner) into the in-process firmware.
    pub fn with_navigator(mut self, navigator: Box<HostNavigator>) -> ClosedLoop {
        if let Some(fw) = self.firmware() {
            fw.planner_mut().0 = Some(navigator);
        }
        self
    }

    /// The same loop starting with the linkages of the run its apex state
    /// came from ([`StepRecord::end_linkages`]) instead of settling them
    /// at the first command ([`Simulator::restore_linkages`]). Before the
    /// first step only.
    pub fn with_linkages(mut self, linkages: &Linkages) -> ClosedLoop {
        self.sim.restore_linkages(linkages);
        self
    }

    /// Turns per-tick logging on.
    pub fn with_trajectory(mut self) -> ClosedLoop {
        self.trajectory = Some(Vec::new());
        self
    }

    /// Turns the bus log on.
    pub fn with_bus_log(mut self) -> ClosedLoop {
        self.bus_log = Some(Vec::new());
        self
    }

    /// Opens the plant's energy ledger ([`canid_plant::ledger`]): the
    /// motors' and linkages' work and the dissipation from here on. It
    /// changes no trajectory.
    pub fn with_ledger(mut self) -> ClosedLoop {
        self.sim.open_ledger();
        self
    }

    /// The link's own report (timing, faults), if it has one.
    pub fn link_report(&self) -> Option<String> {
        self.link.report()
    }

    /// The in-process firmware's operator panel, if it has one.
    pub fn panel(&self) -> Option<&crate::panel::HostPanel> {
        self.link.panel()
    }

    fn tick_time(&self, k: u64) -> f64 {
        k as f64 * CONTROL_PERIOD
    }

    /// One control tick at the current time; `periodic` ticks advance the grid.
    /// On a loop [`ClosedLoop::with_effects`] the sample (with its noise)
    /// goes out `sensor_latency_us` later and the firmware's answer is put
    /// in flight to the drivers; otherwise the drivers get it at once.
    fn tick(&mut self, periodic: bool) -> Result<(), Failure> {
        let mut sample = sense(&self.sim);
        let mut sensor_latency_us = 0;
        if let Some(fx) = self.effects.as_mut() {
            if fx.spec.noise.is_active() {
                add_noise(&fx.spec.noise, &mut fx.draws, &mut sample);
            }
            sensor_latency_us = fx.spec.sensor_latency_us;
        }
        let now_us = whole_microseconds(self.sim.state.time);
        let sent_us = now_us + sensor_latency_us;
        self.frames.clear();
        let kind = if periodic {
            self.nodes
                .cycle_frames(&sample, self.next_tick, &mut self.frames);
            TickKind::Cycle
        } else {
            // The period before periodic tick `next_tick`.
            if !self
                .nodes
                .contact_event(&sample, self.next_tick, &mut self.frames)
            {
                return Ok(());
            }
            TickKind::ContactEvent
        };
        // A loop with effects always crosses the codec: its latency is the
        // bus's.
        if self.codec == Codec::Bypassed && self.effects.is_none() {
            return self.tick_without_codec(&sample, periodic);
        }
        self.answer.clear();
        if let Err(e) = self
            .link
            .exchange(&self.frames, kind, sent_us, &mut self.answer)
        {
            self.link_error = Some(e);
            return Err(Failure::LinkLost);
        }
        if let Some(log) = self.bus_log.as_mut() {
            for frame in self.frames.iter().chain(&self.answer) {
                log.push(LoggedFrame {
                    time_us: sent_us,
                    frame: *frame,
                });
            }
        }
        if let Some(fx) = self.effects.as_mut() {
            let arrives = sent_us + fx.spec.command_latency_us;
            fx.in_flight.push_back((arrives, self.answer.clone()));
            self.deliver(now_us);
        } else {
            for frame in &self.answer {
                self.drivers.receive(frame, now_us);
            }
            self.apply_drivers(now_us);
            if periodic && self.next_tick == 0 {
                // The start apex's linkages are at rest where the first
                // command's touchdown targets put them.
                self.sim.settle_linkages(&self.held);
            }
        }
        if let Some(log) = self.trajectory.as_mut() {
            let planner = self
                .link
                .local_firmware()
                .map(|node| PlannerSnapshot::of(&mut node.firmware));
            // Before a delayed first command arrives, the drivers have
            // applied nothing: zero torque, the safe state's phase.
            let applied = self.applied.unwrap_or(Applied {
                actuation: Actuation::default(),
                command: CommandFrame::default(),
                controller: ControllerId::PRIMARY,
                phase: canid_shared::protocol::SAFE_STATE_PHASE,
            });
            log.push(TickSample {
                time: self.sim.state.time,
                x: self.sim.state.x,
                command: applied.command,
                contact: self.sim.state.legs.map(|m| m.in_contact()),
                ground_forces: self.sim.ground_forces(),
                controller: applied.controller,
                phase: applied.phase,
                planner,
            });
        }
        if periodic {
            self.next_tick += 1;
        }
        Ok(())
    }

    /// The drivers' command at `now_us` becomes the one the joints hold.
    fn apply_drivers(&mut self, now_us: u64) -> Applied {
        let applied = self.drivers.applied(now_us);
        self.held = applied.actuation;
        self.applied = Some(applied);
        applied
    }

    /// The frames in flight that have arrived by `now_us` go to the
    /// drivers, which then apply the newest fresh command (or zero torque,
    /// when none is fresh).
    fn deliver(&mut self, now_us: u64) {
        let Some(fx) = self.effects.as_mut() else {
            return;
        };
        while let Some((arrives, frames)) = fx.in_flight.front() {
            if *arrives > now_us {
                break;
            }
            for frame in frames {
                self.drivers.receive(frame, *arrives);
            }
            fx.in_flight.pop_front();
        }
        let applied = self.apply_drivers(now_us);
        if let Some(fx) = self.effects.as_mut() {
            if !fx.settled && applied.command.rear_leg_target != 0.0 {
                // The start apex's linkages are at rest where the first
                // command to arrive puts them.
                fx.settled = true;
                self.sim.settle_linkages(&self.held);
            }
        }
    }

    /// When the loop must stop next for its effects: a frame's arrival at
    /// the drivers, or a lagging motor's update; `None` without effects.
    fn next_effect_time(&self) -> Option<f64> {
        let fx = self.effects.as_ref()?;
        let arrival = fx.in_flight.front().map(|(t, _)| *t as f64 * 1e-6);
        let motors = fx.spec.motors_lag().then_some(fx.torques_at + MOTOR_UPDATE);
        match (arrival, motors) {
            (Some(a), Some(m)) => Some(a.min(m)),
            (a, m) => a.or(m),
        }
    }

    /// What the joints get: the drivers' torques through the motors
    /// (limit, lag), brought up to the current time.
    fn actuation(&mut self) -> Actuation {
        let now = self.sim.state.time;
        let Some(fx) = self.effects.as_mut() else {
            return self.held;
        };
        let commanded = [self.held.rear_hip, self.held.front_hip, self.held.spine];
        let dt = now - fx.torques_at;
        for j in 0..3 {
            fx.torques[j] = follow(&fx.spec.motors[j], fx.torques[j], commanded[j], dt);
        }
        fx.torques_at = now;
        Actuation {
            rear_hip: fx.torques[0],
            front_hip: fx.torques[1],
            spine: fx.torques[2],
            leg_targets: self.held.leg_targets,
        }
    }

    /// A tick of [`ClosedLoop::without_codec`]: the firmware's command for
    /// `sample`, applied as computed until the next tick.
    fn tick_without_codec(&mut self, sample: &SensorFrame, periodic: bool) -> Result<(), Failure> {
        let Some(node) = self.link.local_firmware() else {
            return Err(Failure::LinkLost);
        };
        let command = node.firmware.tick(sample);
        let status = node.firmware.status();
        let actuation = Actuation {
            rear_hip: f64::from(command.rear_hip_torque),
            front_hip: f64::from(command.front_hip_torque),
            spine: f64::from(command.spine_torque),
            leg_targets: [
                f64::from(command.rear_leg_target),
                f64::from(command.front_leg_target),
            ],
        };
        self.held = actuation;
        self.applied = Some(Applied {
            actuation,
            command,
            controller: status.controller,
            phase: status.phase.code(),
        });
        if periodic {
            self.next_tick += 1;
        }
        Ok(())
    }

    /// The controller the firmware reported last.
    pub fn reported_controller(&self) -> ControllerId {
        self.applied
            .map(|a| a.controller)
            .unwrap_or(ControllerId::PRIMARY)
    }

    /// Runs from the current apex to the next one.
    pub fn run_step(&mut self) -> Result<StepRecord, Failure> {
        let start_time = self.sim.state.time;
        let start = self.sim.state.x;
        self.sim.contact_log.clear();
        self.sim.slip_log.clear();
        // The controller the firmware reported at the step's first
        // touchdown: the one that runs its stances. The firmware switches
        // on its own apex detection from quantized sensors, which can come
        // a tick after the simulator's exact apex (so the first tick may
        // still report the previous step's) or, in a stance whose toe
        // chatters, milliseconds before it (so the last tick may report
        // the next step's). Without a touchdown, the last tick's.
        let mut controller = None;
        let mut stance_controller = None;
        let mut max_friction_ratio: f64 = 0.0;
        loop {
            if self.sim.state.time >= self.tick_time(self.next_tick) {
                self.tick(true)?;
                controller = Some(self.reported_controller());
                // Friction use is judged where the toe carries real load
                // (over a tenth of body weight), not in the first microseconds.
                let load = 0.1 * self.sim.model.params.total_mass() * self.sim.model.params.gravity;
                for f in self.sim.ground_forces() {
                    if f[1] > load {
                        max_friction_ratio = max_friction_ratio.max(f[0].abs() / f[1]);
                    }
                }
            }
            let tick = self.tick_time(self.next_tick);
            let until = self.next_effect_time().map_or(tick, |t| t.min(tick));
            let actuation = if self.effects.is_some() {
                self.actuation()
            } else {
                self.held
            };
            match self.sim.advance(until, &actuation)? {
                Advance::Reached => {
                    if until < tick {
                        // An arrival or a motor update, not a tick.
                        self.deliver(whole_microseconds(self.sim.state.time));
                    }
                }
                // The simulator bounds how many of these come at one instant.
                Advance::ContactChange => {
                    self.tick(false)?;
                    // The event just logged. A toe meeting again the dent
                    // it has just left (a chattering stance running on past
                    // an apex) starts no stance of this step.
                    if stance_controller.is_none()
                        && self.sim.contact_log.last().is_some_and(|e| e.is_foothold())
                    {
                        stance_controller = Some(self.reported_controller());
                    }
                }
                Advance::Apex => break,
            }
            if self.sim.state.time - start_time > self.sim.config.step_time_limit {
                return Err(Failure::NoApex {
                    limit: self.sim.config.step_time_limit,
                });
            }
        }
        // A toe meeting the dent it has just left is no new foothold.
        let footholds = self
            .sim
            .contact_log
            .iter()
            .filter(|e| e.is_foothold())
            .copied()
            .collect();
        Ok(StepRecord {
            controller: stance_controller
                .or(controller)
                .unwrap_or(self.reported_controller()),
            start_time,
            end_time: self.sim.state.time,
            start,
            end: self.sim.state.x,
            footholds,
            max_friction_ratio,
            end_linkages: self.sim.linkages(),
        })
    }
}

/// Simulated time in whole microseconds (the bus's clock).
fn whole_microseconds(time: f64) -> u64 {
    (time * 1e6).round().max(0.0) as u64
}

/// The apex-to-apex map P(x; u): one step from the apex `start` under
/// `controller`, ticks starting at the apex, the firmware in-process over
/// the loopback bus.
///
/// The linkages start settled where the first command puts them
/// ([`Simulator::settle_linkages`]): right for an apex no ramp reaches, not
/// for one a retraction or an extension is still under way at; a restart
/// that continues a run takes its linkages ([`apex_map_with_linkages`]).
pub fn apex_map(
    model: &Model,
    config: &SimConfig,
    firmware: &FirmwareConfig,
    controller: ControllerId,
    start: &ApexState,
) -> Result<StepRecord, Failure> {
    apex_map_with_linkages(model, config, firmware, controller, start, None)
}

/// [`apex_map`] from an apex with the linkages the run that reached it had
/// there ([`StepRecord::end_linkages`]); `None` settles them, as
/// [`apex_map`] does.
pub fn apex_map_with_linkages(
    model: &Model,
    config: &SimConfig,
    firmware: &FirmwareConfig,
    controller: ControllerId,
    start: &ApexState,
    linkages: Option<&Linkages>,
) -> Result<StepRecord, Failure> {
    apex_map_on(
        model,
        config,
        firmware,
        controller,
        start,
        linkages,
        &LoopEffects::default(),
    )
}

/// [`apex_map_with_linkages`] on a loop with `effects` (latency, noise,
/// motors): a robot unlike the firmware's model, for the mesh's sampled
/// starts under plant draws. The latency starts empty at the apex: the
/// first command reaches the joints that long after it.
pub fn apex_map_on(
    model: &Model,
    config: &SimConfig,
    firmware: &FirmwareConfig,
    controller: ControllerId,
    start: &ApexState,
    linkages: Option<&Linkages>,
    effects: &LoopEffects,
) -> Result<StepRecord, Failure> {
    if !start.is_finite() {
        return Err(Failure::NonFinite);
    }
    let mut cl = ClosedLoop::new(
        model.clone(),
        Terrain::flat(),
        *config,
        firmware,
        start,
        controller,
    )
    .with_effects(effects.clone());
    if let Some(linkages) = linkages {
        cl = cl.with_linkages(linkages);
    }
    cl.run_step()
}

/// [`apex_map`] without the CAN codec ([`ClosedLoop::without_codec`]):
/// the firmware's f32 sample and command, no fixed point. Analysis only.
pub fn apex_map_without_codec(
    model: &Model,
    config: &SimConfig,
    firmware: &FirmwareConfig,
    controller: ControllerId,
    start: &ApexState,
) -> Result<StepRecord, Failure> {
    if !start.is_finite() {
        return Err(Failure::NonFinite);
    }
    ClosedLoop::new(
        model.clone(),
        Terrain::flat(),
        *config,
        firmware,
        start,
        controller,
    )
    .without_codec()
    .run_step()
}

/// Horizontal COM velocity of a state (constant in flight), m/s.
pub fn com_velocity(model: &Model, x: &State) -> [f64; 2] {
    let (q, qd) = split(x);
    model.kinematics.com_velocity(&q, &qd)
}

/// COM position of a state, m.
pub fn com_position(model: &Model, x: &State) -> [f64; 2] {
    let (q, _) = split(x);
    model.kinematics.com_position(&q)
}

/// Hip height of the given leg's hip, m.
pub fn hip_height(model: &Model, x: &State, leg: Leg) -> f64 {
    let q: [f64; DOF] = split(x).0;
    model.kinematics.hips[leg.index()].position(&Pose::new(&q))[1]
}
