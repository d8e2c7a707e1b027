//! The hybrid 4-DOF simulation: continuous dynamics between events, each
//! event located exactly (see `docs/four-dof-model.md` for the reasons).
//!
//! * A leg in **stance** has its toe pinned where it touched down; it lifts
//!   off when its spring-damper would pull (the axial force reaches zero,
//!   the SLIP rule), releasing what its spring still holds
//!   ([`HybridState::released_energy`]). The toe takes whatever force across
//!   the leg the hip torque asks for (no slip), and the vertical ground force
//!   may then be negative for a moment: the paper's servo gains ask for more
//!   than a unilateral, frictional contact can give (see the doc, which
//!   also reports how much).
//! * A leg in **swing** is massless, so it takes its touchdown angle and
//!   rest length at once (paper footnote 1); its touchdown test is the toe
//!   height `y_hip + l0 sin(u)`. After a liftoff the test is armed only once
//!   that height is positive (the leg is held clear until then), so a leg
//!   cannot land the instant it leaves.
//! * The body-angle servo runs while the rear toe is pinned, on a clock
//!   started at the rear touchdown; the reference's switch is a time event.
//! * The step ends at the flight apex after a rear stance (the COM's
//!   vertical velocity crosses zero downward with both legs in the air),
//!   the Poincare section the 8-DOF model uses ([`PhaseMachine`]).
//!
//! Failures are values ([`Failure`]), never panics, and every call of
//! [`Simulator::advance`] handles at most [`SimConfig::max_events`] events.

use super::control::{body_angle, Controller, PitchServo};
use super::model::{split, Anchors, BodyPoint, Leg, Model, State, DOF, STATE_DIM, TH2, TH3};
use canid_plant::integrator::{Dopri5, Stop, Tolerances};
use canid_plant::Terrain;
use canid_shared::phase::{GaitPhase, PhaseMachine};
use core::fmt;

/// Why a step failed: the mesh's absorbing state.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub enum Failure {
    /// A toe touched down inside a gap.
    ToeInGap {
        /// Which toe.
        leg: Leg,
        /// Where, m.
        x: f64,
    },
    /// A hip or the spine joint reached the ground.
    BodyOnGround {
        /// Which point.
        point: BodyPoint,
    },
    /// A body segment pitched beyond [`SimConfig::pitch_limit`].
    PitchLimit {
        /// The angle, rad.
        angle: f64,
    },
    /// The spine bent beyond [`SimConfig::spine_limit`].
    SpineLimit {
        /// `th3 - th2`, rad.
        bend: f64,
    },
    /// A stance leg shortened below [`SimConfig::min_leg_fraction`] of its rest length.
    LegCollapsed {
        /// Which leg.
        leg: Leg,
    },
    /// No apex within [`SimConfig::step_time_limit`].
    NoApex,
    /// The step had no front or no rear touchdown, so no step length.
    MissingFootfall,
    /// The state became non-finite or the integrator could not proceed.
    NonFinite,
    /// More events in one advance than [`SimConfig::max_events`].
    EventStorm,
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Failure::ToeInGap { leg, x } => {
                write!(
                    f,
                    "{} toe touched down in a gap at x = {x:.3} m",
                    leg.name()
                )
            }
            Failure::BodyOnGround { point } => write!(f, "{} reached the ground", point.name()),
            Failure::PitchLimit { angle } => {
                write!(
                    f,
                    "body pitch {:.1} deg beyond the limit",
                    angle.to_degrees()
                )
            }
            Failure::SpineLimit { bend } => {
                write!(
                    f,
                    "spine bent {:.1} deg beyond the limit",
                    bend.to_degrees()
                )
            }
            Failure::LegCollapsed { leg } => write!(f, "{} leg collapsed", leg.name()),
            Failure::NoApex => write!(f, "no flight apex within the step time limit"),
            Failure::MissingFootfall => write!(f, "a step without a front or a rear touchdown"),
            Failure::NonFinite => write!(f, "state became non-finite (integration failed)"),
            Failure::EventStorm => write!(f, "event storm: contact chattering"),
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
            Failure::SpineLimit { .. } => "spine_limit",
            Failure::LegCollapsed { .. } => "leg_collapsed",
            Failure::NoApex => "no_apex",
            Failure::MissingFootfall => "missing_footfall",
            Failure::NonFinite => "non_finite",
            Failure::EventStorm => "event_storm",
        }
    }
}

