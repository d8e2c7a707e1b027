//! The hybrid simulation: continuous dynamics between events, exact events
//! (touchdown, liftoff, swing clearance, apex, failure) in between.
//!
//! Each leg is in one of two modes:
//! * **stance**: its toe anchored where it touched down on the surface
//!   (eqs. 16-17); it lifts off when the ground would pull (`f_y <
//!   -`[`LIFTOFF_PULL`]). The
//!   ground spring's deflection at that instant stays in the massless
//!   surface, which relaxes back with `c_gnd / k_gnd` ([`GroundDent`]); its
//!   energy is counted as released ([`HybridState::released_ground_energy`])
//!   and taken back should the toe meet the still-relaxing surface again.
//! * **swing**: the toe touches down when it reaches the surface under it
//!   (y = 0, or the relaxing dent it has just left). The toe is the real toe
//!   mass: it is never below the surface out of contact. The dent's
//!   clearance starts at exactly zero at the liftoff, and until the toe has
//!   risen [`LIFTOFF_CLEARANCE`] (1 um) above the dent it meets it only that
//!   far below its surface: neither rounding nor the integrator's noise on
//!   a toe that leaves gently puts it back in contact.
//!
//! What the firmware reads is each foot's contact switch
//! ([`HybridState::switch`]): it closes at a touchdown and opens only once
//! the toe has risen [`FOOT_SWITCH_TRAVEL`] above the surface, so the
//! firmware's change of law at a liftoff does not press the toe back into
//! the dent it has just left.
//!
//! The 4-bar linkage of paper Sec. IV-A is physical here: in swing, while a
//! leg is further than `swing_clearance_window` (2 deg) from its commanded
//! touchdown angle, the linkage shortens the leg spring's rest length by
//! `swing_retraction` (0.05 m) and the spring pulls the toe up; within the
//! window the rest length is rL0 again and the toe extends. The linkage is
//! a motion, not a switch: each change of the rest length is a ramp over
//! `retraction_time` (20 ms) from the length and rate it has
//! ([`RestRamp`]), which runs on into a stance that begins before it ends;
//! otherwise a stance keeps the rest length its leg had at touchdown. The
//! linkage is an actuator: its work, the leg force times the rest length's
//! rate, is the ledger's ([`crate::ledger`]), and no energy appears that no
//! actuator supplied.
//!
//! Coulomb friction is off by default: the paper's ground (eqs. 16-17)
//! holds any horizontal force. With [`SimConfig::friction_mu`] a toe in
//! stance sticks while the spring-damper force is within the cone, `|f_x|
//! <= mu f_y`, and slides where it would leave it ([`Sliding`]): the
//! horizontal force is then `s mu f_y`, `s` the sign it had, and the
//! massless surface under the toe carries it, its shear known in closed
//! form ([`Slip`]). The toe sticks again where it moves with the surface,
//! anchored at the surface's rest point then; the force and the energy are
//! continuous at both changes, and friction's work, `mu f_y` times the
//! sliding speed, is the ledger's. A sliding toe whose vertical force falls
//! below zero carries no friction (until it is back above
//! [`RELOAD_PUSH`]), and lifts off as any toe.
//!
//! Events at one instant that make no progress end the run: more than
//! [`EVENT_BURST_LIMIT`] contact or clearance events within
//! [`EVENT_BURST_WINDOW`] is an [`Failure::EventStorm`].

use crate::equations::TrigMemo;
use crate::integrator::{Dopri5, Stop, Tolerances};
use crate::ledger::{motor_work, Ledger, PowerQuadrature, Powers};
use crate::model::Mechanics;
use crate::model::{
    split, Actuation, Anchors, DiscreteState, Leg, Model, Ramps, RestRamp, Slip, State,
};
use crate::rosenbrock::Ros34pw2;
use crate::terrain::Terrain;
use canid_shared::kinematics::{Pose, BODY_POINT_NAMES};
use canid_shared::params::within_clearance_window;
use canid_shared::phase::{GaitPhase, PhaseMachine};
use canid_shared::{Coordinate, DOF};
use core::fmt;

/// Why the robot failed: the mesh's absorbing state.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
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
    /// More contact and clearance events in a short time than a physical
    /// bound allows: chattering, or an event loop without progress.
    EventStorm {
        /// Events in the burst.
        events: u32,
        /// When the burst began, s.
        time: f64,
    },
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
            Failure::EventStorm { events, time } => write!(
                f,
                "event storm: {events} contact or clearance events within {} us from t = {time:.6} s (chattering, no progress)",
                EVENT_BURST_WINDOW * 1e6
            ),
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
            Failure::EventStorm { .. } => "event_storm",
            Failure::LinkLost => "link_lost",
        }
    }
}

/// One leg's contact mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LegMode {
    /// Toe on the ground, anchored at this point.
    Stance {
        /// Where the ground spring is at rest (the touchdown point on the
        /// surface).
        anchor: [f64; 2],
        /// The 4-bar had the leg extended at touchdown; it keeps that rest
        /// length through the stance.
        extended: bool,
        /// The ground pulls on the toe (`f_y < -LIFTOFF_PULL`), but the toe
        /// would not leave the surface if the contact ended: see
        /// [`Simulator::separation_acceleration`].
        adhering: bool,
        /// The toe slides on the ground (Coulomb friction on,
        /// [`SimConfig::friction_mu`]); `None`: it sticks at `anchor`.
        slip: Option<Sliding>,
    },
    /// Toe in the air.
    Swing {
        /// The 4-bar has the leg at full rest length (within the clearance
        /// window of its target), or holds the toe retracted.
        extended: bool,
        /// The ground this toe left, still relaxing after its liftoff.
        dent: Option<GroundDent>,
        /// The toe has risen [`LIFTOFF_CLEARANCE`] above the dent since it
        /// left it (or left no dent); until then it meets the dent only that
        /// far below its surface.
        clear: bool,
    },
}

impl LegMode {
    /// True in stance.
    pub fn in_contact(&self) -> bool {
        matches!(self, LegMode::Stance { .. })
    }

    /// Whether the 4-bar has the leg at full length.
    pub fn extended(&self) -> bool {
        match *self {
            LegMode::Stance { extended, .. } | LegMode::Swing { extended, .. } => extended,
        }
    }
}

/// A toe in stance sliding on the ground: the hybrid state of its slip
/// (what the dynamics see of it is [`Sliding::surface`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sliding {
    /// The sign `s` of the friction force on the toe, `f_x = s mu f_y`: the
    /// sign of the spring-damper force (eq. 16) the ground could not hold.
    /// The toe slides the other way over the surface, so friction takes
    /// energy, never gives it.
    pub sign: f64,
    /// The ground pulls (`f_y` fell below zero): friction carries nothing
    /// until it pushes with [`RELOAD_PUSH`] again.
    pub unloaded: bool,
    /// The surface under the toe ([`Slip`]).
    pub surface: Slip,
    /// Where the foothold (the surface's rest point) was when the slip
    /// began, m (world x).
    pub from: f64,
    /// When the slip began, s.
    pub began: f64,
}

/// One slip of a toe, logged when it ends.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct SlipEvent {
    /// Which leg.
    pub leg: Leg,
    /// When the slip began, s.
    pub began: f64,
    /// When it ended, s.
    pub ended: f64,
    /// How far the foothold moved (world x; negative: backwards), m.
    pub distance: f64,
    /// It ended at the toe's liftoff (false: the toe stuck again).
    pub at_liftoff: bool,
}

/// A touchdown within this horizontal distance of where the toe lifted off,
/// while the dent there still relaxes, meets the ground it has just left:
/// no new foothold, m.
pub const SAME_FOOTHOLD: f64 = 0.01;

