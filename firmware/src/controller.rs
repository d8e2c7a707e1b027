//! The [`Firmware`]: one control tick from a sensor sample to a motor command.

use crate::leg::SwingControl;
use crate::navigator::{ApexObservation, ApexPlanner, NoPlanner};
use crate::phase::{GaitPhase, PhaseMachine};
use crate::planner::GapTask;
use crate::schedule::ControllerSchedule;
use crate::spine::SpineControl;
use crate::stance::force_direction_torque;
use crate::RobotLink;
use canid_shared::kinematics::{Kinematics, Pose};
use canid_shared::params::within_clearance_window;
use canid_shared::{CommandFrame, ControlGains, ControllerId, ModelParams, SensorFrame, DOF};

/// What the firmware is built from: the model it controls and its gains.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FirmwareConfig {
    /// Model parameters (masses, springs, geometry).
    pub params: ModelParams,
    /// Control gains.
    pub gains: ControlGains,
}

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
    status: FirmwareStatus,
    planner: P,
    plan_at_next_tick: bool,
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
        let (leg_kp, leg_kd) = config.gains.leg_pd();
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
                effective_inertia: p.spine_effective_inertia() as f32,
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
            status: FirmwareStatus {
                controller: ControllerId::PRIMARY,
                phase: GaitPhase::Descending,
                apex_count: 0,
                ticks: 0,
                rejected_samples: 0,
                missing_samples: 0,
            },
            planner,
            plan_at_next_tick: true,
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
        let gap = s.terrain.map(|t| {
            let near_edge = front_hip_offset + t.distance_to_near_edge;
            GapTask {
                near_edge,
                far_edge: near_edge + t.width,
            }
        });
        ApexObservation {
            state: {
                // The apex coordinates: q without x1, then all eight rates.
                let qd = rates(s);
                [
                    q[0], q[1], q[2], q[3], q[4], q[5], q[7], qd[0], qd[1], qd[2], qd[3], qd[4],
                    qd[5], qd[6], qd[7],
                ]
            },
            gap,
        }
    }

    /// Restarts the step logic at a flight apex with `controller` active for
    /// the step that begins now (the apex map's initial condition).
    pub fn start_at_apex(&mut self, controller: ControllerId) {
        self.plan_at_next_tick = true;
        self.phase = PhaseMachine::at_apex();
        self.active = controller;
        self.status.controller = controller;
        self.status.phase = self.phase.phase();
    }

    /// The planned controller sequence (popped one per apex).
    pub fn schedule_mut(&mut self) -> &mut ControllerSchedule {
        &mut self.schedule
    }

    /// Telemetry.
    pub fn status(&self) -> FirmwareStatus {
        self.status
    }

    /// One control tick through the link: read, compute, send. With no valid
    /// sample the safe command goes out (never one built from old data).
    pub fn service<L: RobotLink>(&mut self, link: &mut L) {
        let command = match link.receive_sensors() {
            Some(sample) => self.tick(&sample),
            None => {
                self.status.ticks = self.status.ticks.wrapping_add(1);
                self.status.missing_samples = self.status.missing_samples.wrapping_add(1);
                SAFE_COMMAND
            }
        };
        link.send_command(&command);
    }

    /// One control tick: the motor command for this sensor sample.
    ///
    /// A sample with a non-finite value is refused and the safe command
    /// returned; the phase machine does not advance on it.
    pub fn tick(&mut self, s: &SensorFrame) -> CommandFrame {
        self.status.ticks = self.status.ticks.wrapping_add(1);
        if !s.is_finite() {
            self.status.rejected_samples = self.status.rejected_samples.wrapping_add(1);
            return SAFE_COMMAND;
        }
        let q = configuration(s);
        let (th1, th4) = (q[0], q[3]);
        let qd = rates(s);
        let com_vy = self.kinematics.com_velocity(&q, &qd)[1];
        if self.phase.update(s.contact.rear, s.contact.front, com_vy) {
            let observation = self.observe(s);
            self.planner.at_apex(&observation, &mut self.schedule);
            self.active = self.schedule.next_step();
            self.status.apex_count = self.status.apex_count.wrapping_add(1);
        } else if self.plan_at_next_tick {
            // The start is an apex too: plan for the first step; without a
            // plan the given first controller stays.
            let observation = self.observe(s);
            if self.planner.at_apex(&observation, &mut self.schedule) && !self.schedule.is_empty() {
                self.active = self.schedule.next_step();
            }
        }
        self.plan_at_next_tick = false;
        self.status.phase = self.phase.phase();
        self.status.controller = self.active;

        let u = self.active.controller();
        let rear_target = u.rear_touchdown_deg.to_radians();
        let front_target = u.front_touchdown_deg.to_radians();
        let force_angle = u.force_angle_deg.to_radians();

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
        if command.is_finite() {
            command
        } else {
            self.status.rejected_samples = self.status.rejected_samples.wrapping_add(1);
            SAFE_COMMAND
        }
    }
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
}