/// Simulation settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimConfig {
    /// Integrator tolerances.
    pub tolerances: Tolerances,
    /// |th2|, |th3| beyond this fail, rad (60 deg, as the 8-DOF's).
    pub pitch_limit: f64,
    /// |th3 - th2| beyond this fails, rad (90 deg: the spine folds).
    pub spine_limit: f64,
    /// A stance leg shorter than this fraction of its rest length fails.
    pub min_leg_fraction: f64,
    /// A step without an apex for this long fails, s.
    pub step_time_limit: f64,
    /// Check the failure guards (off only for conservation tests, where a
    /// passive robot may fold up).
    pub failure_checks: bool,
    /// Most events one [`Simulator::advance`] may handle.
    pub max_events: usize,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            // Newton differentiates the map: integrate far tighter than a
            // closed-loop run needs (the map's noise is then ~1e-9).
            tolerances: Tolerances {
                relative: 1e-9,
                absolute: 1e-11,
                ..Tolerances::default()
            },
            pitch_limit: 60f64.to_radians(),
            spine_limit: 90f64.to_radians(),
            min_leg_fraction: 0.3,
            step_time_limit: 2.0,
            failure_checks: true,
            max_events: 64,
        }
    }
}

/// One leg's contact mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LegMode {
    /// Toe pinned at this point.
    Stance {
        /// The touchdown point, m.
        anchor: [f64; 2],
    },
    /// In the air, at its touchdown angle.
    Swing {
        /// The touchdown test is armed (the toe has cleared the ground).
        armed: bool,
    },
}

/// A touchdown, for footholds.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Touchdown {
    /// When, s.
    pub time: f64,
    /// Which leg.
    pub leg: Leg,
    /// The toe's x, m.
    pub x: f64,
}

/// The complete hybrid state.
#[derive(Debug, Clone, PartialEq)]
pub struct HybridState {
    /// Time, s.
    pub time: f64,
    /// `[z, z']`.
    pub x: State,
    /// Leg modes `[rear, front]`.
    pub legs: [LegMode; 2],
    /// Which flight ends in an apex.
    pub phase: PhaseMachine,
    /// The servo's clock: time and body angle at the rear touchdown, while
    /// the rear toe is pinned.
    pub servo_clock: Option<(f64, f64)>,
    /// Energy the leg springs held at liftoffs, J.
    pub released_energy: f64,
    /// Work the rear hip motor has done, J.
    pub actuator_work: f64,
    /// Energy the dampers have taken out, J.
    pub dissipated_energy: f64,
}

/// What [`Simulator::advance`] reached.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Advance {
    /// The requested time.
    Reached,
    /// A flight apex (the Poincare section).
    Apex,
    /// A touchdown or a liftoff.
    ContactChange,
}

/// Integrated vector: `[z, z', t, actuator work, dissipated energy]`.
const AUGMENTED: usize = STATE_DIM + 3;
const TIME: usize = STATE_DIM;
const WORK: usize = STATE_DIM + 1;
const DISSIPATED: usize = STATE_DIM + 2;
type Augmented = [f64; AUGMENTED];

const GUARDS: usize = 10;
const GUARD_APEX: usize = 2;
const GUARD_BODY: usize = 3;
const GUARD_PITCH: usize = 6;
const GUARD_SPINE: usize = 7;
const GUARD_LEG_LENGTH: usize = 8;

/// Integrates `y' = f(y)` to `t_end`, stopping at the first guard crossing:
/// the one place the simulation calls the integrator.
fn integrate_segment(
    integrator: &mut Dopri5<AUGMENTED>,
    f: &impl Fn(&Augmented) -> Augmented,
    guards: &impl Fn(&Augmented) -> [f64; GUARDS],
    y: &mut Augmented,
    t_end: f64,
) -> Stop<AUGMENTED> {
    let mut t = y[TIME];
    // Time is carried in the state; the integrator's time argument is unused.
    integrator.integrate(
        &|_, y: &Augmented| f(y),
        &|_, y: &Augmented| guards(y),
        &mut t,
        y,
        t_end,
    )
}

