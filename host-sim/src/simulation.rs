//! The hybrid simulation: continuous dynamics between events, exact events
//! (touchdown, liftoff, swing clearance, apex, failure) in between.
//!
//! Each leg is in one of two modes:
//! * **stance**, its toe anchored where it touched down (eqs. 16-17); it lifts
//!   off when the ground would pull (`f_y < 0`), releasing whatever the ground
//!   spring still holds ([`HybridState::released_ground_energy`] counts it);
//! * **swing**: the contact test uses the *contact height*
//!   `y_toe - s sin(th)` with `s = 0` while the leg is within
//!   `swing_clearance_window` (2 deg) of its commanded touchdown angle and
//!   `s = swing_retraction` (0.05 m) otherwise: the 4-bar linkage of paper
//!   Sec. IV-A lifting the foot. After a liftoff the touchdown test is armed
//!   only once the contact height is positive again (the toe leaves the
//!   ground spring slightly below its anchor). A leg that enters the window
//!   with its full-length toe below ground touches down at once, anchored
//!   where the toe is, if the toe is not rising; a rising toe could only be
//!   held by a pulling ground, so it is disarmed until it has cleared the
//!   ground (the same rule as after a liftoff).

use crate::integrator::{Dopri5, Stop, Tolerances};
use crate::model::{split, Actuation, Anchors, Leg, Model, State};
use crate::terrain::Terrain;
use canid_firmware::PhaseMachine;
use canid_shared::kinematics::{Pose, BODY_POINT_NAMES};
use canid_shared::{Coordinate, DOF};
use core::fmt;

/// Why the robot failed: the mesh's absorbing state.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub enum Failure {
    /// A toe touched down inside a gap.
    ToeInGap {
        /// Which toe.
        leg: Leg,
        /// Where, m.
        x: f64,
    },
    /// A body point reached the ground.
    BodyOnGround {
        /// Which point (rear hip, spine joint, front hip, rear/front body COM).
        point: &'static str,
    },
    /// A body segment pitched beyond the limit.
    PitchLimit {
        /// "rear" (th2) or "front" (th3).
        segment: &'static str,
        /// The angle, rad.
        angle: f64,
    },
    /// No apex within the step time limit.
    NoApex {
        /// The limit, s.
        limit: f64,
    },
    /// The state became non-finite or the integrator could not proceed.
    NonFinite,
    /// More events in one control period than a physical bound allows.
    EventStorm,
    /// The link to the firmware failed (the closed loop holds the reason);
    /// not a fall: the run stopped.
    LinkLost,
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Failure::ToeInGap { leg, x } => write!(
                f,
                "{} toe touched down in a gap at x = {x:.3} m",
                leg.name()
            ),
            Failure::BodyOnGround { point } => write!(f, "{point} reached the ground"),
            Failure::PitchLimit { segment, angle } => write!(
                f,
                "{segment} body pitch {:.1} deg beyond the limit",
                angle.to_degrees()
            ),
            Failure::NoApex { limit } => write!(f, "no flight apex within {limit} s"),
            Failure::NonFinite => write!(f, "state became non-finite (integration failed)"),
            Failure::EventStorm => write!(f, "event storm: contact chattering"),
            Failure::LinkLost => write!(f, "the link to the firmware failed"),
        }
    }
}

impl Failure {
    /// A short machine-readable name.
    pub fn code(&self) -> &'static str {
        match self {
            Failure::ToeInGap { .. } => "toe_in_gap",
            Failure::BodyOnGround { .. } => "body_on_ground",
            Failure::PitchLimit { .. } => "pitch_limit",
            Failure::NoApex { .. } => "no_apex",
            Failure::NonFinite => "non_finite",
            Failure::EventStorm => "event_storm",
            Failure::LinkLost => "link_lost",
        }
    }
}

