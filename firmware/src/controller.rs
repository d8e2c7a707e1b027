//! The [`Firmware`]: one control tick from a sensor sample to a motor command.

use crate::feedback::ApexFeedback;
use crate::leg::SwingControl;
use crate::navigator::{ApexObservation, ApexPlanner, NoPlanner};
use crate::planner::{Gap, GapTask, RECENT_STEPS};
use crate::schedule::ControllerSchedule;
use crate::spine::SpineControl;
use crate::stance::force_direction_torque;
use crate::{FirmwareError, RobotLink};
use canid_shared::kinematics::{Kinematics, Pose};
use canid_shared::params::within_clearance_window;
use canid_shared::phase::{GaitPhase, PhaseMachine};
use canid_shared::protocol::{CONTROL_PERIOD_US, MAX_TORQUE};
use canid_shared::{
    ApexState, CommandFrame, ControlGains, ControllerId, ModelParams, SensorFrame, TerrainAhead,
    APEX_DIM, DOF,
};

/// What the firmware is built from: the model it controls, its gains, and
/// the apex feedback, if any (none by default).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FirmwareConfig {
    /// Model parameters (masses, springs, geometry).
    pub params: ModelParams,
    /// Control gains.
    pub gains: ControlGains,
    /// Step-to-step feedback at each apex; `None` runs the paper's
    /// controllers as they are.
    pub feedback: Option<ApexFeedback>,
    /// The loop's delay the firmware is told, s: from the sensors' state to
    /// the firmware's frame plus from its command to the torque at the
    /// joint. 0 (the default) runs the paper's gains exactly. Above 0 the
    /// spine law (eq. 24) is evaluated with [`SpineControl::for_delay`]'s
    /// inertia and the swing legs' natural frequency (eq. 26) is kept
    /// under [`SWING_DELAY_PHASE`] over the delay.
    pub loop_latency: f64,
}

/// The swing legs' natural frequency times the loop delay (with the tick's
/// hold) at most, rad, for a configured [`FirmwareConfig::loop_latency`]:
/// at the damping ratio of 1 the PD crosses over near 2 wn, so this keeps
/// about 30 deg of its 76 deg phase margin.
pub const SWING_DELAY_PHASE: f64 = 0.41;

/// Telemetry: what the firmware is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FirmwareStatus {
    /// The controller of the current step.
    pub controller: ControllerId,
    /// The gait phase.
    pub phase: GaitPhase,
    /// Apexes seen since start.
    pub apex_count: u32,
    /// Ticks served.
    pub ticks: u32,
    /// Sensor samples refused (non-finite values).
    pub rejected_samples: u32,
    /// Ticks with no valid sensor sample (safe state commanded).
    pub missing_samples: u32,
    /// Ticks at which a computed torque exceeded the actuators' range
    /// ([`MAX_TORQUE`]) and was limited to it.
    pub saturated_ticks: u32,
    /// True while the last tick commanded the safe state.
    pub safe_state: bool,
    /// Ticks that commanded the safe state (no sample, a refused one, or
    /// the emergency stop).
    pub safe_ticks: u32,
    /// True while the emergency stop is asserted
    /// ([`Firmware::set_emergency_stop`]).
    pub emergency_stop: bool,
    /// Ticks that commanded the safe state for the emergency stop.
    pub emergency_stop_ticks: u32,
    /// Times the safe state was entered.
    pub safe_entries: u32,
    /// Terrain reports with a non-finite number, taken as no gap in view.
    pub bad_terrain: u32,
    /// Ticks whose report of the gap beyond the next did not pair with the
    /// next gap's (numbered for another gap, starting before it, or no next
    /// gap reported): the gap beyond is then left out until the two agree.
    pub unpaired_terrain: u32,
}

/// True when `beyond` reports the gap after `next`: numbered after it, and
/// not starting before it.
fn follows(next: &TerrainAhead, beyond: &TerrainAhead) -> bool {
    next.is_followed_by(beyond) && beyond.distance_to_near_edge >= next.distance_to_near_edge
}

/// One leg's spring as the firmware models it, with the 4-bar linkage that
/// shortens its rest length in swing (paper Sec. IV-A).
#[derive(Debug, Clone, Copy, PartialEq)]
struct LegSpring {
    stiffness: f32,
    damping: f32,
    rest_length: f32,
    retracted_rest_length: f32,
    clearance_window: f32,
    /// In contact at the last tick.
    in_contact: bool,
    /// The 4-bar had the leg extended when it touched down.
    extended_at_touchdown: bool,
}