/// The simulator: model, servo, controller, terrain and hybrid state.
#[derive(Debug, Clone)]
pub struct Simulator {
    /// The model.
    pub model: Model,
    /// The body-angle servo.
    pub servo: PitchServo,
    /// The controller in use (switched at apexes).
    pub controller: Controller,
    /// The ground.
    pub terrain: Terrain,
    /// Settings.
    pub config: SimConfig,
    /// The state.
    pub state: HybridState,
    /// Touchdowns since the log was last cleared.
    pub touchdowns: Vec<Touchdown>,
    integrator: Dopri5<AUGMENTED>,
}

impl Simulator {
    /// A simulator in flight at `x`, at an apex (both legs in the air).
    pub fn at_apex(
        model: Model,
        servo: PitchServo,
        controller: Controller,
        terrain: Terrain,
        config: SimConfig,
        x: State,
    ) -> Simulator {
        let mut sim = Simulator {
            model,
            servo,
            controller,
            terrain,
            config,
            state: HybridState {
                time: 0.0,
                x,
                legs: [LegMode::Swing { armed: true }; 2],
                phase: PhaseMachine::at_apex(),
                servo_clock: None,
                released_energy: 0.0,
                actuator_work: 0.0,
                dissipated_energy: 0.0,
            },
            touchdowns: Vec::new(),
            integrator: Dopri5::new(config.tolerances, 1e-4),
        };
        for leg in Leg::BOTH {
            sim.state.legs[leg.index()] = LegMode::Swing {
                armed: sim.toe_height(leg, &x) > 0.0,
            };
        }
        sim
    }

    /// Pinned toes now.
    pub fn anchors(&self) -> Anchors {
        self.state.legs.map(|m| match m {
            LegMode::Stance { anchor } => Some(anchor),
            LegMode::Swing { .. } => None,
        })
    }

    /// Mechanical energy now, plus what liftoffs released and the dampers
    /// took, minus what the motor put in: constant (to integration accuracy).
    pub fn energy_balance(&self) -> f64 {
        self.model.energy(&self.state.x, &self.anchors())
            + self.state.released_energy
            + self.state.dissipated_energy
            - self.state.actuator_work
    }

    /// Height of a swinging leg's toe at its touchdown angle and rest length, m.
    pub fn toe_height(&self, leg: Leg, x: &State) -> f64 {
        let (z, _) = split(x);
        let hip = self.model.position(BodyPoint::hip(leg), &z);
        hip[1]
            + self.model.params.rest_length(leg)
                * self.controller.touchdown_angle(leg.index()).sin()
    }

    fn toe_position(&self, leg: Leg, x: &State) -> [f64; 2] {
        let (z, _) = split(x);
        let hip = self.model.position(BodyPoint::hip(leg), &z);
        let (s, c) = self.controller.touchdown_angle(leg.index()).sin_cos();
        let l0 = self.model.params.rest_length(leg);
        [hip[0] + l0 * c, hip[1] + l0 * s]
    }

    /// The rear hip torque at time `t` and state `x` (zero unless the rear
    /// toe is pinned).
    fn rear_hip_torque(&self, t: f64, x: &State) -> f64 {
        match self.state.servo_clock {
            Some((t0, angle0)) => {
                let (z, zd) = split(x);
                let reference = self.controller.reference(t - t0, angle0);
                self.servo.rear_hip_torque(reference, &z, &zd)
            }
            None => 0.0,
        }
    }

    fn derivative(&self, y: &Augmented, anchors: &Anchors) -> Augmented {
        let x: State = core::array::from_fn(|k| y[k]);
        let torque = self.rear_hip_torque(y[TIME], &x);
        let mut d = [f64::NAN; AUGMENTED];
        if let Some(dynamics) = self.model.dynamics(&x, anchors, torque) {
            d[..DOF].copy_from_slice(&x[DOF..]);
            d[DOF..STATE_DIM].copy_from_slice(&dynamics.acceleration);
            d[TIME] = 1.0;
            d[WORK] = dynamics.forces.actuator_power;
            d[DISSIPATED] = dynamics.forces.dissipated_power;
        }
        d
    }