/// The ground a toe has just left. The Kelvin-Voigt ground of eqs. (16-17)
/// is a massless spring-damper: at liftoff (`f = 0`) its surface still holds
/// the deflection the toe gave it, and it relaxes back freely,
/// `c d' = -k d`, i.e. with the time constant `c_gnd / k_gnd` (1.5 ms). A toe
/// that comes down again before the surface has recovered meets the surface
/// where it is, with the deflection it still has: the toe never goes below
/// the ground out of contact, and no energy appears at the new contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundDent {
    /// When the toe lifted off, s.
    pub liftoff_time: f64,
    /// The rest point of the surface there (the stance's anchor).
    pub anchor: [f64; 2],
    /// The surface's deflection from `anchor` at liftoff, m.
    pub deflection: [f64; 2],
}

impl GroundDent {
    /// The surface's deflection at time `t`, m.
    pub fn deflection_at(&self, t: f64, time_constant: f64) -> [f64; 2] {
        let decay = if time_constant > 0.0 {
            (-(t - self.liftoff_time) / time_constant).exp()
        } else {
            0.0
        };
        [self.deflection[0] * decay, self.deflection[1] * decay]
    }

    /// The surface height at time `t`, m.
    pub fn height_at(&self, t: f64, time_constant: f64) -> f64 {
        self.anchor[1] + self.deflection_at(t, time_constant)[1]
    }

    /// How high a toe at height `toe_y` is above the surface at time `t`,
    /// m: exactly zero at the liftoff for the toe that made the dent (its
    /// deflection is that toe's height over the anchor, and the decay is
    /// exactly 1 there), so that rounding cannot put a toe that has just
    /// lifted off below the surface it left.
    pub fn clearance(&self, toe_y: f64, t: f64, time_constant: f64) -> f64 {
        (toe_y - self.anchor[1]) - self.deflection_at(t, time_constant)[1]
    }

    /// The surface's vertical velocity at time `t`, m/s (it relaxes back
    /// towards its rest height).
    pub fn rate_at(&self, t: f64, time_constant: f64) -> f64 {
        if time_constant > 0.0 {
            -self.deflection_at(t, time_constant)[1] / time_constant
        } else {
            0.0
        }
    }
}

/// A contact event, for footholds and logs.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ContactEvent {
    /// When, s.
    pub time: f64,
    /// Which leg.
    pub leg: Leg,
    /// True for touchdown, false for liftoff.
    pub touchdown: bool,
    /// A touchdown on the still-relaxing dent of the toe's last liftoff,
    /// within [`SAME_FOOTHOLD`] of where it left: the toe meets again the
    /// ground it has just left (no foothold of its own).
    pub on_dent: bool,
    /// Toe position, m.
    pub position: [f64; 2],
    /// At a touchdown, the toe's vertical velocity relative to the surface
    /// it meets (negative: coming down onto it), m/s; 0 at a liftoff.
    pub approach_velocity: f64,
    /// At a touchdown, whether the toe had risen [`LIFTOFF_CLEARANCE`] above
    /// the surface since its liftoff (false: it was pressed that far into
    /// the dent it left without rising clear of it first); true at a
    /// liftoff.
    pub rose_clear: bool,
}

impl ContactEvent {
    /// A touchdown on new ground: a foothold (not a toe meeting again the
    /// dent it has just left).
    pub fn is_foothold(&self) -> bool {
        self.touchdown && !self.on_dent
    }
}

/// The state of the two 4-bar linkages, which the apex state (the
/// Poincare section, [`crate::ApexState`]) does not hold: per leg, where
/// its mode puts the linkage and the ramp under way to there, if any.
///
/// A retraction starts at a liftoff and an extension where the swinging toe
/// enters its clearance window, each taking
/// [`ModelParams::retraction_time`] (20 ms): an apex can come while one is
/// under way (measured: at 44 % of the apexes of random runs), and a run
/// restarted from the apex state alone, its linkages settled
/// ([`Simulator::settle_linkages`]), is not the run that continues from
/// there (its first foothold 15 mm off at p90). Read at an apex with
/// [`Simulator::linkages`] and given to the restart with
/// [`Simulator::restore_linkages`], the restart continues the run.
///
/// The ramps' start times are relative to the time the linkages were read
/// (so at or before 0): a restart begins at its own clock (the closed loop
/// starts each step at t = 0).
///
/// [`ModelParams::retraction_time`]: canid_shared::ModelParams::retraction_time
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Linkages {
    /// Whether each leg's mode has its linkage extended (full rest length)
    /// or retracted, [rear, front]: where a ramp under way ends.
    pub extended: [bool; 2],
    /// The ramps under way, [rear, front], with [`RestRamp::t0`] relative to
    /// the time the linkages were read (`None`: the linkage is at rest).
    pub ramps: Ramps,
}

impl Linkages {
    /// Whether a ramp is under way on either leg.
    pub fn moving(&self) -> bool {
        self.ramps.iter().any(Option::is_some)
    }
}

/// The integration method.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IntegratorKind {
    /// Dormand-Prince 5(4), explicit: the reference at tight tolerances.
    Dopri5,
    /// ROS34PW2, linearly implicit in the stiff toe modes: the fast path.
    Ros34pw2,
}

/// Simulation settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimConfig {
    /// Which integrator.
    pub integrator: IntegratorKind,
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
    /// Coulomb friction of the floor, the coefficient mu (`None`, the
    /// default: the paper's ground, eqs. 16-17, which holds any horizontal
    /// force). With it, the horizontal ground force on a toe is at most mu
    /// times the vertical one: where the Kelvin-Voigt force would exceed
    /// that, the toe slides with `|f_x| = mu f_y` until it moves with the
    /// surface again ([`Sliding`]). A property of the floor: the firmware
    /// never sees it. A finite number of at least 0
    /// ([`SimConfig::with_friction_mu`] checks it).
    pub friction_mu: Option<f64>,
}

/// The fast path's tolerances (ROS34PW2, relative 1e-4, absolute 1e-6):
/// its apex map is as close to the reference's as the reference is to
/// itself from a start moved by about 1e-5 (a twentieth of the velocity
/// quantum of the bus); see the accuracy test in `tests/integrators.rs`.
pub const FAST_TOLERANCES: Tolerances = Tolerances {
    relative: 1e-4,
    absolute: 1e-6,
    max_step: 5e-3,
    min_step: 1e-12,
};

impl SimConfig {
    /// These settings on a floor of Coulomb friction `mu`
    /// ([`SimConfig::friction_mu`]); `None` for a `mu` that is not a finite
    /// number of at least 0 (0 is a floor without friction: every toe
    /// slides).
    pub fn with_friction_mu(self, mu: f64) -> Option<SimConfig> {
        (mu.is_finite() && mu >= 0.0).then_some(SimConfig {
            friction_mu: Some(mu),
            ..self
        })
    }

    /// The reference: DOPRI5 at relative 1e-10 (the limit-cycle search, and
    /// the oracle the fast path is tested against).
    pub fn reference() -> SimConfig {
        SimConfig {
            integrator: IntegratorKind::Dopri5,
            tolerances: Tolerances::TIGHT,
            ..SimConfig::default()
        }
    }
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            integrator: IntegratorKind::Ros34pw2,
            tolerances: FAST_TOLERANCES,
            pitch_limit: 60f64.to_radians(),
            step_time_limit: 2.0,
            swing_clearance: true,
            failure_checks: true,
            friction_mu: None,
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
    /// The step phase (which flight ends in an apex): the machine the
    /// firmware runs on its sensor samples ([`canid_shared::phase`]), here
    /// driven by exact events.
    pub phase: PhaseMachine,
    /// Energy the ground springs held at liftoffs, less what relaxing ground
    /// gave back at renewed contacts, J (left the model's energy).
    pub released_ground_energy: f64,
    /// The 4-bar linkages' ramps under way, [rear, front].
    pub ramps: Ramps,
    /// Time the toes spent adhering (see [`LegMode::Stance::adhering`]), s.
    pub adhesion_time: f64,
    /// The largest change of [`Simulator::energy_with_released`] across one
    /// discrete transition, J: every transition keeps the energy balance, so
    /// this stays at rounding level even with damping and actuation on.
    pub largest_transition_energy_jump: f64,
    /// What each foot's contact switch reads, [rear, front]: what the
    /// firmware sees ([`crate::sensing`]). It closes at a touchdown and,
    /// after a liftoff, opens only once the toe is [`FOOT_SWITCH_TRAVEL`]
    /// above the surface under it; a toe that meets the ground again before
    /// is no liftoff to the firmware.
    pub switch: [bool; 2],
    /// Where the energy went since [`Simulator::open_ledger`], when it was
    /// asked for.
    pub ledger: Option<Ledger>,
    /// The most contact and clearance events counted in one burst
    /// ([`EVENT_BURST_WINDOW`]) so far: how close the run came to an
    /// [`Failure::EventStorm`] ([`EVENT_BURST_LIMIT`]).
    pub largest_event_burst: u32,
    /// Slips begun since the start (friction on only).
    pub slip_count: u64,
    /// How far the slips that ended moved their footholds, summed, m.
    pub slip_distance: f64,
}