impl LegSpring {
    /// The ground force this leg carries along itself: the radial force of
    /// eq. (15) (positive in compression) about the rest length the leg
    /// touched down with, or 0 for a leg in the air, whose spring pushes
    /// only its own toe.
    fn ground_force(
        &mut self,
        contact: bool,
        length: f32,
        rate: f32,
        angle: f32,
        target: f32,
    ) -> f32 {
        if contact && !self.in_contact {
            // The 4-bar keeps the rest length it had at touchdown through
            // the stance: extended within the clearance window.
            self.extended_at_touchdown =
                within_clearance_window(angle, target, self.clearance_window);
        }
        self.in_contact = contact;
        if !contact {
            return 0.0;
        }
        let rest = if self.extended_at_touchdown {
            self.rest_length
        } else {
            self.retracted_rest_length
        };
        -self.stiffness * (length - rest) - self.damping * rate
    }
}

/// The configuration q a sensor sample gives, with the rear hip at x = 0
/// (the horizontal position enters no velocity and no control law).
fn configuration(s: &SensorFrame) -> [f32; DOF] {
    [
        s.rear_leg_angle(),
        s.rear_body_angle,
        s.front_body_angle,
        s.front_leg_angle(),
        s.rear_leg_length,
        s.front_leg_length,
        0.0,
        s.hip_height,
    ]
}

/// The generalized velocities qdot a sensor sample gives.
fn rates(s: &SensorFrame) -> [f32; DOF] {
    [
        s.rear_leg_rate_abs(),
        s.rear_body_rate,
        s.front_body_rate,
        s.front_leg_rate_abs(),
        s.rear_leg_rate,
        s.front_leg_rate,
        s.hip_velocity_x,
        s.hip_velocity_y,
    ]
}

/// The bounding controller, consulting `P` at every apex.
#[derive(Debug, Clone)]
pub struct Firmware<P = NoPlanner> {
    kinematics: Kinematics<f32>,
    spine: SpineControl,
    rear_swing: SwingControl,
    front_swing: SwingControl,
    rear_spring: LegSpring,
    front_spring: LegSpring,
    phase: PhaseMachine,
    schedule: ControllerSchedule,
    active: ControllerId,
    /// The controllers of the last [`RECENT_STEPS`] steps, the last first.
    recent: [Option<ControllerId>; RECENT_STEPS],
    status: FirmwareStatus,
    planner: P,
    plan_at_next_tick: bool,
    feedback: Option<ApexFeedback>,
    /// The apex feedback's correction of this step's controller, deg.
    correction: [f32; 3],
}

/// The safe state: all three motors unpowered (zero torque), which leaves the
/// legs and spine to their passive springs.
pub const SAFE_COMMAND: CommandFrame = CommandFrame {
    rear_hip_torque: 0.0,
    front_hip_torque: 0.0,
    spine_torque: 0.0,
    rear_leg_target: 0.0,
    front_leg_target: 0.0,
};

impl Firmware<NoPlanner> {
    /// A firmware without a planner that starts at a flight apex with u1.
    pub fn new(config: &FirmwareConfig) -> Firmware<NoPlanner> {
        Firmware::with_planner(config, NoPlanner)
    }
}

