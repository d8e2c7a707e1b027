//! The firmware in closed loop with the simulator, in-process.
//!
//! At every control tick (default 1 kHz) the simulator's state is reduced to a
//! [`SensorFrame`](canid_shared::SensorFrame), handed to the firmware through
//! its [`RobotLink`] boundary, and the returned command is held until the next
//! tick, as on a board. Ticks lie on the grid `k * period` from time 0; in
//! addition the firmware runs one tick the instant a contact switch changes
//! (the contact inputs raise an interrupt on the board), so stance control
//! starts at touchdown rather than up to a period later. Without it the
//! apex map would jump whenever an event crossed a tick, and Newton's method
//! could not settle on a fixed point.

use crate::apex::ApexState;
use crate::model::{split, Actuation, Leg, Model, State};
use crate::sensing::sense;
use crate::simulation::{Advance, ContactEvent, Failure, LegMode, SimConfig, Simulator};
use crate::terrain::Terrain;
use canid_firmware::{
    ApexObservation, ApexPlanner, ControllerSchedule, Firmware, FirmwareConfig, Navigator,
    RobotLink,
};
use canid_shared::kinematics::Pose;
use canid_shared::mesh_table::MeshTable;
use canid_shared::{CommandFrame, ControllerId, SensorFrame, DOF};

/// The default control rate, Hz.
pub const DEFAULT_CONTROL_RATE_HZ: f64 = 1000.0;

/// The in-process link: one sample in, one command out, per tick.
#[derive(Debug, Clone, Default)]
pub struct InProcessLink {
    sample: Option<SensorFrame>,
    command: Option<CommandFrame>,
}

impl RobotLink for InProcessLink {
    fn receive_sensors(&mut self) -> Option<SensorFrame> {
        self.sample.take()
    }

    fn send_command(&mut self, command: &CommandFrame) {
        self.command = Some(*command);
    }
}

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
}

/// What one apex-to-apex step did.
#[derive(Debug, Clone, PartialEq)]
pub struct StepRecord {
    /// The controller the firmware ran in this step.
    pub controller: ControllerId,
    /// Start time (apex), s.
    pub start_time: f64,
    /// End time (next apex), s.
    pub end_time: f64,
    /// Full state at the start apex.
    pub start: State,
    /// Full state at the end apex.
    pub end: State,
    /// Touchdowns in this step, in order.
    pub footholds: Vec<ContactEvent>,
    /// Largest |f_x| / f_y seen at a tick in stance.
    pub max_friction_ratio: f64,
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

/// The navigator the host runs inside the firmware (search room for 16384 nodes).
pub type HostNavigator = Navigator<'static, 16384>;

/// The firmware's planner on the host: a boxed navigator, or none.
#[derive(Default)]
pub struct HostPlanner(pub Option<Box<HostNavigator>>);

impl ApexPlanner for HostPlanner {
    fn at_apex(
        &mut self,
        observation: &ApexObservation,
        schedule: &mut ControllerSchedule,
    ) -> bool {
        match self.0.as_deref_mut() {
            Some(n) => n.at_apex(observation, schedule),
            None => false,
        }
    }
}

impl std::fmt::Debug for HostPlanner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.0 {
            Some(n) => write!(
                f,
                "HostPlanner({} nodes, {:?})",
                n.table().node_count(),
                n.stats
            ),
            None => write!(f, "HostPlanner(none)"),
        }
    }
}

/// Reads a mesh table for the lifetime of the process (a tool loads one
/// table and keeps it, as a board keeps it in flash).
pub fn load_table(path: &std::path::Path) -> Result<MeshTable<'static>, crate::SimError> {
    let bytes = std::fs::read(path).map_err(|e| crate::SimError::Io {
        path: path.into(),
        message: e.to_string(),
        hint: "make it with `cargo run --release -p canid-mesh-tables -- mesh`",
    })?;
    let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
    MeshTable::parse(bytes).map_err(|e| crate::SimError::Format {
        path: path.into(),
        message: e.to_string(),
    })
}

/// The closed loop.
#[derive(Debug)]
pub struct ClosedLoop {
    /// The simulator.
    pub sim: Simulator,
    /// The firmware.
    pub firmware: Firmware<HostPlanner>,
    /// Control period, s.
    pub control_period: f64,
    next_tick: u64,
    held: Actuation,
    link: InProcessLink,
    /// Logged ticks, when logging is on.
    pub trajectory: Option<Vec<TickSample>>,
}