/// What [`Simulator::advance`] reached.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Advance {
    /// The requested time.
    Reached,
    /// A flight apex (the Poincare section), at the current time.
    Apex,
    /// A foot's contact switch changed at the current time (a touchdown,
    /// or a toe risen the switch's travel after its liftoff), and the
    /// firmware runs a tick on it.
    ContactChange,
}

/// How far a toe must rise above the surface under it after a liftoff
/// before its contact switch opens, m: the switch's travel (0.2 mm). The
/// firmware changes a leg's law when its switch changes (the front hip from
/// zero torque in stance to swing PD), and at the liftoff instant that
/// change would press the toe back into the dent it has just left, a
/// liftoff undone at once. With the travel the law changes once the toe is
/// clear, while the linkage's retraction and the leg's own motion lift it.
/// 0.2 mm is a small travel for a switch and well above how far a toe
/// bounces off the ground without leaving it.
pub const FOOT_SWITCH_TRAVEL: f64 = 2e-4;

/// How far a toe that has just lifted off must rise above the dent it left
/// before it meets that dent at its surface again, m (1 um); until then it
/// meets it only this far below its surface, the ground spring taking over
/// exactly the surface's deflection there. A retraction lifts the toe off
/// gently (the linkage's rate starts at zero), and for the first
/// microseconds the toe's height over the relaxing dent (nanometres) is
/// below what the fast integrator resolves (its absolute tolerance is 1e-6
/// on positions): its noise there is no new contact
/// (docs/physics-tests.md). A micrometre is far below any surface's
/// roughness.
pub const LIFTOFF_CLEARANCE: f64 = 1e-6;

/// A stance ends when the ground would pull the toe down with more than
/// this, N. Not zero: where the vertical force only touches zero (a light
/// bounce fading out), the integrator's noise on it (~1e-3 N at the default
/// tolerances) would otherwise make a liftoff that the toe, still moving
/// with the surface, undoes at once. 0.01 N is a ten-thousandth of the
/// robot's weight; the work it does before a real liftoff is negligible.
pub const LIFTOFF_PULL: f64 = 1e-2;

/// How many contact and clearance events may fall within
/// [`EVENT_BURST_WINDOW`]: both legs touching down and lifting off and
/// crossing their clearance windows is eight, and the limit leaves room for
/// four more (an adhering toe's end among them); beyond it is chattering.
/// A toe's slip beginning and ending, and its load's loss and return, count
/// too. The foot switches, a toe rising clear of its dent and the ramps'
/// ends happen once each per liftoff or ramp and are not counted.
pub const EVENT_BURST_LIMIT: u32 = 12;

/// A sliding toe whose vertical ground force fell below zero carries
/// friction again once the ground pushes with this much, N. Friction is
/// zero in between, well within `mu f_y`; without the band, noise on a
/// vertical force that only touches zero would switch the friction on and
/// off (the same noise as [`LIFTOFF_PULL`]'s).
pub const RELOAD_PUSH: f64 = 1e-2;

/// The span of an event burst, s.
pub const EVENT_BURST_WINDOW: f64 = 1e-5;

const GUARDS: usize = 19;
const GUARD_CLEARANCE: usize = 2;
const GUARD_SWITCH: usize = 11;
const GUARD_CLEAR: usize = 13;
const GUARD_BODY: usize = 4;
const GUARD_PITCH: usize = 9;
const GUARD_APEX: usize = 10;
/// Stick to slip, or slip to stick, [rear, front].
const GUARD_FRICTION: usize = 15;
/// A sliding toe's load lost, or back, [rear, front].
const GUARD_LOAD: usize = 17;

/// How far a sticking toe's spring-damper force `f` (eqs. 16-17) is inside
/// the friction cone, `mu f_y - |f_x|`, N.
fn friction_margin(mu: f64, f: [f64; 2]) -> f64 {
    mu * f[1] - f[0].abs()
}

/// The integrator in use, with its step-size memory.
#[derive(Debug, Clone)]
enum Stepper {
    Dopri5(Dopri5<{ 2 * DOF }>),
    Ros34pw2(Ros34pw2),
}

impl Stepper {
    fn new(config: &SimConfig) -> Stepper {
        match config.integrator {
            IntegratorKind::Dopri5 => Stepper::Dopri5(Dopri5::new(config.tolerances, 1e-4)),
            IntegratorKind::Ros34pw2 => Stepper::Ros34pw2(Ros34pw2::new(config.tolerances, 1e-4)),
        }
    }
}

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
    integrator: Stepper,
    /// Contact events since the log was last cleared.
    pub contact_log: Vec<ContactEvent>,
    /// Slips that ended since the log was last cleared.
    pub slip_log: Vec<SlipEvent>,
    /// When each leg's friction mode last changed (its touchdown, a slip's
    /// start or end, the load's loss or return), s: the friction guard that
    /// would undo the change cannot fire at that instant, where it is zero
    /// but for rounding.
    friction_since: [f64; 2],
    /// The current burst of events: (start time, count).
    burst: (f64, u32),
    /// When the current adhesion began, s.
    adhesion_started: f64,
    /// The guards' trigonometry, shared with the integrator's linearization.
    trig: TrigMemo,
    /// The integration has begun ([`Simulator::settle_linkages`]).
    started: bool,
    /// The linkages were restored ([`Simulator::restore_linkages`]): they
    /// are the run's own and [`Simulator::settle_linkages`] leaves them.
    restored: bool,
}

impl Simulator {
    /// A simulator starting in flight at `x` (both legs swinging, extended
    /// until the first actuation says otherwise), at a flight apex.
    ///
    /// A toe that starts below the ground (not over a gap) has just lifted
    /// off it: an apex can come the instant a toe leaves the ground, with
    /// the toe still in the dent it made. It starts on that dent, relaxing
    /// from the toe's depth, as the run it came from had it; without it the
    /// toe would touch down again at once, a step the continuing run never
    /// takes (the apex map restarted from such a state put a foothold 0.3 m
    /// short of the real one).
    pub fn new(
        model: Model,
        terrain: Terrain,
        config: SimConfig,
        time: f64,
        x: State,
    ) -> Simulator {
        let (q, _) = split(&x);
        // A toe that starts on its dent presses its switch still.
        let mut switch = [false; 2];
        let legs = Leg::BOTH.map(|leg| {
            let toe = model.toe_position(leg, &q);
            let dent =
                (toe[1] < 0.0 && terrain.gap_at(toe[0]).is_none() && model.params.c_ground > 0.0)
                    .then_some(GroundDent {
                        liftoff_time: time,
                        anchor: [toe[0], 0.0],
                        deflection: [0.0, toe[1]],
                    });
            switch[leg.index()] = dent.is_some();
            LegMode::Swing {
                extended: true,
                dent,
                clear: dent.is_none(),
            }
        });
        Simulator {
            model,
            terrain,
            integrator: Stepper::new(&config),
            config,
            state: HybridState {
                time,
                x,
                legs,
                phase: PhaseMachine::at_apex(),
                released_ground_energy: 0.0,
                ramps: [None; 2],
                adhesion_time: 0.0,
                largest_transition_energy_jump: 0.0,
                switch,
                ledger: None,
                largest_event_burst: 0,
                slip_count: 0,
                slip_distance: 0.0,
            },
            contact_log: Vec::new(),
            slip_log: Vec::new(),
            friction_since: [f64::NAN; 2],
            burst: (f64::NEG_INFINITY, 0),
            adhesion_started: 0.0,
            trig: TrigMemo::default(),
            started: false,
            restored: false,
        }
    }