impl<P: ApexPlanner> Firmware<P> {
    /// A firmware that consults `planner` at every apex, starting at a
    /// flight apex with u1.
    pub fn with_planner(config: &FirmwareConfig, planner: P) -> Firmware<P> {
        let p = &config.params;
        let (spine_kp, spine_kd) = config.gains.spine_pd();
        let (mut leg_kp, mut leg_kd) = config.gains.leg_pd();
        let mut spine_inertia = p.spine_effective_inertia();
        if config.loop_latency > 0.0 {
            // The delay the loop sees: the latency and half a tick's hold.
            let delay = config.loop_latency + 0.5e-6 * f64::from(CONTROL_PERIOD_US);
            spine_inertia = SpineControl::for_delay(p, spine_kd, delay);
            let g = &config.gains;
            let wn = g.leg_natural_frequency.min(SWING_DELAY_PHASE / delay);
            leg_kp = wn * wn;
            leg_kd = 2.0 * g.leg_damping_ratio * wn;
        }
        let swing = |leg_mass: f64, offset: f64, toe_mass: f64| SwingControl {
            leg_mass: leg_mass as f32,
            leg_mass_offset: offset as f32,
            toe_mass: toe_mass as f32,
            kp: leg_kp as f32,
            kd: leg_kd as f32,
        };
        let spring = |k: f64, c: f64| LegSpring {
            stiffness: k as f32,
            damping: c as f32,
            rest_length: p.spring_rest_length(true) as f32,
            retracted_rest_length: p.spring_rest_length(false) as f32,
            clearance_window: p.swing_clearance_window as f32,
            in_contact: false,
            extended_at_touchdown: true,
        };
        Firmware {
            kinematics: Kinematics::new(p),
            spine: SpineControl {
                k3: p.k3 as f32,
                c3: p.c3 as f32,
                effective_inertia: spine_inertia as f32,
                kp: spine_kp as f32,
                kd: spine_kd as f32,
            },
            rear_swing: swing(p.m1, p.d1, p.m0),
            front_swing: swing(p.m4, p.d4, p.m5),
            rear_spring: spring(p.k1, p.c1),
            front_spring: spring(p.k4, p.c4),
            phase: PhaseMachine::at_apex(),
            schedule: ControllerSchedule::new(),
            active: ControllerId::PRIMARY,
            recent: [None; RECENT_STEPS],
            status: FirmwareStatus {
                controller: ControllerId::PRIMARY,
                phase: GaitPhase::Descending,
                apex_count: 0,
                ticks: 0,
                rejected_samples: 0,
                missing_samples: 0,
                saturated_ticks: 0,
                safe_state: false,
                safe_ticks: 0,
                emergency_stop: false,
                emergency_stop_ticks: 0,
                safe_entries: 0,
                bad_terrain: 0,
                unpaired_terrain: 0,
            },
            planner,
            plan_at_next_tick: true,
            feedback: config.feedback,
            correction: [0.0; 3],
        }
    }

    /// The planner.
    pub fn planner(&self) -> &P {
        &self.planner
    }

    /// The planner, mutably.
    pub fn planner_mut(&mut self) -> &mut P {
        &mut self.planner
    }

    /// The apex observation of a sensor sample: the 15 apex components and
    /// the gap relative to the rear hip.
    pub fn observe(&self, s: &SensorFrame) -> ApexObservation {
        let q = configuration(s);
        let front_hip_offset = self.kinematics.hips[1].position(&Pose::new(&q))[0];
        let edges = |t: &TerrainAhead| {
            let near_edge = front_hip_offset + t.distance_to_near_edge;
            Gap {
                near_edge,
                far_edge: near_edge + t.width,
            }
        };
        // The gap beyond only with the next gap it follows.
        let beyond = s
            .terrain
            .zip(s.terrain_beyond)
            .filter(|(t, b)| follows(t, b))
            .map(|(_, b)| b);
        let gap = s.terrain.map(|t| {
            let next = edges(&t);
            let task = GapTask::new(next.near_edge, next.far_edge);
            match beyond {
                Some(b) => task.then(edges(&b)),
                None => task,
            }
        });
        ApexObservation {
            // The apex coordinates: q without x1, then all eight rates.
            state: ApexState::from_coordinates(&q, &rates(s)).to_vector(),
            gap,
            gap_numbers: [
                s.terrain.map(|t| t.gap_number),
                beyond.map(|b| b.gap_number),
            ],
            recent_controllers: self.recent,
        }
    }

    /// Restarts the step logic at a flight apex with `controller` active for
    /// the step that begins now (the apex map's initial condition).
    pub fn start_at_apex(&mut self, controller: ControllerId) {
        self.plan_at_next_tick = true;
        self.phase = PhaseMachine::at_apex();
        self.active = controller;
        self.recent = [None; RECENT_STEPS];
        self.status.controller = controller;
        self.status.phase = self.phase.phase();
    }

    /// A plan made away from the control tick (a board plans at a lower
    /// priority than its 1 kHz tick, so the apex tick goes on with the
    /// controller it had): the schedule becomes `steps`, and the step's
    /// controller becomes the plan's first. The caller adopts a plan only
    /// in the flight after the apex it was made at (no touchdown since), so
    /// the step's touchdown still uses it. Host runs plan within the tick
    /// and never call this.
    pub fn adopt_plan(&mut self, steps: &[ControllerId]) -> Result<(), FirmwareError> {
        self.schedule.set(steps)?;
        if !self.schedule.is_empty() {
            self.active = self.schedule.next_step();
            self.status.controller = self.active;
        }
        Ok(())
    }