impl ClosedLoop {
    /// A closed loop starting at time 0 at the apex state `start` (rear hip at
    /// x = 0), with `controller` in the firmware for the first step.
    pub fn new(
        model: Model,
        terrain: Terrain,
        config: SimConfig,
        firmware: &FirmwareConfig,
        start: &ApexState,
        controller: ControllerId,
        control_rate_hz: f64,
    ) -> ClosedLoop {
        let mut fw = Firmware::with_planner(firmware, HostPlanner(None));
        fw.start_at_apex(controller);
        ClosedLoop {
            sim: Simulator::new(model, terrain, config, 0.0, start.to_state(0.0)),
            firmware: fw,
            control_period: 1.0 / control_rate_hz,
            next_tick: 0,
            held: Actuation::default(),
            link: InProcessLink::default(),
            trajectory: None,
        }
    }

    /// Puts a navigator (mesh table and planner) into the firmware.
    pub fn with_navigator(mut self, navigator: Box<HostNavigator>) -> ClosedLoop {
        self.firmware.planner_mut().0 = Some(navigator);
        self
    }

    /// Turns per-tick logging on.
    pub fn with_trajectory(mut self) -> ClosedLoop {
        self.trajectory = Some(Vec::new());
        self
    }

    fn tick_time(&self, k: u64) -> f64 {
        k as f64 * self.control_period
    }

    /// One control tick at the current time; `periodic` ticks advance the grid.
    fn tick(&mut self, periodic: bool) {
        self.link.sample = Some(sense(&self.sim));
        self.firmware.service(&mut self.link);
        let command = self.link.command.take().unwrap_or_default();
        self.held = Actuation {
            rear_hip: command.rear_hip_torque as f64,
            front_hip: command.front_hip_torque as f64,
            spine: command.spine_torque as f64,
            leg_targets: [
                command.rear_leg_target as f64,
                command.front_leg_target as f64,
            ],
        };
        if let Some(log) = self.trajectory.as_mut() {
            let status = self.firmware.status();
            log.push(TickSample {
                time: self.sim.state.time,
                x: self.sim.state.x,
                command,
                contact: self
                    .sim
                    .state
                    .legs
                    .map(|m| matches!(m, LegMode::Stance { .. })),
                ground_forces: self.sim.ground_forces(&self.held),
                controller: status.controller,
                phase: status.phase.code(),
            });
        }
        if periodic {
            self.next_tick += 1;
        }
    }

    /// Runs from the current apex to the next one.
    pub fn run_step(&mut self) -> Result<StepRecord, Failure> {
        let start_time = self.sim.state.time;
        let start = self.sim.state.x;
        self.sim.contact_log.clear();
        let mut controller = None;
        let mut max_friction_ratio: f64 = 0.0;
        // Contact changes at one instant: a few are physical (both toes, a
        // touchdown at a clearance edge); more is chattering.
        let mut same_instant = (f64::NAN, 0u32);
        loop {
            if self.sim.state.time >= self.tick_time(self.next_tick) {
                self.tick(true);
                controller.get_or_insert(self.firmware.status().controller);
                // Friction use is judged where the toe carries real load
                // (over a tenth of body weight), not in the first microseconds.
                let load = 0.1 * self.sim.model.params.total_mass() * self.sim.model.params.gravity;
                for f in self.sim.ground_forces(&self.held) {
                    if f[1] > load {
                        max_friction_ratio = max_friction_ratio.max(f[0].abs() / f[1]);
                    }
                }
            }
            let until = self.tick_time(self.next_tick);
            match self.sim.advance(until, &self.held)? {
                Advance::Reached => {}
                Advance::ContactChange => {
                    let now = self.sim.state.time;
                    same_instant = if now == same_instant.0 {
                        (now, same_instant.1 + 1)
                    } else {
                        (now, 1)
                    };
                    if same_instant.1 > 8 {
                        return Err(Failure::EventStorm);
                    }
                    self.tick(false);
                }
                Advance::Apex => break,
            }
            if self.sim.state.time - start_time > self.sim.config.step_time_limit {
                return Err(Failure::NoApex {
                    limit: self.sim.config.step_time_limit,
                });
            }
        }
        let footholds = self
            .sim
            .contact_log
            .iter()
            .filter(|e| e.touchdown)
            .copied()
            .collect();
        Ok(StepRecord {
            controller: controller.unwrap_or(self.firmware.status().controller),
            start_time,
            end_time: self.sim.state.time,
            start,
            end: self.sim.state.x,
            footholds,
            max_friction_ratio,
        })
    }
}

/// The apex-to-apex map P(x; u): one step from the apex `start` under
/// `controller`, ticks starting at the apex.
pub fn apex_map(
    model: &Model,
    config: &SimConfig,
    firmware: &FirmwareConfig,
    controller: ControllerId,
    start: &ApexState,
    control_rate_hz: f64,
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
        control_rate_hz,
    );
    cl.run_step()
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