/// One leg's contact mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LegMode {
    /// Toe on the ground, anchored at this point.
    Stance {
        /// Touchdown point.
        anchor: [f64; 2],
    },
    /// Toe in the air.
    Swing {
        /// The touchdown test is armed (the toe has cleared the ground since liftoff).
        armed: bool,
        /// The leg is within the clearance window: full length for the contact test.
        full_length: bool,
    },
}

/// A contact event, for footholds and logs.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ContactEvent {
    /// When, s.
    pub time: f64,
    /// Which leg.
    pub leg: Leg,
    /// True for touchdown, false for liftoff.
    pub touchdown: bool,
    /// Toe position, m.
    pub position: [f64; 2],
}

/// Simulation settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimConfig {
    /// Integrator tolerances.
    pub tolerances: Tolerances,
    /// |th2|, |th3| beyond this fail, rad (default 60 deg).
    pub pitch_limit: f64,
    /// A step without an apex for this long fails, s.
    pub step_time_limit: f64,
    /// Model the swing clearance (off only for conservation tests).
    pub swing_clearance: bool,
    /// Check for body points on the ground and the pitch limit (off only for
    /// conservation tests, where an unactuated robot may fold up).
    pub failure_checks: bool,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            tolerances: Tolerances::default(),
            pitch_limit: 60f64.to_radians(),
            step_time_limit: 2.0,
            swing_clearance: true,
            failure_checks: true,
        }
    }
}

/// The complete hybrid state.
#[derive(Debug, Clone, PartialEq)]
pub struct HybridState {
    /// Time, s.
    pub time: f64,
    /// Continuous state [q, qdot].
    pub x: State,
    /// Leg modes [rear, front].
    pub legs: [LegMode; 2],
    /// The step phase (which flight ends in an apex): the firmware's machine,
    /// here driven by exact events.
    pub phase: PhaseMachine,
    /// Energy the ground springs held at liftoffs, J (released from the model).
    pub released_ground_energy: f64,
}

/// What [`Simulator::advance`] reached.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Advance {
    /// The requested time.
    Reached,
    /// A flight apex (the Poincare section), at the current time.
    Apex,
    /// A toe touched down or lifted off, at the current time: the contact
    /// switch changed, and the firmware runs a tick on it.
    ContactChange,
}

const GUARDS: usize = 11;
const GUARD_CLEARANCE: usize = 2;
const GUARD_BODY: usize = 4;
const GUARD_PITCH: usize = 9;
const GUARD_APEX: usize = 10;

/// The simulator: model, terrain and hybrid state.
#[derive(Debug, Clone)]
pub struct Simulator {
    /// The model.
    pub model: Model,
    /// The ground.
    pub terrain: Terrain,
    /// Settings.
    pub config: SimConfig,
    /// The state.
    pub state: HybridState,
    integrator: Dopri5<{ 2 * DOF }>,
    /// Contact events since the log was last cleared.
    pub contact_log: Vec<ContactEvent>,
}

impl Simulator {
    /// A simulator starting in flight at `x` (both legs swinging), at a flight apex.
    pub fn new(
        model: Model,
        terrain: Terrain,
        config: SimConfig,
        time: f64,
        x: State,
    ) -> Simulator {
        let full = !config.swing_clearance;
        Simulator {
            model,
            terrain,
            integrator: Dopri5::new(config.tolerances, 1e-4),
            config,
            state: HybridState {
                time,
                x,
                legs: [LegMode::Swing {
                    armed: true,
                    full_length: full,
                }; 2],
                phase: PhaseMachine::at_apex(),
                released_ground_energy: 0.0,
            },
            contact_log: Vec::new(),
        }
    }

    /// Integrator statistics: (accepted steps, rejected steps, evaluations).
    pub fn integrator_stats(&self) -> (u64, u64, u64) {
        (
            self.integrator.accepted_steps,
            self.integrator.rejected_steps,
            self.integrator.evaluations,
        )
    }