    /// The apex feedback's correction of this step's controller
    /// `[rear, front, force]`, deg (zero without feedback).
    pub fn correction(&self) -> [f32; 3] {
        self.correction
    }

    fn correct(&mut self, state: &[f32; APEX_DIM]) {
        self.correction = self.feedback.map_or([0.0; 3], |f| f.correction(state));
    }

    /// The planned controller sequence (popped one per apex).
    pub fn schedule_mut(&mut self) -> &mut ControllerSchedule {
        &mut self.schedule
    }

    /// Telemetry.
    pub fn status(&self) -> FirmwareStatus {
        self.status
    }

    /// The emergency stop input, asserted or released
    /// ([`crate::panel::EmergencyStop`] reads it from a pin). While it is
    /// asserted every tick commands the safe state; the first tick after
    /// its release with a good sample controls again.
    pub fn set_emergency_stop(&mut self, asserted: bool) {
        self.status.emergency_stop = asserted;
    }

    /// One control tick through the link: read, compute, send. With no valid
    /// sample, or while the emergency stop is asserted, the safe state is
    /// commanded (never a command built from old data).
    pub fn service<L: RobotLink>(&mut self, link: &mut L) {
        let command = if self.status.emergency_stop {
            self.status.ticks = self.status.ticks.wrapping_add(1);
            self.status.emergency_stop_ticks = self.status.emergency_stop_ticks.saturating_add(1);
            self.safe_state()
        } else {
            match link.receive_sensors() {
                Some(sample) => self.tick(&sample),
                None => {
                    self.status.ticks = self.status.ticks.wrapping_add(1);
                    self.status.missing_samples = self.status.missing_samples.wrapping_add(1);
                    self.safe_state()
                }
            }
        };
        link.send_command(&command);
    }

    /// The one way into the safe state, for every reason (no sample, a
    /// refused sample, a command that is not a number, the emergency
    /// stop): zero torque, the
    /// planned controller sequence cleared on entry (the plan was made for
    /// a state the robot may have left), and counted. The next tick with a
    /// good sample leaves it.
    fn safe_state(&mut self) -> CommandFrame {
        self.status.safe_ticks = self.status.safe_ticks.saturating_add(1);
        if !self.status.safe_state {
            self.status.safe_entries = self.status.safe_entries.saturating_add(1);
            let _ = self.schedule.set(&[]);
        }
        self.status.safe_state = true;
        SAFE_COMMAND
    }