    /// Integrator statistics: (accepted steps, rejected steps, evaluations).
    pub fn integrator_stats(&self) -> (u64, u64, u64) {
        match &self.integrator {
            Stepper::Dopri5(i) => (i.accepted_steps(), i.rejected_steps(), i.evaluations),
            Stepper::Ros34pw2(i) => (i.accepted_steps(), i.rejected_steps(), i.evaluations),
        }
    }

    /// Anchors of the legs in stance.
    pub fn anchors(&self) -> Anchors {
        self.state.legs.map(|m| match m {
            LegMode::Stance { anchor, .. } => Some(anchor),
            LegMode::Swing { .. } => None,
        })
    }

    /// The surfaces under the sliding toes, each with its offset at the
    /// slip's last change.
    fn slips(&self) -> crate::model::Slips {
        self.state.legs.map(|m| match m {
            LegMode::Stance {
                slip: Some(sliding),
                ..
            } => Some(sliding.surface),
            _ => None,
        })
    }

    /// What the leg modes and the linkages fix for the continuous dynamics
    /// now.
    pub fn discrete(&self) -> DiscreteState {
        self.settled_discrete()
            .at(&self.state.ramps, self.state.time)
    }

    /// What the leg modes fix with every linkage at rest: the rest lengths
    /// of the modes, which the ramps under way replace.
    fn settled_discrete(&self) -> DiscreteState {
        DiscreteState {
            anchors: self.anchors(),
            rest_lengths: self
                .state
                .legs
                .map(|m| self.model.params.spring_rest_length(m.extended())),
            rest_rates: [0.0; 2],
            slips: self.slips(),
        }
    }

    /// The model's mechanical energy now ([`Model::energy`]), J.
    pub fn mechanical_energy(&self) -> f64 {
        self.model.energy(&self.state.x, &self.discrete())
    }

    /// Opens the energy ledger here ([`crate::ledger`]): from now on the
    /// motors' and linkages' work and the dissipation are summed. It costs
    /// a few evaluations of the powers per integrator step and changes no
    /// trajectory.
    pub fn open_ledger(&mut self) {
        self.state.ledger = Some(Ledger::opened_at(self.mechanical_energy()));
    }

    /// How far the mechanical energy is from what the ledger accounts for,
    /// J (`None` without a ledger).
    pub fn ledger_residual(&self) -> Option<f64> {
        let energy = self.mechanical_energy();
        self.state.ledger.map(|l| l.residual(energy))
    }

    /// Total mechanical energy now plus what liftoffs released, J: constant
    /// without damping and actuation (the linkages being at rest), and
    /// across every discrete transition.
    pub fn energy_with_released(&self) -> f64 {
        self.mechanical_energy() + self.state.released_ground_energy
    }

    /// Sets each swinging leg's linkage at rest where the first command's
    /// clearance window puts it (`actuation`'s touchdown targets), at the
    /// start only (before the first [`Simulator::advance`]; later it does
    /// nothing). A state
    /// at an apex has its linkages settled: the retraction a liftoff began
    /// ended long before (it takes [`ModelParams::retraction_time`]). A toe
    /// that starts on its dent has just lifted off: its linkage still holds
    /// the stance's length and starts its ramp from there, as the run the
    /// state came from had it. The energy ledger, if open, opens again.
    ///
    /// That an apex has its linkages settled holds for the starts the
    /// tools make up, not for an apex a run reached: a retraction or an
    /// extension can be under way there ([`Linkages`]). A restart that
    /// continues a run takes the run's ([`Simulator::restore_linkages`]),
    /// and this then does nothing.
    ///
    /// [`ModelParams::retraction_time`]: canid_shared::ModelParams::retraction_time
    pub fn settle_linkages(&mut self, actuation: &Actuation) {
        if self.started || self.restored {
            return;
        }
        let (q, _) = split(&self.state.x);
        for leg in Leg::BOTH {
            let extended = self.in_window(leg, &q, actuation);
            if let LegMode::Swing { dent: None, .. } = self.state.legs[leg.index()] {
                self.state.legs[leg.index()] = LegMode::Swing {
                    extended,
                    dent: None,
                    clear: true,
                };
                self.state.ramps[leg.index()] = None;
            }
        }
        if self.state.ledger.is_some() {
            self.open_ledger();
        }
    }

    /// The linkages now ([`Linkages`]): each leg's mode's position and the
    /// ramps under way, their start times relative to now. A ramp that has
    /// ended (the integration stops at a ramp's end and drops it there, so
    /// only one ending exactly now) is left out: the rest length it leaves
    /// is its mode's.
    pub fn linkages(&self) -> Linkages {
        let now = self.state.time;
        Linkages {
            extended: self.state.legs.map(|m| m.extended()),
            ramps: self.state.ramps.map(|r| {
                r.filter(|r| r.end() > now).map(|r| RestRamp {
                    t0: r.t0 - now,
                    ..r
                })
            }),
        }
    }

    /// Starts the run with `linkages` (read with [`Simulator::linkages`] at
    /// the state this run starts from) instead of settling them: each leg's
    /// mode takes its linkage's position and the ramps under way go on,
    /// their start times taken relative to the current time. A toe that
    /// starts on its dent keeps it. [`Simulator::settle_linkages`] then
    /// leaves them. At the start only (before the first
    /// [`Simulator::advance`]; later it does nothing, as a linkage cannot
    /// jump). The energy ledger, if open, opens again.
    pub fn restore_linkages(&mut self, linkages: &Linkages) {
        if self.started {
            return;
        }
        let now = self.state.time;
        for leg in Leg::BOTH {
            let i = leg.index();
            let extended = linkages.extended[i];
            match &mut self.state.legs[i] {
                LegMode::Stance { extended: e, .. } | LegMode::Swing { extended: e, .. } => {
                    *e = extended
                }
            }
            self.state.ramps[i] = linkages.ramps[i].map(|r| RestRamp {
                t0: r.t0 + now,
                ..r
            });
        }
        self.restored = true;
        if self.state.ledger.is_some() {
            self.open_ledger();
        }
    }

    /// The relaxation time constant of the ground surface, `c_gnd / k_gnd`, s.
    pub fn ground_time_constant(&self) -> f64 {
        self.model.params.c_ground / self.model.params.k_ground
    }

    /// The height of the surface under a swinging toe at time `t`: the
    /// ground (y = 0), or the dent it left, still relaxing.
    pub fn surface_height(&self, leg: Leg, t: f64) -> f64 {
        match self.state.legs[leg.index()] {
            LegMode::Swing {
                dent: Some(dent), ..
            } => dent.height_at(t, self.ground_time_constant()),
            _ => 0.0,
        }
    }