    fn guards(&self, y: &Augmented, anchors: &Anchors) -> [f64; GUARDS] {
        let x: State = core::array::from_fn(|k| y[k]);
        let (z, zd) = split(&x);
        let mut g = [f64::INFINITY; GUARDS];
        let mut legs = [None; 2];
        if anchors.iter().any(Option::is_some) {
            let torque = self.rear_hip_torque(y[TIME], &x);
            legs = self.model.forces(&z, &zd, anchors, torque).legs;
        }
        for leg in Leg::BOTH {
            let i = leg.index();
            match (self.state.legs[i], legs[i]) {
                (LegMode::Stance { .. }, Some(load)) => {
                    g[i] = load.axial;
                    if self.config.failure_checks {
                        g[GUARD_LEG_LENGTH + i] = load.length
                            - self.config.min_leg_fraction * self.model.params.rest_length(leg);
                    }
                }
                (LegMode::Swing { armed }, _) => {
                    let h = self.toe_height(leg, &x);
                    g[i] = if armed { h } else { -h };
                }
                (LegMode::Stance { .. }, None) => g[i] = f64::NAN,
            }
        }
        if self.state.phase.phase() == GaitPhase::Ascending && anchors.iter().all(Option::is_none) {
            g[GUARD_APEX] = self.model.com(&z, &zd).1[1];
        }
        if self.config.failure_checks {
            for (k, point) in BodyPoint::ALL.iter().enumerate() {
                g[GUARD_BODY + k] = self.model.position(*point, &z)[1];
            }
            g[GUARD_PITCH] = self.config.pitch_limit - z[TH2].abs().max(z[TH3].abs());
            g[GUARD_SPINE] = self.config.spine_limit - (z[TH3] - z[TH2]).abs();
        }
        g
    }

    /// Integrates to `t_end`, handling every event on the way; stops early
    /// at a contact change or an apex.
    pub fn advance(&mut self, t_end: f64) -> Result<Advance, Failure> {
        for _ in 0..self.config.max_events {
            if !self.state.x.iter().all(|v| v.is_finite()) {
                return Err(Failure::NonFinite);
            }
            // The reference's switch is a breakpoint: its kink lands on a
            // step boundary, so the map stays smooth in t_switch.
            let mut target = t_end;
            if let Some((t0, _)) = self.state.servo_clock {
                let switch = t0 + self.controller.t_switch;
                if switch > self.state.time && switch < target {
                    target = switch;
                }
            }
            let anchors = self.anchors();
            let mut y: Augmented = core::array::from_fn(|k| match k {
                TIME => self.state.time,
                WORK => self.state.actuator_work,
                DISSIPATED => self.state.dissipated_energy,
                _ => self.state.x[k],
            });
            let mut integrator = self.integrator.clone();
            let stop = integrate_segment(
                &mut integrator,
                &|y: &Augmented| self.derivative(y, &anchors),
                &|y: &Augmented| self.guards(y, &anchors),
                &mut y,
                target,
            );
            self.integrator = integrator;
            let (reached, time, guard) = match stop {
                Stop::Reached => (y, target, None),
                Stop::Guard { index, time, state } => (state, time, Some(index)),
                Stop::Failed => return Err(Failure::NonFinite),
            };
            self.state.x = core::array::from_fn(|k| reached[k]);
            self.state.time = time;
            self.state.actuator_work = reached[WORK];
            self.state.dissipated_energy = reached[DISSIPATED];
            match guard {
                None if target >= t_end => return Ok(Advance::Reached),
                None => {}
                Some(index) => {
                    if let Some(a) = self.apply(index)? {
                        return Ok(a);
                    }
                }
            }
        }
        Err(Failure::EventStorm)
    }