    /// One control tick: the motor command for this sensor sample.
    ///
    /// A terrain report with a non-finite number is taken as no gap in
    /// view (as a stale one is) and counted; so is a report of the gap
    /// beyond the next that does not pair with the next gap's. Any other non-finite value
    /// refuses the sample: the safe state is commanded and the phase machine
    /// does not advance on it.
    pub fn tick(&mut self, s: &SensorFrame) -> CommandFrame {
        self.status.ticks = self.status.ticks.wrapping_add(1);
        let mut s = *s;
        if s.terrain.is_some_and(|t| !t.is_finite()) {
            s.terrain = None;
            self.status.bad_terrain = self.status.bad_terrain.saturating_add(1);
        }
        if s.terrain_beyond.is_some_and(|t| !t.is_finite()) {
            s.terrain_beyond = None;
            self.status.bad_terrain = self.status.bad_terrain.saturating_add(1);
        }
        // The gap beyond the next counts only with the next gap it follows:
        // numbered after it (their frames go out 4 ms apart, and the view
        // may change between them), and not starting before it.
        if let Some(beyond) = s.terrain_beyond {
            if !s.terrain.is_some_and(|t| follows(&t, &beyond)) {
                s.terrain_beyond = None;
                self.status.unpaired_terrain = self.status.unpaired_terrain.saturating_add(1);
            }
        }
        let s = &s;
        if !s.is_finite() {
            self.status.rejected_samples = self.status.rejected_samples.wrapping_add(1);
            return self.safe_state();
        }
        let q = configuration(s);
        let (th1, th4) = (q[0], q[3]);
        let qd = rates(s);
        let com_vy = self.kinematics.com_velocity(&q, &qd)[1];
        if self.phase.update(s.contact.rear, s.contact.front, com_vy) {
            // The step that ends here ran the active controller.
            self.recent.rotate_right(1);
            self.recent[0] = Some(self.active);
            let observation = self.observe(s);
            self.planner.at_apex(&observation, &mut self.schedule);
            self.active = self.schedule.next_step();
            self.correct(&observation.state);
            self.status.apex_count = self.status.apex_count.wrapping_add(1);
        } else if self.plan_at_next_tick {
            // The start is an apex too: plan for the first step; without a
            // plan the given first controller stays.
            let observation = self.observe(s);
            if self.planner.at_apex(&observation, &mut self.schedule) && !self.schedule.is_empty() {
                self.active = self.schedule.next_step();
            }
            self.correct(&observation.state);
        }
        self.plan_at_next_tick = false;
        self.status.phase = self.phase.phase();
        self.status.controller = self.active;

        let u = self.active.controller();
        let [d_rear, d_front, d_force] = self.correction;
        let rear_target = (u.rear_touchdown_deg + d_rear).to_radians();
        let front_target = (u.front_touchdown_deg + d_front).to_radians();
        let force_angle = (u.force_angle_deg + d_force).to_radians();

        let spine_torque = self.spine.torque(
            s.front_body_angle - s.rear_body_angle,
            s.front_body_rate - s.rear_body_rate,
        );
        let f1 = self.rear_spring.ground_force(
            s.contact.rear,
            s.rear_leg_length,
            s.rear_leg_rate,
            th1,
            rear_target,
        );
        let f4 = self.front_spring.ground_force(
            s.contact.front,
            s.front_leg_length,
            s.front_leg_rate,
            th4,
            front_target,
        );
        let rear_hip_torque = if s.contact.rear {
            force_direction_torque(s.rear_leg_length, th1, f1, th4, f4, force_angle)
        } else {
            self.rear_swing
                .torque(th1, s.rear_leg_rate_abs(), rear_target, s.rear_leg_length)
        };
        // The front leg only catches the fall: passive in stance.
        let front_hip_torque = if s.contact.front {
            0.0
        } else {
            self.front_swing.torque(
                th4,
                s.front_leg_rate_abs(),
                front_target,
                s.front_leg_length,
            )
        };
        let command = CommandFrame {
            rear_hip_torque,
            front_hip_torque,
            spine_torque,
            rear_leg_target: rear_target,
            front_leg_target: front_target,
        };
        if !command.is_finite() {
            self.status.rejected_samples = self.status.rejected_samples.wrapping_add(1);
            return self.safe_state();
        }
        self.status.safe_state = false;
        let (command, saturated) = limit_torques(command);
        if saturated {
            self.status.saturated_ticks = self.status.saturated_ticks.saturating_add(1);
        }
        command
    }
}