    /// Anchors of the legs in stance.
    pub fn anchors(&self) -> Anchors {
        self.state.legs.map(|m| match m {
            LegMode::Stance { anchor } => Some(anchor),
            LegMode::Swing { .. } => None,
        })
    }

    /// Total mechanical energy now, plus what liftoffs released, J.
    pub fn energy_with_released(&self) -> f64 {
        self.model.energy(&self.state.x, &self.anchors()) + self.state.released_ground_energy
    }

    fn guards(&self, x: &State, actuation: &Actuation) -> [f64; GUARDS] {
        let (q, qd) = split(x);
        // One pose for every point evaluated here.
        let pose = Pose::new(&q);
        let kin = &self.model.kinematics;
        let mut g = [f64::INFINITY; GUARDS];
        for leg in Leg::BOTH {
            let i = leg.index();
            let toe = &kin.toes[i];
            match self.state.legs[i] {
                LegMode::Stance { anchor } => {
                    let p = toe.position(&pose);
                    let v = toe.velocity(&pose, &qd);
                    g[i] = self.model.ground_force(p, v, anchor)[1];
                }
                LegMode::Swing { armed, full_length } => {
                    let angle = leg.angle().index();
                    let mut h = toe.position(&pose)[1];
                    if !full_length {
                        h -= self.model.params.swing_retraction * q[angle].sin();
                    }
                    g[i] = if armed { h } else { -h };
                    if self.config.swing_clearance {
                        let off = (q[angle] - actuation.leg_targets[i]).abs()
                            - self.model.params.swing_clearance_window;
                        g[GUARD_CLEARANCE + i] = if full_length { -off } else { off };
                    }
                }
            }
        }
        if self.config.failure_checks {
            for (k, point) in kin.body_points.iter().enumerate() {
                g[GUARD_BODY + k] = point.position(&pose)[1];
            }
            g[GUARD_PITCH] = self.config.pitch_limit
                - q[Coordinate::Th2.index()]
                    .abs()
                    .max(q[Coordinate::Th3.index()].abs());
        }
        if self.state.phase.phase() == canid_firmware::GaitPhase::Ascending
            && self
                .state
                .legs
                .iter()
                .all(|m| matches!(m, LegMode::Swing { .. }))
        {
            g[GUARD_APEX] = kin.com_velocity(&q, &qd)[1];
        }
        g
    }

    fn contacts(&self) -> (bool, bool) {
        let s = |i: usize| matches!(self.state.legs[i], LegMode::Stance { .. });
        (s(0), s(1))
    }

    fn com_vertical_velocity(&self) -> f64 {
        let (q, qd) = split(&self.state.x);
        self.model.kinematics.com_velocity(&q, &qd)[1]
    }

    /// True when the leg is within the clearance window of its target (or
    /// the clearance model is off).
    fn in_window(&self, leg: Leg, q: &[f64; DOF], actuation: &Actuation) -> bool {
        !self.config.swing_clearance
            || (q[leg.angle().index()] - actuation.leg_targets[leg.index()]).abs()
                <= self.model.params.swing_clearance_window
    }