    fn guards(&self, t: f64, x: &State, actuation: &Actuation) -> [f64; GUARDS] {
        let (q, qd) = split(x);
        // One pose for every point evaluated here, its trigonometry kept for
        // the linearization at the next step's start.
        let trig = self.trig.trig(&q);
        let pose = Pose::from_trigonometry(&q, trig.c, trig.s);
        let kin = &self.model.kinematics;
        let mut g = [f64::INFINITY; GUARDS];
        for leg in Leg::BOTH {
            let i = leg.index();
            let toe = &kin.toes[i];
            match self.state.legs[i] {
                LegMode::Stance {
                    anchor,
                    adhering,
                    slip,
                    ..
                } => {
                    let p = toe.position(&pose);
                    let v = toe.velocity(&pose, &qd);
                    let f = self.model.ground_force(p, v, anchor);
                    let pull_margin = f[1] + LIFTOFF_PULL;
                    if adhering {
                        g[i] = -self.separation_acceleration(x, actuation, leg);
                        g[GUARD_CLEARANCE + i] = -pull_margin;
                    } else {
                        g[i] = pull_margin;
                    }
                    if let Some(mu) = self.config.friction_mu {
                        self.friction_guards(&mut g, leg, t, mu, f, v, slip.as_ref());
                    }
                }
                LegMode::Swing {
                    extended,
                    dent,
                    clear,
                } => {
                    let y = toe.position(&pose)[1];
                    let above = match dent {
                        Some(d) => d.clearance(y, t, self.ground_time_constant()),
                        None => y,
                    };
                    g[i] = above;
                    if !clear {
                        g[i] += LIFTOFF_CLEARANCE;
                        g[GUARD_CLEAR + i] = LIFTOFF_CLEARANCE - above;
                    }
                    if self.state.switch[i] {
                        g[GUARD_SWITCH + i] = FOOT_SWITCH_TRAVEL - above;
                    }
                    if self.config.swing_clearance {
                        let angle = q[leg.angle().index()];
                        let off = (angle - actuation.leg_targets[i]).abs()
                            - self.model.params.swing_clearance_window;
                        g[GUARD_CLEARANCE + i] = if extended { -off } else { off };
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
        if self.state.phase.phase() == GaitPhase::Ascending
            && self.state.legs.iter().all(|m| !m.in_contact())
        {
            g[GUARD_APEX] = kin.com_velocity_at(&pose, &qd)[1];
        }
        g
    }

    /// The friction guards of a toe in stance with spring-damper force `f`
    /// (eqs. 16-17) and velocity `v` at time `t`: while it sticks, how far
    /// `|f_x|` is below `mu f_y`; while it slides, its velocity over the
    /// surface in the sliding direction, and its load.
    #[allow(clippy::too_many_arguments)]
    fn friction_guards(
        &self,
        g: &mut [f64; GUARDS],
        leg: Leg,
        t: f64,
        mu: f64,
        f: [f64; 2],
        v: [f64; 2],
        slip: Option<&Sliding>,
    ) {
        let i = leg.index();
        match slip {
            None => g[GUARD_FRICTION + i] = friction_margin(mu, f),
            Some(sliding) if sliding.unloaded => g[GUARD_LOAD + i] = RELOAD_PUSH - f[1],
            Some(sliding) => {
                // A floor without friction never holds a toe.
                if mu > 0.0 {
                    let surface = sliding.surface.at(t).shear_rate(v[1]);
                    g[GUARD_FRICTION + i] = -sliding.sign * (v[0] - surface);
                }
                g[GUARD_LOAD + i] = f[1];
            }
        }
        if t == self.friction_since[i] {
            // The instant of the change: the guard is zero here (a slip
            // starts with the toe moving with the surface, and sticks where
            // the force is mu f_y), its sign rounding's. It moves away from
            // zero after it (Sliding).
            g[GUARD_FRICTION + i] = g[GUARD_FRICTION + i].max(0.0);
        }
    }

    fn contacts(&self) -> (bool, bool) {
        let s = |i: usize| self.state.legs[i].in_contact();
        (s(0), s(1))
    }

    fn com_vertical_velocity(&self) -> f64 {
        let (q, qd) = split(&self.state.x);
        self.model.kinematics.com_velocity(&q, &qd)[1]
    }

    /// True when the 4-bar has the leg extended: within the clearance window
    /// of its target (or the clearance model is off).
    fn in_window(&self, leg: Leg, q: &[f64; DOF], actuation: &Actuation) -> bool {
        !self.config.swing_clearance
            || within_clearance_window(
                q[leg.angle().index()],
                actuation.leg_targets[leg.index()],
                self.model.params.swing_clearance_window,
            )
    }

    /// Sets a leg's mode; where the 4-bar's position changes, its ramp to
    /// the new rest length starts from the length and rate it has now.
    fn set_mode(&mut self, leg: Leg, mode: LegMode) {
        let i = leg.index();
        if mode.extended() != self.state.legs[i].extended() {
            let now = self.discrete();
            let p = &self.model.params;
            self.state.ramps[i] = Some(RestRamp {
                t0: self.state.time,
                duration: p.retraction_time,
                from: now.rest_lengths[i],
                from_rate: now.rest_rates[i],
                to: p.spring_rest_length(mode.extended()),
            });
        }
        self.state.legs[i] = mode;
    }

    fn end_adhesion(&mut self) {
        self.state.adhesion_time += self.state.time - self.adhesion_started;
    }

    /// Counts an event towards the burst limit.
    fn count_event(&mut self) -> Result<(), Failure> {
        let now = self.state.time;
        if now - self.burst.0 > EVENT_BURST_WINDOW {
            self.burst = (now, 0);
        }
        self.burst.1 += 1;
        let largest = &mut self.state.largest_event_burst;
        *largest = (*largest).max(self.burst.1);
        if self.burst.1 > EVENT_BURST_LIMIT {
            return Err(Failure::EventStorm {
                events: self.burst.1,
                time: self.burst.0,
            });
        }
        Ok(())
    }

    /// A liftoff: the ground's deflection stays in the relaxing surface.
    /// A sliding toe leaves the surface where it is now, with the shear the
    /// surface has there.
    fn lift_off(
        &mut self,
        leg: Leg,
        anchor: [f64; 2],
        slip: Option<Sliding>,
        actuation: &Actuation,
    ) {
        let (q, _) = split(&self.state.x);
        // The guards' pose, so that the dent's clearance starts at 0 exactly.
        let toe = self.model.kinematics.toes[leg.index()].position(&self.pose());
        let mut only = [None; 2];
        only[leg.index()] = Some(anchor);
        let mut only_slip = [None; 2];
        only_slip[leg.index()] = slip.map(|s| s.surface.at(self.state.time));
        let released = self.model.ground_spring_energy(&q, &only, &only_slip);
        self.state.released_ground_energy += released;
        if let Some(ledger) = &mut self.state.ledger {
            ledger.released += released;
        }
        let (anchor, deflection) = match only_slip[leg.index()] {
            None => (anchor, [toe[0] - anchor[0], toe[1] - anchor[1]]),
            Some(surface) => {
                let vertical = toe[1] - anchor[1];
                let shear = surface.shear(vertical);
                let foothold = [toe[0] - shear, anchor[1]];
                if let Some(sliding) = slip {
                    self.end_slip(leg, &sliding, foothold[0], true);
                }
                (foothold, [shear, vertical])
            }
        };
        let dent = (self.ground_time_constant() > 0.0).then_some(GroundDent {
            liftoff_time: self.state.time,
            anchor,
            deflection,
        });
        let extended = self.in_window(leg, &q, actuation);
        let clear = dent.is_none();
        self.set_mode(
            leg,
            LegMode::Swing {
                extended,
                dent,
                clear,
            },
        );
        self.log(leg, false, false, 0.0, true);
    }

    /// A touchdown on the surface under the toe: on the ground at rest, or
    /// on the still-relaxing dent of the last liftoff, whose deflection the
    /// ground spring takes over: its anchor is where the toe is less that
    /// deflection, so the spring holds exactly the energy the surface had,
    /// also for a toe that meets the dent below its surface (one that has
    /// not yet risen clear of it, or that an integration step took below
    /// it and out again unseen). `clear` is the swing's.
    fn touch_down(
        &mut self,
        leg: Leg,
        extended: bool,
        dent: Option<GroundDent>,
        clear: bool,
    ) -> Result<(), Failure> {
        let (q, qd) = split(&self.state.x);
        let toe = self.model.toe_position(leg, &q);
        // The same foothold only where the toe left it: the dent is kept
        // for 40 time constants (59 ms), in which a toe can swing to a new
        // foothold 10 cm on (measured, after a liftoff at an apex).
        let same_foothold =
            dent.is_some_and(|d| (toe[0] - d.anchor[0] - d.deflection[0]).abs() < SAME_FOOTHOLD);
        let tau = self.ground_time_constant();
        let surface_rate = dent.map_or(0.0, |d| d.rate_at(self.state.time, tau));
        let approach = self.model.toe_velocity(leg, &q, &qd)[1] - surface_rate;
        self.log(leg, true, same_foothold, approach, clear);
        if self.terrain.gap_at(toe[0]).is_some() {
            return Err(Failure::ToeInGap { leg, x: toe[0] });
        }
        let anchor = match dent {
            Some(dent) => {
                let d = dent.deflection_at(self.state.time, self.ground_time_constant());
                let taken_back = 0.5 * self.model.params.k_ground * (d[0] * d[0] + d[1] * d[1]);
                self.state.released_ground_energy -= taken_back;
                if let Some(ledger) = &mut self.state.ledger {
                    ledger.released -= taken_back;
                }
                [toe[0] - d[0], toe[1] - d[1]]
            }
            // The location of first contact (eqs. 16-17): the toe, on the
            // surface or (unseen by a step that went below and out) just
            // under it, the spring holding nothing.
            None => [toe[0], toe[1].min(0.0)],
        };
        self.set_mode(
            leg,
            LegMode::Stance {
                anchor,
                extended,
                adhering: false,
                slip: None,
            },
        );
        // The damper's force at the instant of contact may already be
        // beyond what friction holds: the toe slides from the start.
        if let Some(mu) = self.config.friction_mu {
            self.friction_since[leg.index()] = self.state.time;
            let (q, qd) = split(&self.state.x);
            let p = self.model.toe_position(leg, &q);
            let v = self.model.toe_velocity(leg, &q, &qd);
            if friction_margin(mu, self.model.ground_force(p, v, anchor)) < 0.0 {
                self.count_event()?;
                self.start_slip(leg);
            }
        }
        Ok(())
    }

    /// A toe that sticks starts to slide, with the friction force in the
    /// direction of the spring-damper force it had (continuous: the
    /// surface starts with the toe's deflection, and moves with the toe).
    fn start_slip(&mut self, leg: Leg) {
        let i = leg.index();
        let LegMode::Stance {
            anchor,
            extended,
            adhering,
            slip: None,
        } = self.state.legs[i]
        else {
            return;
        };
        let mu = self.config.friction_mu.unwrap_or(0.0);
        let (q, qd) = split(&self.state.x);
        let p = self.model.toe_position(leg, &q);
        let v = self.model.toe_velocity(leg, &q, &qd);
        let f = self.model.ground_force(p, v, anchor);
        let sign = if f[0] < 0.0 { -1.0 } else { 1.0 };
        let unloaded = f[1] <= 0.0;
        let coefficient = if unloaded { 0.0 } else { sign * mu };
        let surface = self.surface(coefficient, p[0] - anchor[0], p[1] - anchor[1]);
        self.state.legs[i] = LegMode::Stance {
            anchor,
            extended,
            adhering,
            slip: Some(Sliding {
                sign,
                unloaded,
                surface,
                from: anchor[0],
                began: self.state.time,
            }),
        };
        self.state.slip_count += 1;
        self.friction_since[i] = self.state.time;
    }

    /// The surface under a sliding toe from now on: friction `coefficient`
    /// times the vertical force, the surface's shear `shear` now and the
    /// toe's vertical deflection `vertical` now.
    fn surface(&self, coefficient: f64, shear: f64, vertical: f64) -> Slip {
        let p = &self.model.params;
        // An undamped surface keeps no offset: its shear is the friction
        // force's over k_gnd at once (and was that to rounding where a slip
        // begins at mu f_y).
        let (offset, relaxation_rate) = if p.c_ground > 0.0 {
            (shear - coefficient * vertical, p.k_ground / p.c_ground)
        } else {
            (0.0, f64::INFINITY)
        };
        Slip {
            coefficient,
            since: self.state.time,
            offset_since: offset,
            relaxation_rate,
            offset,
        }
    }

    /// A sliding toe moves with the surface again: it sticks, anchored
    /// where the surface's rest point is now, so that the ground spring
    /// holds the surface's shear and the force is continuous.
    fn stick(&mut self, leg: Leg) {
        let i = leg.index();
        let LegMode::Stance {
            anchor,
            extended,
            adhering,
            slip: Some(sliding),
        } = self.state.legs[i]
        else {
            return;
        };
        let (q, _) = split(&self.state.x);
        let p = self.model.toe_position(leg, &q);
        let shear = sliding.surface.at(self.state.time).shear(p[1] - anchor[1]);
        let foothold = [p[0] - shear, anchor[1]];
        self.end_slip(leg, &sliding, foothold[0], false);
        self.state.legs[i] = LegMode::Stance {
            anchor: foothold,
            extended,
            adhering,
            slip: None,
        };
        self.friction_since[i] = self.state.time;
    }

    /// Logs the end of a slip whose foothold has moved to `foothold_x`.
    fn end_slip(&mut self, leg: Leg, sliding: &Sliding, foothold_x: f64, at_liftoff: bool) {
        let distance = foothold_x - sliding.from;
        self.state.slip_distance += distance.abs();
        self.slip_log.push(SlipEvent {
            leg,
            began: sliding.began,
            ended: self.state.time,
            distance,
            at_liftoff,
        });
    }

    /// A sliding toe's vertical force crossed zero: downwards, the
    /// friction stops (the ground pulls); upwards past [`RELOAD_PUSH`], it
    /// carries friction again, against the toe's motion over the surface.
    /// The surface's shear is continuous either way.
    fn change_load(&mut self, leg: Leg) {
        let i = leg.index();
        let LegMode::Stance {
            anchor,
            extended,
            adhering,
            slip: Some(sliding),
        } = self.state.legs[i]
        else {
            return;
        };
        let mu = self.config.friction_mu.unwrap_or(0.0);
        let (q, qd) = split(&self.state.x);
        let p = self.model.toe_position(leg, &q);
        let v = self.model.toe_velocity(leg, &q, &qd);
        let now = sliding.surface.at(self.state.time);
        let vertical = p[1] - anchor[1];
        let shear = now.shear(vertical);
        let mut sign = sliding.sign;
        if sliding.unloaded {
            let over_surface = v[0] - now.shear_rate(v[1]);
            if over_surface == 0.0 {
                // Moving with the surface as the load returns: it sticks.
                self.stick(leg);
                return;
            }
            sign = -over_surface.signum();
        }
        let unloaded = !sliding.unloaded;
        let coefficient = if unloaded { 0.0 } else { sign * mu };
        self.state.legs[i] = LegMode::Stance {
            anchor,
            extended,
            adhering,
            slip: Some(Sliding {
                sign,
                unloaded,
                surface: self.surface(coefficient, shear, vertical),
                ..sliding
            }),
        };
        self.friction_since[i] = self.state.time;
    }

    /// The vertical acceleration with which a toe now in stance would leave
    /// the surface if its contact ended here: its acceleration under the
    /// dynamics without its ground force (the linkage's rest length and rate
    /// are continuous: a retraction that starts at the liftoff moves it
    /// later), less that of the freely relaxing surface
    /// (`d'' = (k/c)^2 d`). Where the ground force fades to zero this equals
    /// the rate of that fading and is positive; where it is not, the paper's
    /// decoupled ground (eqs. 16-17) still drags the toe sideways at zero
    /// vertical force, the drag is what holds the toe up, and a toe set free
    /// would drop straight back into the floor: a Painleve-type paradox.
    /// The contact then stays, the (passive) ground spring pulling a little,
    /// until the toe would separate.
    pub fn separation_acceleration(&self, x: &State, actuation: &Actuation, leg: Leg) -> f64 {
        let i = leg.index();
        let (q, qd) = split(x);
        let LegMode::Stance { anchor, .. } = self.state.legs[i] else {
            return f64::INFINITY;
        };
        let mut freed = self.discrete();
        freed.anchors[i] = None;
        freed.slips[i] = None;
        let qdd = self.model.dynamics(x, actuation, &freed).qdd;
        let pose = Pose::new(&q);
        let toe = &self.model.kinematics.toes[i];
        let motion = toe.motion(&pose, &qd);
        let toe_acceleration =
            toe.velocity(&pose, &qdd)[1] + motion.velocity_product_acceleration[1];
        let (k, c) = (self.model.params.k_ground, self.model.params.c_ground);
        if c <= 0.0 {
            // An undamped surface snaps back at once: nothing to follow.
            return f64::INFINITY;
        }
        let rate = k / c;
        toe_acceleration - rate * rate * (motion.position[1] - anchor[1])
    }

    /// Applies the transition of guard `index` at the current state.
    fn apply(&mut self, index: usize, actuation: &Actuation) -> Result<Option<Advance>, Failure> {
        let (q, _) = split(&self.state.x);
        match index {
            0 | 1 => {
                self.count_event()?;
                let leg = Leg::BOTH[index];
                match self.state.legs[index] {
                    LegMode::Stance {
                        anchor,
                        extended,
                        adhering,
                        slip,
                    } => {
                        if !adhering
                            && self.separation_acceleration(&self.state.x, actuation, leg) <= 0.0
                        {
                            self.state.legs[index] = LegMode::Stance {
                                anchor,
                                extended,
                                adhering: true,
                                slip,
                            };
                            self.adhesion_started = self.state.time;
                            return Ok(None);
                        }
                        if adhering {
                            self.end_adhesion();
                        }
                        self.lift_off(leg, anchor, slip, actuation);
                    }
                    LegMode::Swing {
                        extended,
                        dent,
                        clear,
                    } => self.touch_down(leg, extended, dent, clear)?,
                }
                // The switch closes at a touchdown; after a liftoff it opens
                // at its travel (guards 11, 12).
                let closes = self.state.legs[index].in_contact() && !self.state.switch[index];
                self.state.switch[index] |= closes;
                // The phase machine follows the toes themselves: the
                // section is the physical state's.
                let (rear, front) = self.contacts();
                let vy = self.com_vertical_velocity();
                if self.state.phase.update(rear, front, vy as f32) {
                    return Ok(Some(Advance::Apex));
                }
                Ok(closes.then_some(Advance::ContactChange))
            }
            GUARD_CLEAR | 14 => {
                // The toe has risen clear of the dent it left.
                if let LegMode::Swing { clear, .. } = &mut self.state.legs[index - GUARD_CLEAR] {
                    *clear = true;
                }
                Ok(None)
            }
            GUARD_SWITCH | 12 => {
                // The toe has risen the switch's travel: it opens.
                self.state.switch[index - GUARD_SWITCH] = false;
                Ok(Some(Advance::ContactChange))
            }
            2 | 3 => {
                self.count_event()?;
                let leg = Leg::BOTH[index - GUARD_CLEARANCE];
                match self.state.legs[leg.index()] {
                    LegMode::Swing {
                        extended,
                        dent,
                        clear,
                    } => self.set_mode(
                        leg,
                        LegMode::Swing {
                            extended: !extended,
                            dent,
                            clear,
                        },
                    ),
                    // In stance this guard watches an adhering toe: the
                    // ground pushes again.
                    LegMode::Stance {
                        anchor,
                        extended,
                        slip,
                        ..
                    } => {
                        self.end_adhesion();
                        self.state.legs[leg.index()] = LegMode::Stance {
                            anchor,
                            extended,
                            adhering: false,
                            slip,
                        };
                    }
                }
                Ok(None)
            }
            GUARD_FRICTION | 16 => {
                self.count_event()?;
                let leg = Leg::BOTH[index - GUARD_FRICTION];
                match self.state.legs[leg.index()] {
                    LegMode::Stance { slip: None, .. } => self.start_slip(leg),
                    LegMode::Stance { slip: Some(_), .. } => self.stick(leg),
                    LegMode::Swing { .. } => {}
                }
                Ok(None)
            }
            GUARD_LOAD | 18 => {
                self.count_event()?;
                let leg = Leg::BOTH[index - GUARD_LOAD];
                self.change_load(leg);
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

    fn log(
        &mut self,
        leg: Leg,
        touchdown: bool,
        on_dent: bool,
        approach_velocity: f64,
        rose_clear: bool,
    ) {
        let (q, _) = split(&self.state.x);
        self.contact_log.push(ContactEvent {
            time: self.state.time,
            leg,
            touchdown,
            on_dent,
            position: self.model.toe_position(leg, &q),
            approach_velocity,
            rose_clear,
        });
    }

    /// Integrates to `t_end` with the actuation held, handling every event on
    /// the way. Stops early at a contact change, an apex or a failure.
    pub fn advance(&mut self, t_end: f64, actuation: &Actuation) -> Result<Advance, Failure> {
        if !self.state.x.iter().all(|v| v.is_finite()) {
            return Err(Failure::NonFinite);
        }
        self.started = true;
        self.forget_relaxed_dents();
        // Every event counts towards the burst limit, and every ramp ends,
        // so this loop ends.
        loop {
            // The integration stops where a ramp ends: the rest length's
            // acceleration jumps there, and no step straddles it.
            let until = self
                .state
                .ramps
                .iter()
                .flatten()
                .map(RestRamp::end)
                .fold(t_end, f64::min);
            let discrete = self.settled_discrete();
            let ramps = self.state.ramps;
            let model = &self.model;
            let guards = |t: f64, x: &State| self.guards(t, x, actuation);
            let mut t = self.state.time;
            let mut x = self.state.x;
            let start = x;
            let mut integrator = self.integrator.clone();
            // The ledger's powers, summed on the integrator's steps.
            let mut powers = self.state.ledger.map(|_| PowerQuadrature {
                model,
                discrete: &discrete,
                ramps: &ramps,
                sum: Powers::default(),
            });
            let f = |t: f64, x: &State| model.derivative(x, actuation, &discrete.at(&ramps, t));
            let mechanics = Mechanics {
                model,
                actuation,
                discrete: &discrete,
                ramps: &ramps,
                trig: &self.trig,
            };
            let stop = match (&mut integrator, &mut powers) {
                (Stepper::Dopri5(i), None) => i.integrate(&f, &guards, &mut t, &mut x, until),
                (Stepper::Dopri5(i), Some(o)) => {
                    i.integrate_observed(&f, &guards, &mut t, &mut x, until, o)
                }
                (Stepper::Ros34pw2(i), None) => {
                    i.integrate(&mechanics, &guards, &mut t, &mut x, until)
                }
                (Stepper::Ros34pw2(i), Some(o)) => {
                    i.integrate_observed(&mechanics, &guards, &mut t, &mut x, until, o)
                }
            };
            let powers = powers.map(|o| o.sum);
            self.integrator = integrator;
            if let (Some(ledger), Some(sum)) = (&mut self.state.ledger, powers) {
                let end = match &stop {
                    Stop::Reached => Some(x),
                    Stop::Guard { state, .. } => Some(*state),
                    Stop::Failed => None,
                };
                if let Some(end) = end {
                    ledger.motors += motor_work(actuation, &start, &end);
                }
                ledger.retraction += sum.retraction;
                ledger.damped += sum.damped;
                ledger.friction += sum.friction;
            }
            match stop {
                Stop::Reached => {
                    self.state.time = t;
                    self.state.x = x;
                    // The ramps that have ended leave their mode's length,
                    // exactly where they end.
                    for ramp in &mut self.state.ramps {
                        if ramp.is_some_and(|r| t >= r.end()) {
                            *ramp = None;
                        }
                    }
                    if t >= t_end {
                        return Ok(Advance::Reached);
                    }
                }
                Stop::Failed => return Err(Failure::NonFinite),
                Stop::Guard { index, time, state } => {
                    self.state.time = time;
                    self.state.x = state;
                    let before = self.energy_with_released();
                    let applied = self.apply(index, actuation)?;
                    let jump = (self.energy_with_released() - before).abs();
                    let largest = &mut self.state.largest_transition_energy_jump;
                    *largest = largest.max(jump);
                    if let Some(a) = applied {
                        return Ok(a);
                    }
                }
            }
        }
    }

    /// Drops the dents whose surface has recovered to the last bit (after
    /// 40 time constants the deflection is below 1e-17 of its start).
    fn forget_relaxed_dents(&mut self) {
        let horizon = 40.0 * self.ground_time_constant();
        let now = self.state.time;
        for mode in &mut self.state.legs {
            if let LegMode::Swing { dent, clear, .. } = mode {
                if dent.is_some_and(|d| now - d.liftoff_time > horizon) {
                    *dent = None;
                    *clear = true;
                }
            }
        }
    }

    /// The pose of the current state. Its trigonometry is usually the one the
    /// guards computed at the end of the last step (the same numbers as
    /// [`Pose::new`]: in the simulator num-traits' cos and sin are std's).
    pub fn pose(&self) -> Pose<f64> {
        let (q, _) = split(&self.state.x);
        let trig = self.trig.trig(&q);
        Pose::from_trigonometry(&q, trig.c, trig.s)
    }

    /// The ground force on each toe now (eqs. 16-17; on a sliding toe, the
    /// friction force instead of eq. 16: [`Model::contact_force`]), N.
    pub fn ground_forces(&self) -> [[f64; 2]; 2] {
        let (_, qd) = split(&self.state.x);
        let pose = self.pose();
        let anchors = self.anchors();
        let slips = self.slips();
        let mut forces = [[0.0; 2]; 2];
        for leg in Leg::BOTH {
            if let Some(anchor) = anchors[leg.index()] {
                let toe = &self.model.kinematics.toes[leg.index()];
                let p = toe.position(&pose);
                let v = toe.velocity(&pose, &qd);
                forces[leg.index()] =
                    self.model
                        .contact_force(p, v, anchor, slips[leg.index()].as_ref());
            }
        }
        forces
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use canid_shared::ModelParams;

    fn simulator() -> Simulator {
        let mut x = [0.0; 2 * DOF];
        x[Coordinate::Y1.index()] = 1.0;
        Simulator::new(
            Model::new(ModelParams::CANID),
            Terrain::flat(),
            SimConfig::default(),
            0.0,
            x,
        )
    }

    #[test]
    fn a_burst_of_events_without_progress_is_an_event_storm() {
        let mut sim = simulator();
        sim.state.time = 0.5;
        for _ in 0..EVENT_BURST_LIMIT {
            assert!(sim.count_event().is_ok());
        }
        // Time creeping on by picoseconds is no progress either.
        sim.state.time += 1e-12;
        match sim.count_event() {
            Err(Failure::EventStorm { events, time }) => {
                assert_eq!(events, EVENT_BURST_LIMIT + 1);
                assert_eq!(time, 0.5);
            }
            other => panic!("no storm: {other:?}"),
        }
        // A new burst after the window is counted afresh.
        sim.state.time += 2.0 * EVENT_BURST_WINDOW;
        assert!(sim.count_event().is_ok());
    }

    /// The actuation of the linkage tests: no torque, the touchdown targets
    /// `target` rad (the legs hang at 0: within the 2 deg clearance window
    /// of 0, outside that of 0.2).
    fn targets(target: f64) -> Actuation {
        Actuation {
            leg_targets: [target; 2],
            ..Actuation::default()
        }
    }

    /// A run in flight that retracts both legs at the start (targets out of
    /// the window), holds them until 10 ms and then extends them (targets
    /// at the legs), read at 18 ms: both extensions under way.
    fn mid_ramp() -> Simulator {
        let mut sim = Simulator::new(
            Model::new(ModelParams::CANID),
            Terrain::flat(),
            SimConfig::reference(),
            0.0,
            simulator().state.x,
        );
        sim.settle_linkages(&targets(0.2));
        assert_eq!(sim.linkages().extended, [false; 2]);
        assert!(sim.advance(0.010, &targets(0.2)).is_ok());
        assert!(sim.advance(0.018, &targets(0.0)).is_ok());
        sim
    }

    fn largest_difference(a: &State, b: &State) -> f64 {
        a.iter()
            .zip(b)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    }

    #[test]
    fn a_restart_with_the_linkages_read_continues_the_run() {
        let mut run = mid_ramp();
        let linkages = run.linkages();
        assert_eq!(linkages.extended, [true; 2]);
        assert!(linkages.moving());
        for ramp in linkages.ramps.iter().flatten() {
            // Started at 10 ms, read at 18 ms: 8 ms ago.
            assert!((ramp.t0 + 0.008).abs() < 1e-15, "{}", ramp.t0);
        }
        let (t, x) = (run.state.time, run.state.x);
        let restart = |restore: bool| {
            let mut sim = Simulator::new(run.model.clone(), Terrain::flat(), run.config, 0.0, x);
            if restore {
                sim.restore_linkages(&linkages);
            }
            // The first command settles the linkages of a restart that
            // restored none, and leaves those restored.
            sim.settle_linkages(&targets(0.0));
            assert!(sim.advance(0.050 - t, &targets(0.0)).is_ok());
            sim
        };
        let (restored, settled) = (restart(true), restart(false));
        assert!(run.advance(0.050, &targets(0.0)).is_ok());
        // Past the ramps' end: at rest, extended, in all three.
        assert_eq!(run.state.ramps, [None; 2]);
        assert_eq!(restored.linkages(), run.linkages());
        // Not bit-identical: the restart's integrator begins its step-size
        // control afresh (and the ramps' times are shifted by t): the two
        // runs are two integrations of the same trajectory at the
        // reference's relative tolerance 1e-10 (measured: 1.4e-14 apart).
        let restored_error = largest_difference(&restored.state.x, &run.state.x);
        assert!(restored_error < 1e-10, "restored: {restored_error:e}");
        // Settled, the linkages jump to full length at the restart.
        let settled_error = largest_difference(&settled.state.x, &run.state.x);
        assert!(settled_error > 1e-4, "settled: {settled_error:e}");
    }

    #[test]
    fn restoring_the_linkages_settling_gives_changes_nothing() {
        let x = mid_ramp().state.x;
        let start = |restore: Option<Linkages>| {
            let mut sim = Simulator::new(
                Model::new(ModelParams::CANID),
                Terrain::flat(),
                SimConfig::default(),
                0.0,
                x,
            );
            if let Some(l) = restore {
                sim.restore_linkages(&l);
            }
            sim.settle_linkages(&targets(0.2));
            sim
        };
        let mut settled = start(None);
        let at_rest = settled.linkages();
        assert_eq!(at_rest.extended, [false; 2]);
        assert!(!at_rest.moving());
        let mut restored = start(Some(at_rest));
        for t_end in [0.01, 0.03] {
            assert!(settled.advance(t_end, &targets(0.2)).is_ok());
            assert!(restored.advance(t_end, &targets(0.2)).is_ok());
            assert_eq!(restored.state, settled.state);
        }
        // Once the run has begun, neither changes the linkages.
        let before = restored.linkages();
        restored.restore_linkages(&Linkages {
            extended: [true; 2],
            ramps: [None; 2],
        });
        restored.settle_linkages(&targets(0.0));
        assert_eq!(restored.linkages(), before);
    }

    #[test]
    fn the_relaxing_dent_recovers_with_the_ground_time_constant() {
        let sim = simulator();
        let tau = sim.ground_time_constant();
        assert!((tau - 110.0 / 7.5e4).abs() < 1e-15);
        let dent = GroundDent {
            liftoff_time: 1.0,
            anchor: [2.0, 0.0],
            deflection: [0.001, -0.002],
        };
        assert_eq!(dent.height_at(1.0, tau), -0.002);
        let later = dent.deflection_at(1.0 + tau, tau);
        assert!((later[1] + 0.002 / core::f64::consts::E).abs() < 1e-15);
        // Undamped ground snaps back at once.
        assert_eq!(dent.height_at(1.0, 0.0), 0.0);
    }
}