/// `command` with every torque limited to the actuators' range
/// (+-[`MAX_TORQUE`]), and whether any was beyond it.
fn limit_torques(command: CommandFrame) -> (CommandFrame, bool) {
    let limit = |t: f32| t.clamp(-MAX_TORQUE, MAX_TORQUE);
    let limited = CommandFrame {
        rear_hip_torque: limit(command.rear_hip_torque),
        front_hip_torque: limit(command.front_hip_torque),
        spine_torque: limit(command.spine_torque),
        ..command
    };
    (limited, limited != command)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flight_sample() -> SensorFrame {
        SensorFrame {
            rear_hip_joint: -1.0,
            front_hip_joint: -1.2,
            rear_leg_length: 0.3,
            front_leg_length: 0.3,
            hip_height: 0.35,
            hip_velocity_x: 2.0,
            ..SensorFrame::default()
        }
    }

    #[test]
    fn non_finite_samples_get_the_safe_command_and_are_counted() {
        let mut fw = Firmware::new(&FirmwareConfig::default());
        let mut s = flight_sample();
        s.hip_velocity_y = f32::NAN;
        assert_eq!(fw.tick(&s), SAFE_COMMAND);
        assert_eq!(fw.status().rejected_samples, 1);
        let ok = fw.tick(&flight_sample());
        assert!(ok.rear_hip_torque != 0.0);
    }

    /// A planner that keeps every observation it is given.
    #[derive(Default)]
    struct Seen(Vec<ApexObservation>);

    impl ApexPlanner for Seen {
        fn at_apex(&mut self, o: &ApexObservation, _: &mut ControllerSchedule) -> bool {
            self.0.push(*o);
            false
        }
    }

    #[test]
    fn a_non_finite_terrain_report_is_no_gap_in_view() {
        let mut fw = Firmware::with_planner(&FirmwareConfig::default(), Seen::default());
        let mut s = flight_sample();
        s.terrain = Some(canid_shared::TerrainAhead {
            distance_to_near_edge: 1.0,
            width: f32::NAN,
            gap_number: 0,
        });
        let c = fw.tick(&s);
        assert!(c.rear_hip_torque != 0.0 && !fw.status().safe_state, "{c:?}");
        let gaps: Vec<_> = fw.planner().0.iter().map(|o| o.gap).collect();
        assert_eq!(gaps, vec![None]);
        assert_eq!(
            (fw.status().bad_terrain, fw.status().rejected_samples),
            (1, 0)
        );
    }

    #[test]
    fn the_gap_beyond_joins_the_task_only_when_it_pairs_with_the_next() {
        let gap = |distance_to_near_edge, gap_number| canid_shared::TerrainAhead {
            distance_to_near_edge,
            width: 0.2,
            gap_number,
        };
        let observe = |beyond| {
            let mut fw = Firmware::with_planner(&FirmwareConfig::default(), Seen::default());
            let mut s = flight_sample();
            s.terrain = Some(gap(1.0, 7));
            s.terrain_beyond = Some(beyond);
            fw.tick(&s);
            let task = fw.planner().0[0].gap.expect("a gap in view");
            (task, fw.status().unpaired_terrain)
        };
        // Gap 7's successor is gap 0 (numbers wrap at 8).
        let (task, unpaired) = observe(gap(2.0, 0));
        assert_eq!((task.gaps().len(), unpaired), (2, 0));
        let g = task.gaps();
        assert!(
            (g[1].near_edge - g[0].near_edge - 1.0).abs() < 1e-6,
            "{g:?}"
        );
        assert!((task.far_edge() - g[0].near_edge - 1.2).abs() < 1e-6);
        // Another reading's gap (the view changed between the frames) is
        // left out, and counted.
        let (task, unpaired) = observe(gap(2.0, 3));
        assert_eq!((task.gaps().len(), unpaired), (1, 1));
        // One numbered right but reported before the next gap is a fault.
        let (task, unpaired) = observe(gap(0.5, 0));
        assert_eq!((task.gaps().len(), unpaired), (1, 1));
        // A gap beyond that overlaps the next one makes one hole with it.
        let (task, _) = observe(gap(1.1, 0));
        assert_eq!(task.gaps().len(), 1);
        assert!((task.far_edge() - task.near_edge() - 0.3).abs() < 1e-6);
    }

    #[test]
    fn an_observation_reports_the_controllers_the_last_three_steps_ran() {
        let mut fw = Firmware::with_planner(&FirmwareConfig::default(), Seen::default());
        let (a, b) = (ControllerId::new(2).unwrap(), ControllerId::new(7).unwrap());
        fw.schedule_mut().push(a).unwrap();
        fw.schedule_mut().push(b).unwrap();
        // One step: down, a rear touchdown and liftoff, up, then the apex.
        let step = |fw: &mut Firmware<Seen>| {
            let mut s = flight_sample();
            s.hip_velocity_y = -0.5;
            fw.tick(&s);
            s.contact.rear = true;
            fw.tick(&s);
            s.contact.rear = false;
            s.hip_velocity_y = 0.5;
            fw.tick(&s);
            s.hip_velocity_y = -0.1;
            fw.tick(&s);
        };
        step(&mut fw);
        step(&mut fw);
        step(&mut fw);
        step(&mut fw);
        // The start (no step yet), then each apex: the step that just ended
        // first (u1 from the start, then the schedule's a and b, then u1
        // with the schedule empty; the oldest drops out).
        let recent: Vec<_> = fw
            .planner()
            .0
            .iter()
            .map(|o| o.recent_controllers)
            .collect();
        assert_eq!(
            recent,
            vec![
                [None, None, None],
                [Some(ControllerId::PRIMARY), None, None],
                [Some(a), Some(ControllerId::PRIMARY), None],
                [Some(b), Some(a), Some(ControllerId::PRIMARY)],
                [Some(ControllerId::PRIMARY), Some(b), Some(a)],
            ]
        );
    }

    #[test]
    fn switches_controller_at_the_apex_only() {
        let mut fw = Firmware::new(&FirmwareConfig::default());
        let next = ControllerId::new(2).unwrap();
        fw.schedule_mut().push(next).unwrap();
        let mut s = flight_sample();
        s.hip_velocity_y = -0.5;
        fw.tick(&s);
        assert_eq!(fw.status().controller, ControllerId::PRIMARY);
        s.contact.rear = true;
        fw.tick(&s);
        s.contact.rear = false;
        s.hip_velocity_y = 0.5;
        fw.tick(&s);
        assert_eq!(fw.status().phase, GaitPhase::Ascending);
        s.hip_velocity_y = -0.1;
        fw.tick(&s);
        assert_eq!(fw.status().controller, next);
        assert_eq!(fw.status().apex_count, 1);
    }

    /// Eq. (25)'s gains as the paper gives them: `(Kp, Kd) = (wn^2, 2 zeta
    /// wn)`, zeta = 1 (SPEC section 3).
    fn paper_pd(wn: f64) -> (f64, f64) {
        (wn * wn, 2.0 * wn)
    }

    /// A flight sample (no contact) with these leg angles and rates.
    fn swinging(rear: (f32, f32), front: (f32, f32)) -> SensorFrame {
        SensorFrame {
            rear_body_angle: 0.05,
            front_body_angle: -0.03,
            rear_body_rate: 0.4,
            front_body_rate: -0.2,
            rear_hip_joint: rear.0 - 0.05,
            rear_hip_joint_rate: rear.1 - 0.4,
            front_hip_joint: front.0 + 0.03,
            front_hip_joint_rate: front.1 + 0.2,
            ..flight_sample()
        }
    }

    #[test]
    fn each_swing_leg_gets_eq_26_with_the_papers_gains_towards_u1s_angles() {
        let p = ModelParams::CANID;
        let (kp, kd) = paper_pd(30.0 * core::f64::consts::PI);
        // Eq. (26) in f64, the absolute leg angle and rate.
        let eq26 = |m_leg: f64, d: f64, m_toe: f64, r: f32, th: f32, rate: f32, target: f64| {
            (m_leg * d * d + m_toe * f64::from(r) * f64::from(r))
                * (-kp * (f64::from(th) - target) - kd * f64::from(rate))
        };
        let (rear_target, front_target) = ((-59.5f64).to_radians(), (-66.5f64).to_radians());
        let (rt, ft) = (rear_target as f32, front_target as f32);
        for (rear, front) in [
            // Behind the targets (clockwise of them), at rest.
            ((rt - 0.1, 0.0), (ft - 0.05, 0.0)),
            // Ahead of them, at rest.
            ((rt + 0.1, 0.0), (ft + 0.05, 0.0)),
            // On them, swinging forward (counter-clockwise).
            ((rt, 2.0), (ft, 3.0)),
            // Behind, swinging forward fast enough to overshoot.
            ((rt - 0.02, 5.0), (ft - 0.01, 6.0)),
        ] {
            let mut fw = Firmware::new(&FirmwareConfig::default());
            let s = swinging(rear, front);
            let c = fw.tick(&s);
            assert_eq!((c.rear_leg_target, c.front_leg_target), (rt, ft));
            let want = [
                eq26(
                    p.m1,
                    p.d1,
                    p.m0,
                    s.rear_leg_length,
                    rear.0,
                    rear.1,
                    rear_target,
                ),
                eq26(
                    p.m4,
                    p.d4,
                    p.m5,
                    s.front_leg_length,
                    front.0,
                    front.1,
                    front_target,
                ),
            ];
            for (got, want) in [c.rear_hip_torque, c.front_hip_torque]
                .into_iter()
                .zip(want)
            {
                assert!(
                    (f64::from(got) - want).abs() < 2e-3 * want.abs().max(0.1),
                    "{rear:?} {front:?}: {c:?}, eq. (26) gives {want:?}"
                );
            }
            // A leg behind its target and at rest is pulled towards it
            // (counter-clockwise, +), one ahead back (-); one on its target
            // is braked.
            for (got, (angle, rate), target) in [
                (c.rear_hip_torque, rear, rt),
                (c.front_hip_torque, front, ft),
            ] {
                if rate == 0.0 {
                    assert_eq!(got > 0.0, angle < target, "{rear:?} {front:?}: {c:?}");
                } else if angle == target {
                    assert!(got < 0.0, "{rear:?} {front:?}: {c:?}");
                }
            }
        }
    }

    #[test]
    fn the_spine_gets_eq_24_with_the_papers_gains_and_settles_as_eq_25() {
        let p = ModelParams::CANID;
        let (kp, kd) = paper_pd(25.0);
        // Eqs. (21)-(23).
        let j_r = p.j2 + p.m2 * (p.r2 - p.d2) * (p.r2 - p.d2);
        let j_f = p.j3 + p.m3 * (p.r3 - p.d3) * (p.r3 - p.d3);
        let j_eff = j_r * j_f / (j_r + j_f);
        for (th, w) in [(0.1f32, 0.0f32), (-0.05, 0.0), (0.0, 1.5), (0.08, -2.0)] {
            let mut fw = Firmware::new(&FirmwareConfig::default());
            let s = SensorFrame {
                rear_body_angle: -0.02,
                front_body_angle: -0.02 + th,
                rear_body_rate: 0.3,
                front_body_rate: 0.3 + w,
                ..flight_sample()
            };
            let tau = f64::from(fw.tick(&s).spine_torque);
            let (th, w) = (f64::from(th), f64::from(w));
            // Eq. (24).
            let want = p.k3 * th + p.c3 * w + j_eff * (-kp * th - kd * w);
            assert!(
                (tau - want).abs() < 1e-3 * want.abs().max(0.1),
                "{th} {w}: {tau}, eq. (24) gives {want}"
            );
            // Eq. (20) under it is eq. (25): restoring and damping.
            let acceleration = (-p.k3 * th - p.c3 * w + tau) / j_eff;
            assert!(
                (acceleration - (-kp * th - kd * w)).abs() < 1e-2 * (kp * th.abs() + kd * w.abs()),
                "{th} {w}: {acceleration}"
            );
            // At rest, bent: it unbends; straight, bending: it brakes.
            if w == 0.0 {
                assert!(tau * th < 0.0, "{th}: {tau}");
            }
            if th == 0.0 {
                assert!(tau * w < 0.0, "{w}: {tau}");
            }
        }
    }

    #[test]
    fn torques_are_limited_to_the_actuator_range_and_counted() {
        let mut fw = Firmware::new(&FirmwareConfig::default());
        // A swing leg far from its target and spinning, and a wound-up
        // spine: eq. (24) and (26) ask for far more than a motor gives.
        let s = SensorFrame {
            rear_hip_joint: 3.0,
            rear_leg_rate: 0.0,
            rear_body_rate: 60.0,
            front_body_angle: 1.5,
            front_body_rate: -16.0,
            ..flight_sample()
        };
        let c = fw.tick(&s);
        for t in [c.rear_hip_torque, c.front_hip_torque, c.spine_torque] {
            assert!(t.abs() <= MAX_TORQUE, "{c:?}");
        }
        assert_eq!(c.spine_torque.abs(), MAX_TORQUE);
        assert_eq!(fw.status().saturated_ticks, 1);
        fw.tick(&flight_sample());
        assert_eq!(fw.status().saturated_ticks, 1);
    }

    #[test]
    fn random_in_range_samples_never_ask_beyond_the_actuators() {
        // Every signal anywhere in its wire range (seeded, reproducible).
        let mut fw = Firmware::new(&FirmwareConfig::default());
        let mut seed = 0x2545_F491_4F6C_DD1Du64;
        let mut uniform = |lo: f32, hi: f32| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            lo + (hi - lo) * ((seed >> 40) as f32 / (1u64 << 24) as f32)
        };
        for _ in 0..20_000 {
            let s = SensorFrame {
                rear_body_angle: uniform(-1.6, 1.6),
                front_body_angle: uniform(-1.6, 1.6),
                rear_body_rate: uniform(-16.0, 16.0),
                front_body_rate: uniform(-16.0, 16.0),
                rear_hip_joint: uniform(-3.2, 3.2),
                front_hip_joint: uniform(-3.2, 3.2),
                rear_hip_joint_rate: uniform(-65.0, 65.0),
                front_hip_joint_rate: uniform(-65.0, 65.0),
                rear_leg_length: uniform(0.0, 0.4),
                front_leg_length: uniform(0.0, 0.4),
                rear_leg_rate: uniform(-4.0, 4.0),
                front_leg_rate: uniform(-4.0, 4.0),
                contact: canid_shared::Contact {
                    rear: uniform(0.0, 1.0) < 0.5,
                    front: uniform(0.0, 1.0) < 0.5,
                },
                hip_height: uniform(0.0, 1.3),
                hip_velocity_x: uniform(-6.5, 6.5),
                hip_velocity_y: uniform(-3.2, 3.2),
                terrain: None,
                terrain_beyond: None,
            };
            let c = fw.tick(&s);
            for t in [c.rear_hip_torque, c.front_hip_torque, c.spine_torque] {
                assert!(t.is_finite() && t.abs() <= MAX_TORQUE, "{s:?} -> {c:?}");
            }
        }
        assert!(fw.status().saturated_ticks > 0);
    }
}