    /// Applies the transition of guard `index` at the current state.
    fn apply(&mut self, index: usize, actuation: &Actuation) -> Result<Option<Advance>, Failure> {
        let (q, qd) = split(&self.state.x);
        match index {
            0 | 1 => {
                let leg = Leg::BOTH[index];
                match self.state.legs[index] {
                    LegMode::Stance { .. } => {
                        let anchors = self.anchors();
                        let mut only = [None; 2];
                        only[index] = anchors[index];
                        self.state.released_ground_energy +=
                            self.model.ground_spring_energy(&q, &only);
                        self.state.legs[index] = LegMode::Swing {
                            armed: false,
                            full_length: self.in_window(leg, &q, actuation),
                        };
                        self.log(leg, false);
                    }
                    LegMode::Swing {
                        armed: false,
                        full_length,
                    } => {
                        self.state.legs[index] = LegMode::Swing {
                            armed: true,
                            full_length,
                        };
                        return Ok(None);
                    }
                    LegMode::Swing {
                        armed: true,
                        full_length,
                    } => {
                        if self.model.toe_velocity(leg, &q, &qd)[1] > 0.0 {
                            self.state.legs[index] = LegMode::Swing {
                                armed: false,
                                full_length,
                            };
                            return Ok(None);
                        }
                        let toe = self.model.toe_position(leg, &q);
                        self.log(leg, true);
                        if self.terrain.gap_at(toe[0]).is_some() {
                            return Err(Failure::ToeInGap { leg, x: toe[0] });
                        }
                        self.state.legs[index] = LegMode::Stance { anchor: toe };
                    }
                }
                let (rear, front) = self.contacts();
                let vy = self.com_vertical_velocity();
                if self.state.phase.update(rear, front, vy as f32) {
                    return Ok(Some(Advance::Apex));
                }
                Ok(Some(Advance::ContactChange))
            }
            2 | 3 => {
                let i = index - GUARD_CLEARANCE;
                if let LegMode::Swing { armed, full_length } = self.state.legs[i] {
                    self.state.legs[i] = LegMode::Swing {
                        armed,
                        full_length: !full_length,
                    };
                }
                Ok(None)
            }
            GUARD_PITCH => {
                let (th2, th3) = (q[Coordinate::Th2.index()], q[Coordinate::Th3.index()]);
                Err(if th2.abs() >= th3.abs() {
                    Failure::PitchLimit {
                        segment: "rear",
                        angle: th2,
                    }
                } else {
                    Failure::PitchLimit {
                        segment: "front",
                        angle: th3,
                    }
                })
            }
            GUARD_APEX => {
                // The COM vertical velocity is zero here: the phase machine
                // sees the crossing.
                self.state.phase.update(false, false, 0.0);
                Ok(Some(Advance::Apex))
            }
            k => Err(Failure::BodyOnGround {
                point: BODY_POINT_NAMES[(k - GUARD_BODY).min(BODY_POINT_NAMES.len() - 1)],
            }),
        }
    }

    fn log(&mut self, leg: Leg, touchdown: bool) {
        let (q, _) = split(&self.state.x);
        self.contact_log.push(ContactEvent {
            time: self.state.time,
            leg,
            touchdown,
            position: self.model.toe_position(leg, &q),
        });
    }

    /// Integrates to `t_end` with the actuation held, handling every event on
    /// the way. Stops early at a contact change, an apex or a failure.
    pub fn advance(&mut self, t_end: f64, actuation: &Actuation) -> Result<Advance, Failure> {
        if !self.state.x.iter().all(|v| v.is_finite()) {
            return Err(Failure::NonFinite);
        }
        // At most a handful of events per leg per control period are physical.
        for _ in 0..64 {
            let anchors = self.anchors();
            let model = &self.model;
            let f = |x: &State| model.derivative(x, actuation, &anchors);
            let guards = |x: &State| self.guards(x, actuation);
            let mut t = self.state.time;
            let mut x = self.state.x;
            let mut integrator = self.integrator.clone();
            let stop = integrator.integrate(&f, &guards, &mut t, &mut x, t_end);
            self.integrator = integrator;
            match stop {
                Stop::Reached => {
                    self.state.time = t;
                    self.state.x = x;
                    return Ok(Advance::Reached);
                }
                Stop::Failed => return Err(Failure::NonFinite),
                Stop::Guard { index, time, state } => {
                    self.state.time = time;
                    self.state.x = state;
                    if let Some(a) = self.apply(index, actuation)? {
                        return Ok(a);
                    }
                }
            }
        }
        Err(Failure::EventStorm)
    }

    /// The ground force on each toe now, N.
    pub fn ground_forces(&self, actuation: &Actuation) -> [[f64; 2]; 2] {
        self.model
            .dynamics(&self.state.x, actuation, &self.anchors())
            .ground_forces
    }
}