    /// Applies the transition of guard `index` at the current state.
    fn apply(&mut self, index: usize) -> Result<Option<Advance>, Failure> {
        let x = self.state.x;
        let (z, zd) = split(&x);
        match index {
            0 | 1 => {
                let leg = Leg::BOTH[index];
                match self.state.legs[index] {
                    LegMode::Stance { .. } => {
                        let anchors = self.anchors();
                        self.state.released_energy +=
                            self.model.leg_spring_energy(leg, &z, &anchors);
                        self.state.legs[index] = LegMode::Swing { armed: false };
                        if leg == Leg::Rear {
                            self.state.servo_clock = None;
                        }
                    }
                    LegMode::Swing { armed: false } => {
                        self.state.legs[index] = LegMode::Swing { armed: true };
                        return Ok(None);
                    }
                    LegMode::Swing { armed: true } => {
                        let toe = self.toe_position(leg, &x);
                        self.touchdowns.push(Touchdown {
                            time: self.state.time,
                            leg,
                            x: toe[0],
                        });
                        if self.terrain.gap_at(toe[0]).is_some() {
                            return Err(Failure::ToeInGap { leg, x: toe[0] });
                        }
                        self.state.legs[index] = LegMode::Stance { anchor: toe };
                        if leg == Leg::Rear {
                            self.state.servo_clock = Some((self.state.time, body_angle(&z)));
                        }
                    }
                }
                let anchors = self.anchors();
                let vy = self.model.com(&z, &zd).1[1];
                let apex =
                    self.state
                        .phase
                        .update(anchors[0].is_some(), anchors[1].is_some(), vy as f32);
                Ok(Some(if apex {
                    Advance::Apex
                } else {
                    Advance::ContactChange
                }))
            }
            GUARD_APEX => {
                self.state.phase.update(false, false, 0.0);
                Ok(Some(Advance::Apex))
            }
            GUARD_PITCH => Err(Failure::PitchLimit {
                angle: if z[TH2].abs() >= z[TH3].abs() {
                    z[TH2]
                } else {
                    z[TH3]
                },
            }),
            GUARD_SPINE => Err(Failure::SpineLimit {
                bend: z[TH3] - z[TH2],
            }),
            k if k >= GUARD_LEG_LENGTH => Err(Failure::LegCollapsed {
                leg: Leg::BOTH[(k - GUARD_LEG_LENGTH).min(1)],
            }),
            k => Err(Failure::BodyOnGround {
                point: BodyPoint::ALL[(k - GUARD_BODY).min(2)],
            }),
        }
    }

    /// Runs from this apex to the next with `controller`. The record holds
    /// the footfalls; whether they give a step length is
    /// [`StepRecord::step_length`]'s to say.
    pub fn step(&mut self, controller: Controller) -> Result<StepRecord, Failure> {
        self.controller = controller;
        let start_time = self.state.time;
        let start = self.state.x;
        self.touchdowns.clear();
        let limit = start_time + self.config.step_time_limit;
        let mut rear_touchdown_state = None;
        loop {
            match self.advance(limit)? {
                Advance::Apex => break,
                Advance::Reached => return Err(Failure::NoApex),
                Advance::ContactChange => {
                    if rear_touchdown_state.is_none()
                        && self
                            .touchdowns
                            .last()
                            .is_some_and(|t| t.leg == Leg::Rear && t.time == self.state.time)
                    {
                        rear_touchdown_state = Some(self.state.x);
                    }
                }
            }
        }
        Ok(StepRecord {
            controller,
            start_time,
            end_time: self.state.time,
            start,
            end: self.state.x,
            touchdowns: self.touchdowns.clone(),
            rear_touchdown_state,
        })
    }
}

/// What one apex-to-apex step did.
#[derive(Debug, Clone, PartialEq)]
pub struct StepRecord {
    /// The controller of the step.
    pub controller: Controller,
    /// Start (apex) time, s.
    pub start_time: f64,
    /// End (next apex) time, s.
    pub end_time: f64,
    /// State at the start apex.
    pub start: State,
    /// State at the end apex.
    pub end: State,
    /// Touchdowns in order.
    pub touchdowns: Vec<Touchdown>,
    /// State at the first rear touchdown.
    pub rear_touchdown_state: Option<State>,
}

impl StepRecord {
    /// The step length L of Sec. III-B: the step's first rear foothold
    /// relative to its first front foothold. The paper's "rear foothold of
    /// the current step relative to the front foothold of the previous step"
    /// is the same pair of footfalls when the front lands first (its steps
    /// start at the rear touchdown, ours at the apex before the front one).
    /// When the rear lands first, L is still this difference: it is
    /// continuous as the two touchdowns pass each other.
    pub fn step_length(&self) -> Result<f64, Failure> {
        let first = |leg: Leg| {
            self.touchdowns
                .iter()
                .find(|t| t.leg == leg)
                .map(|t| t.x)
                .ok_or(Failure::MissingFootfall)
        };
        Ok(first(Leg::Rear)? - first(Leg::Front)?)
    }

    /// Apex-to-apex time, s.
    pub fn period(&self) -> f64 {
        self.end_time - self.start_time
    }

    /// Rear hip advance over the step, m.
    pub fn hip_advance(&self) -> f64 {
        self.end[0] - self.start[0]
    }
}
