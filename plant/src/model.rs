//! The 8-DOF equations of motion (SPEC section 2, paper Sec. IV-A):
//! `M(q) qddot = Q(q, qdot, tau, ground)`, from the Lagrangian of the six point
//! masses and the two body inertias of [`Kinematics`].
//!
//! `M = sum_i m_i J_i^T J_i + diag(J2 on th2, J3 on th3)`, and the
//! velocity-product and gravity terms are `-sum_i m_i J_i^T (Jdot_i qdot + g y^)`.
//! Passive leg and spine forces, actuator torques and the Kelvin-Voigt ground
//! (eqs. 15-17; on a sliding toe, Coulomb friction instead of eq. 16: [`Slip`])
//! enter Q.

use crate::equations::{self, ArrowFactor, ChainConstants, Trig, TrigMemo};
use crate::rosenbrock::StiffMechanics;
use canid_shared::kinematics::{Kinematics, Pose};
use canid_shared::{Coordinate, ModelParams, DOF};
use nalgebra::SMatrix;

/// The full state x = [q, qdot].
pub type State = [f64; 2 * DOF];

/// Which leg.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub enum Leg {
    /// Rear leg (th1, r1, toe m0).
    Rear,
    /// Front leg (th4, r4, toe m5).
    Front,
}

impl Leg {
    /// Both legs, rear first.
    pub const BOTH: [Leg; 2] = [Leg::Rear, Leg::Front];

    /// 0 for rear, 1 for front.
    pub fn index(self) -> usize {
        match self {
            Leg::Rear => 0,
            Leg::Front => 1,
        }
    }

    /// The leg angle coordinate.
    pub fn angle(self) -> Coordinate {
        match self {
            Leg::Rear => Coordinate::Th1,
            Leg::Front => Coordinate::Th4,
        }
    }

    /// The leg length coordinate.
    pub fn length(self) -> Coordinate {
        match self {
            Leg::Rear => Coordinate::R1,
            Leg::Front => Coordinate::R4,
        }
    }

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Leg::Rear => "rear",
            Leg::Front => "front",
        }
    }
}

/// Actuator torques held over one control period, and the swing targets the
/// leg's clearance model uses.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Actuation {
    /// Rear hip torque (+ th1, - th2), N m.
    pub rear_hip: f64,
    /// Front hip torque (+ th4, - th3), N m.
    pub front_hip: f64,
    /// Spine torque (+ th3, - th2), N m.
    pub spine: f64,
    /// Commanded touchdown angles [rear, front], rad.
    pub leg_targets: [f64; 2],
}

/// A dense 8x8 matrix, row-major.
pub type Matrix8 = [[f64; DOF]; DOF];

/// Ground anchors of the toes in contact: where each touched down.
pub type Anchors = [Option<[f64; 2]>; 2];

/// A toe in stance sliding on the ground under Coulomb friction
/// ([`crate::SimConfig::friction_mu`]). The Kelvin-Voigt ground of eqs.
/// (16-17) is a massless surface on a spring and damper: while the toe
/// sticks it moves with the toe; while the toe slides the surface carries
/// the friction force, `fx = coefficient * fy`, and its horizontal
/// deflection `d` from the anchor obeys `c d' + k d = -fx`. With `fy =
/// -k e - c e'` (`e` the toe's vertical deflection) that is `(c D + k) (d -
/// coefficient e) = 0`: the surface's shear is
/// `d = coefficient * e + offset`, the offset decaying with the ground's
/// time constant `c_gnd / k_gnd`. No state is added to the integration: the
/// force does not depend on `d`, and `d` is known in closed form.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slip {
    /// The horizontal ground force over the vertical one: `s * mu` while
    /// the ground pushes (`s` the force's sign), 0 while it pulls (a
    /// Coulomb contact transmits no friction in tension).
    pub coefficient: f64,
    /// When the offset was `offset_since` (the slip began, or its
    /// coefficient changed), s.
    pub since: f64,
    /// The surface's shear less `coefficient` times the toe's vertical
    /// deflection at `since`, m.
    pub offset_since: f64,
    /// How fast the offset decays, `k_gnd / c_gnd`, 1/s (infinite on an
    /// undamped ground: no offset survives).
    pub relaxation_rate: f64,
    /// The offset at the time the [`DiscreteState`] holding this slip is
    /// for ([`DiscreteState::at`]), m.
    pub offset: f64,
}

impl Slip {
    /// The offset at time `t`, m.
    pub fn offset_at(&self, t: f64) -> f64 {
        let dt = t - self.since;
        if dt == 0.0 {
            self.offset_since
        } else if self.relaxation_rate.is_finite() {
            self.offset_since * (-self.relaxation_rate * dt).exp()
        } else {
            0.0
        }
    }

    /// This slip with its offset taken at time `t`.
    pub fn at(&self, t: f64) -> Slip {
        Slip {
            offset: self.offset_at(t),
            ..*self
        }
    }

    /// The surface's horizontal deflection from the anchor (its shear),
    /// for the toe's vertical deflection `vertical`, m.
    pub fn shear(&self, vertical: f64) -> f64 {
        self.coefficient * vertical + self.offset
    }

    /// The shear's rate for the toe's vertical velocity `vertical_rate`:
    /// the surface's horizontal velocity under the toe, m/s.
    pub fn shear_rate(&self, vertical_rate: f64) -> f64 {
        let relaxing = if self.offset == 0.0 {
            0.0
        } else {
            self.relaxation_rate * self.offset
        };
        self.coefficient * vertical_rate - relaxing
    }
}

/// The slips of the toes in stance, [rear, front] (`None`: the toe sticks,
/// or is in the air).
pub type Slips = [Option<Slip>; 2];

/// What the hybrid (discrete) state fixes for the continuous dynamics at
/// one instant: each toe's ground anchor while it is in stance, and each leg
/// spring's rest length and how fast it moves, which the 4-bar linkage
/// shortens in swing (paper Sec. IV-A; see
/// [`ModelParams::spring_rest_length`] and [`RestRamp`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiscreteState {
    /// Where each toe in stance is anchored, [rear, front].
    pub anchors: Anchors,
    /// Rest length of each leg spring, [rear, front], m.
    pub rest_lengths: [f64; 2],
    /// How fast each rest length moves, [rear, front], m/s: zero unless the
    /// linkage is moving it. The leg damper acts on the spring's own rate
    /// `r' - l'`.
    pub rest_rates: [f64; 2],
    /// Which toes in stance slide, and how ([`Slip`]); only with friction
    /// on (without it no toe ever slides: the paper's ground).
    pub slips: Slips,
}

impl DiscreteState {
    /// Both legs in the air at their full rest length.
    pub fn flight(params: &ModelParams) -> DiscreteState {
        DiscreteState {
            anchors: [None; 2],
            rest_lengths: [params.leg_rest_length; 2],
            rest_rates: [0.0; 2],
            slips: [None; 2],
        }
    }

    /// This state with the rest lengths and rates of the ramps under way,
    /// and the offsets of the sliding toes' surfaces, taken at time `t`.
    pub fn at(&self, ramps: &Ramps, t: f64) -> DiscreteState {
        let mut d = *self;
        for (i, ramp) in ramps.iter().enumerate() {
            if let Some(r) = ramp {
                (d.rest_lengths[i], d.rest_rates[i]) = r.at(t);
            }
        }
        for slip in d.slips.iter_mut().flatten() {
            *slip = slip.at(t);
        }
        d
    }
}

/// The 4-bar linkage moving one leg spring's rest length: a cubic Hermite
/// from `from` (moving at `from_rate`) to `to` (at rest) over `duration`
/// from `t0`. The rate is continuous where a ramp starts, also one that
/// turns back a ramp under way, so the leg's force is continuous in time;
/// its derivative jumps only at a ramp's start and end, where the
/// integration stops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RestRamp {
    /// When it starts, s.
    pub t0: f64,
    /// How long it takes, s.
    pub duration: f64,
    /// The rest length at the start, m.
    pub from: f64,
    /// Its rate at the start, m/s.
    pub from_rate: f64,
    /// The rest length at the end, m.
    pub to: f64,
}

impl RestRamp {
    /// The rest length and its rate at time `t` (held at the ends outside
    /// the ramp): exactly `(to, 0)` from its end on.
    pub fn at(&self, t: f64) -> (f64, f64) {
        let s = ((t - self.t0) / self.duration).clamp(0.0, 1.0);
        let (s2, s3) = (s * s, s * s * s);
        let m0 = self.from_rate * self.duration;
        let length = (2.0 * s3 - 3.0 * s2 + 1.0) * self.from
            + (s3 - 2.0 * s2 + s) * m0
            + (3.0 * s2 - 2.0 * s3) * self.to;
        let rate = ((6.0 * s2 - 6.0 * s) * (self.from - self.to) + (3.0 * s2 - 4.0 * s + 1.0) * m0)
            / self.duration;
        (length, rate)
    }

    /// When it ends, s.
    pub fn end(&self) -> f64 {
        self.t0 + self.duration
    }
}

/// The linkages' ramps under way, [rear, front] (`None`: the rest length
/// holds the leg mode's).
pub type Ramps = [Option<RestRamp>; 2];

/// The model: parameters and geometry.
#[derive(Debug, Clone)]
pub struct Model {
    /// Physical parameters.
    pub params: ModelParams,
    /// Geometry in f64.
    pub kinematics: Kinematics<f64>,
    /// The constants of the closed-form equations of motion.
    chain: ChainConstants,
}

/// Everything the dynamics evaluation produced beyond qddot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dynamics {
    /// Generalized accelerations.
    pub qdd: [f64; DOF],
    /// Ground force on each toe (zero when not in contact), N.
    pub ground_forces: [[f64; 2]; 2],
}

/// Splits a state into (q, qdot).
pub fn split(x: &State) -> ([f64; DOF], [f64; DOF]) {
    let mut q = [0.0; DOF];
    let mut qd = [0.0; DOF];
    q.copy_from_slice(&x[..DOF]);
    qd.copy_from_slice(&x[DOF..]);
    (q, qd)
}

impl Model {
    /// The model for these parameters.
    pub fn new(params: ModelParams) -> Model {
        Model {
            kinematics: Kinematics::new(&params),
            chain: ChainConstants::new(&params),
            params,
        }
    }

    /// Toe position of a leg.
    pub fn toe_position(&self, leg: Leg, q: &[f64; DOF]) -> [f64; 2] {
        self.kinematics.toes[leg.index()].position(&Pose::new(q))
    }

    /// Toe velocity of a leg.
    pub fn toe_velocity(&self, leg: Leg, q: &[f64; DOF], qd: &[f64; DOF]) -> [f64; 2] {
        self.kinematics.toes[leg.index()].velocity(&Pose::new(q), qd)
    }

    /// Kelvin-Voigt ground force on a toe anchored at `anchor` (eqs. 16-17).
    pub fn ground_force(
        &self,
        position: [f64; 2],
        velocity: [f64; 2],
        anchor: [f64; 2],
    ) -> [f64; 2] {
        let (k, c) = (self.params.k_ground, self.params.c_ground);
        [
            -k * (position[0] - anchor[0]) - c * velocity[0],
            -k * (position[1] - anchor[1]) - c * velocity[1],
        ]
    }

    /// The ground force on a toe in stance anchored at `anchor`: eqs.
    /// (16-17) while it sticks; while it slides (`slip`) the vertical force
    /// of eq. (17) and the friction force `slip.coefficient` times it.
    pub fn contact_force(
        &self,
        position: [f64; 2],
        velocity: [f64; 2],
        anchor: [f64; 2],
        slip: Option<&Slip>,
    ) -> [f64; 2] {
        let mut f = self.ground_force(position, velocity, anchor);
        if let Some(s) = slip {
            f[0] = s.coefficient * f[1];
        }
        f
    }

    /// The ground surface's deflection under a toe in stance at `position`
    /// anchored at `anchor`, m: the toe's own while it sticks, the
    /// surface's shear ([`Slip::shear`]) and the toe's vertical deflection
    /// while it slides.
    pub fn surface_deflection(
        &self,
        position: [f64; 2],
        anchor: [f64; 2],
        slip: Option<&Slip>,
    ) -> [f64; 2] {
        let vertical = position[1] - anchor[1];
        match slip {
            Some(s) => [s.shear(vertical), vertical],
            None => [position[0] - anchor[0], vertical],
        }
    }

    /// Radial leg force (eq. 15) on r_i about the spring's rest length
    /// `rest_length`, which the linkage moves at `rest_rate`: `-k (r - l) -
    /// c (r' - l')`, positive in compression. The damper sits between the
    /// linkage and the toe, so it acts on the spring's own rate.
    pub fn leg_force(
        &self,
        leg: Leg,
        q: &[f64; DOF],
        qd: &[f64; DOF],
        rest_length: f64,
        rest_rate: f64,
    ) -> f64 {
        let i = leg.length().index();
        self.params
            .leg_force(leg == Leg::Front, q[i], qd[i] - rest_rate, rest_length)
    }

    /// Energy stored in the leg springs about their rest lengths, J.
    pub fn leg_spring_energy(&self, q: &[f64; DOF], rest_lengths: &[f64; 2]) -> f64 {
        let p = &self.params;
        let r1 = q[Coordinate::R1.index()] - rest_lengths[0];
        let r4 = q[Coordinate::R4.index()] - rest_lengths[1];
        0.5 * (p.k1 * r1 * r1 + p.k4 * r4 * r4)
    }

    /// The mass matrix M(q).
    pub fn mass_matrix(&self, q: &[f64; DOF]) -> SMatrix<f64, DOF, DOF> {
        let (m, _, _) = self.forces(
            q,
            &[0.0; DOF],
            &Actuation::default(),
            &DiscreteState::flight(&self.params),
        );
        SMatrix::from_fn(|r, c| m[r][c])
    }

    /// Generalized forces Q (everything on the right of `M qddot = Q`), the
    /// mass matrix (assembled in the same pass) and the ground forces, from
    /// the closed form of [`crate::equations`].
    pub fn forces(
        &self,
        q: &[f64; DOF],
        qd: &[f64; DOF],
        actuation: &Actuation,
        discrete: &DiscreteState,
    ) -> (Matrix8, [f64; DOF], [[f64; 2]; 2]) {
        let mut m = [[0.0; DOF]; DOF];
        let (h, ground_forces) =
            self.forces_into(q, qd, &Trig::new(q), actuation, discrete, &mut m);
        (m, h, ground_forces)
    }

    /// [`Model::forces`] with the trigonometry of `q` given and the mass
    /// matrix written into `m` (all zeros on entry): the integrator's hot
    /// path reuses both instead of recomputing and copying them.
    fn forces_into(
        &self,
        q: &[f64; DOF],
        qd: &[f64; DOF],
        trig: &Trig,
        actuation: &Actuation,
        discrete: &DiscreteState,
        m: &mut Matrix8,
    ) -> ([f64; DOF], [[f64; 2]; 2]) {
        let p = &self.params;
        let mut h = equations::assemble(&self.chain, q, qd, trig, m);
        let mut ground_forces = [[0.0; 2]; 2];
        if discrete.anchors.iter().any(Option::is_some) {
            let toes = equations::toe_motion(&self.chain, q, qd, trig);
            for leg in Leg::BOTH {
                let i = leg.index();
                if let Some(anchor) = discrete.anchors[i] {
                    ground_forces[i] = self.contact_force(
                        toes[i].0,
                        toes[i].1,
                        anchor,
                        discrete.slips[i].as_ref(),
                    );
                }
            }
            equations::add_toe_forces(&self.chain, q, trig, &ground_forces, &mut h);
        }
        use Coordinate::*;
        for leg in Leg::BOTH {
            let i = leg.index();
            h[leg.length().index()] +=
                self.leg_force(leg, q, qd, discrete.rest_lengths[i], discrete.rest_rates[i]);
        }
        let spine = -p.k3 * (q[Th3.index()] - q[Th2.index()])
            - p.c3 * (qd[Th3.index()] - qd[Th2.index()])
            + actuation.spine;
        h[Th3.index()] += spine;
        h[Th2.index()] -= spine;
        h[Th1.index()] += actuation.rear_hip;
        h[Th2.index()] -= actuation.rear_hip;
        h[Th4.index()] += actuation.front_hip;
        h[Th3.index()] -= actuation.front_hip;
        (h, ground_forces)
    }

    /// Solves the equations of motion. A mass matrix that is not positive
    /// definite (never for a finite state) gives NaN accelerations, which the
    /// simulator reports as a non-finite failure.
    pub fn dynamics(&self, x: &State, actuation: &Actuation, discrete: &DiscreteState) -> Dynamics {
        let (q, qd) = split(x);
        let (m, h, ground_forces) = self.forces(&q, &qd, actuation, discrete);
        let qdd = equations::solve(&m, &h).unwrap_or([f64::NAN; DOF]);
        Dynamics { qdd, ground_forces }
    }

    /// x' = f(x).
    pub fn derivative(&self, x: &State, actuation: &Actuation, discrete: &DiscreteState) -> State {
        let d = self.dynamics(x, actuation, discrete);
        let mut dx = [0.0; 2 * DOF];
        dx[..DOF].copy_from_slice(&x[DOF..]);
        dx[DOF..].copy_from_slice(&d.qdd);
        dx
    }

    /// Energy stored in the ground springs of the toes in contact, J: of
    /// the surface's deflection under each ([`Model::surface_deflection`]).
    pub fn ground_spring_energy(&self, q: &[f64; DOF], anchors: &Anchors, slips: &Slips) -> f64 {
        let mut e = 0.0;
        for leg in Leg::BOTH {
            if let Some(a) = anchors[leg.index()] {
                let p = self.toe_position(leg, q);
                let [dx, dy] = self.surface_deflection(p, a, slips[leg.index()].as_ref());
                e += 0.5 * self.params.k_ground * (dx * dx + dy * dy);
            }
        }
        e
    }

    /// Total mechanical energy: kinetic, gravity, leg springs (about their
    /// current rest lengths), spine spring and the ground springs in
    /// contact, J.
    pub fn energy(&self, x: &State, discrete: &DiscreteState) -> f64 {
        let (q, qd) = split(x);
        let p = &self.params;
        let spine = q[Coordinate::Th3.index()] - q[Coordinate::Th2.index()];
        self.kinematics.kinetic_energy(&q, &qd)
            + self.kinematics.gravitational_energy(&q, p.gravity)
            + self.leg_spring_energy(&q, &discrete.rest_lengths)
            + 0.5 * p.k3 * spine * spine
            + self.ground_spring_energy(&q, &discrete.anchors, &discrete.slips)
    }
}

/// The model with its actuation and contact modes fixed, as the linearly
/// implicit integrator sees it ([`crate::rosenbrock::StiffMechanics`]): the
/// stiff forces are the leg springs and dampers (on r1, r4) and the
/// Kelvin-Voigt ground on each toe in stance, `K = k_gnd J^T J` and
/// `C = c_gnd J^T J` with the toe's Jacobian J (of a sliding toe, its
/// vertical row only: the friction's coupling `coefficient J_x^T J_y` is
/// not symmetric, and the factorization is). What this leaves out (the
/// change of J and M along the motion, gravity, the spine's soft spring) is
/// about 1% of these terms, and a W-method keeps its order with any
/// approximation.
#[derive(Debug, Clone, Copy)]
pub struct Mechanics<'a> {
    /// The model.
    pub model: &'a Model,
    /// The torques held.
    pub actuation: &'a Actuation,
    /// Anchors and rest lengths where no ramp moves them.
    pub discrete: &'a DiscreteState,
    /// The linkages' ramps under way, taken at each stage's time.
    pub ramps: &'a Ramps,
    /// The trigonometry the guards computed at the step's start.
    pub trig: &'a TrigMemo,
}

/// M, K and C at a step's start.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Linearization {
    m: Matrix8,
    k: Matrix8,
    c: Matrix8,
}

impl Mechanics<'_> {
    /// The anchors and rest lengths at time `t`.
    fn discrete_at(&self, t: f64) -> DiscreteState {
        self.discrete.at(self.ramps, t)
    }

    /// The rows of the toe Jacobians (dx/dq, dy/dq) of the toes in stance.
    fn stance_jacobians(&self, q: &[f64; DOF], trig: &Trig) -> [Option<[[f64; DOF]; 2]>; 2] {
        use Coordinate::*;
        let p = &self.model.params;
        let mut out = [None; 2];
        for leg in Leg::BOTH {
            if self.discrete.anchors[leg.index()].is_none() {
                continue;
            }
            let mut j = [[0.0; DOF]; 2];
            j[0][X1.index()] = 1.0;
            j[1][Y1.index()] = 1.0;
            let mut arm = |angle: Coordinate, length: f64| {
                let a = angle.index();
                j[0][a] = -length * trig.s[a];
                j[1][a] = length * trig.c[a];
            };
            match leg {
                Leg::Rear => arm(Th1, q[R1.index()]),
                Leg::Front => {
                    arm(Th2, p.r2);
                    arm(Th3, p.r3);
                    arm(Th4, q[R4.index()]);
                }
            }
            let (angle, length) = (leg.angle().index(), leg.length().index());
            j[0][length] = trig.c[angle];
            j[1][length] = trig.s[angle];
            out[leg.index()] = Some(j);
        }
        out
    }
}

impl StiffMechanics for Mechanics<'_> {
    type Linearization = Linearization;
    type Stage = ArrowFactor;

    fn acceleration(&self, t: f64, q: &[f64; DOF], qd: &[f64; DOF]) -> Option<[f64; DOF]> {
        let mut m = [[0.0; DOF]; DOF];
        // A stage is a fraction of a step from the step's start, whose
        // trigonometry the memo holds.
        let (h, _) = self.model.forces_into(
            q,
            qd,
            &self.trig.near(q),
            self.actuation,
            &self.discrete_at(t),
            &mut m,
        );
        equations::solve(&m, &h)
    }

    fn linearize(
        &self,
        t: f64,
        q: &[f64; DOF],
        qd: &[f64; DOF],
        out: &mut Linearization,
    ) -> Option<[f64; DOF]> {
        use Coordinate::*;
        // One trigonometry for M and the toe Jacobians, the guards' at the
        // end of the last step.
        let trig = self.trig.trig(q);
        let Linearization { m, k, c } = out;
        // assemble writes only M's entries with a term; the rest must be 0.
        *m = [[0.0; DOF]; DOF];
        let (h, _) = self
            .model
            .forces_into(q, qd, &trig, self.actuation, &self.discrete_at(t), m);
        let acceleration = equations::solve(m, &h)?;
        let p = &self.model.params;
        *k = [[0.0; DOF]; DOF];
        *c = [[0.0; DOF]; DOF];
        k[R1.index()][R1.index()] = p.k1;
        k[R4.index()][R4.index()] = p.k4;
        c[R1.index()][R1.index()] = p.c1;
        c[R4.index()][R4.index()] = p.c4;
        for (leg, j) in Leg::BOTH.iter().zip(self.stance_jacobians(q, &trig)) {
            let Some(j) = j else { continue };
            // The toe's Jacobian is zero outside these columns.
            let columns: &[usize] = match leg {
                Leg::Rear => &[0, 4, 6, 7],
                Leg::Front => &[1, 2, 3, 5, 6, 7],
            };
            // A sliding toe has no horizontal spring or damper.
            let horizontal = if self.discrete.slips[leg.index()].is_some() {
                0.0
            } else {
                1.0
            };
            for &r in columns {
                for &col in columns {
                    let jtj = horizontal * j[0][r] * j[0][col] + j[1][r] * j[1][col];
                    k[r][col] += p.k_ground * jtj;
                    c[r][col] += p.c_ground * jtj;
                }
            }
        }
        Some(acceleration)
    }

    fn stage(&self, lin: &Linearization, s: f64) -> Option<ArrowFactor> {
        ArrowFactor::from_entries(|r, col| {
            lin.m[r][col] + s * lin.c[r][col] + s * s * lin.k[r][col]
        })
    }

    fn solve(
        &self,
        lin: &Linearization,
        stage: &ArrowFactor,
        s: f64,
        rho_q: &[f64; DOF],
        rho_v: &[f64; DOF],
    ) -> [f64; DOF] {
        // M and K are symmetric: summing their rows scaled by rho keeps each
        // entry's terms in column order and lets the rows go in parallel.
        let mut rhs = [0.0; DOF];
        for col in 0..DOF {
            for r in 0..DOF {
                rhs[r] += lin.m[col][r] * rho_v[col] - s * lin.k[col][r] * rho_q[col];
            }
        }
        stage.solve(&rhs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rest_ramp_runs_smoothly_from_where_it_is_to_rest_at_its_end() {
        let r = RestRamp {
            t0: 1.0,
            duration: 0.02,
            from: 0.3,
            from_rate: 0.0,
            to: 0.25,
        };
        assert_eq!(r.at(1.0), (0.3, 0.0));
        assert_eq!(r.at(r.end()), (0.25, 0.0));
        assert_eq!(r.at(2.0), (0.25, 0.0));
        // The rate is the length's derivative; the peak is 1.5 times the
        // mean, at the middle.
        let h = 1e-7;
        for k in 1..20 {
            let t = 1.0 + 1e-3 * f64::from(k);
            let numeric = (r.at(t + h).0 - r.at(t - h).0) / (2.0 * h);
            assert!((numeric - r.at(t).1).abs() < 1e-6, "{t}: {numeric}");
        }
        assert!((r.at(1.01).1 + 1.5 * 0.05 / 0.02).abs() < 1e-12);
        // A ramp turning this one back starts at its length and rate.
        let (l, v) = r.at(1.005);
        let back = RestRamp {
            t0: 1.005,
            duration: 0.02,
            from: l,
            from_rate: v,
            to: 0.3,
        };
        let (l2, v2) = back.at(1.005);
        assert_eq!(l2, l);
        assert!((v2 - v).abs() < 1e-15);
        assert_eq!(back.at(back.end()), (0.3, 0.0));
    }

    #[test]
    fn a_sliding_surface_carries_the_friction_force() {
        // The closed-form shear is the massless surface's: `c d' + k d =
        // -f_x` with `f_x = coefficient f_y`, `f_y = -k e - c e'`, for any
        // motion `e(t)` of the toe; its rate is its derivative.
        let p = ModelParams::CANID;
        let (k, c) = (p.k_ground, p.c_ground);
        let slip = Slip {
            coefficient: -0.6,
            since: 0.1,
            offset_since: 2e-4,
            relaxation_rate: k / c,
            offset: 2e-4,
        };
        let e = |t: f64| -1e-3 * (1.0 + (40.0 * t).sin());
        let de = |t: f64| -4e-2 * (40.0 * t).cos();
        let shear = |t: f64| slip.at(t).shear(e(t));
        for j in 0..20 {
            let t = 0.1 + 1e-4 * f64::from(j);
            let now = slip.at(t);
            let rate = now.shear_rate(de(t));
            let h = 1e-7;
            let numeric = (shear(t + h) - shear(t - h)) / (2.0 * h);
            assert!((numeric - rate).abs() < 1e-6, "{t}: {numeric} vs {rate}");
            let fy = -k * e(t) - c * de(t);
            let balance = c * rate + k * now.shear(e(t)) + slip.coefficient * fy;
            assert!(balance.abs() < 1e-9 * fy.abs(), "{t}: {balance}");
        }
        assert_eq!(slip.at(0.1).offset, 2e-4);
        // The sliding toe's force: friction times the vertical one.
        let model = Model::new(p);
        let f = model.contact_force([1.0, -1e-3], [0.5, -0.2], [0.99, 0.0], Some(&slip));
        assert_eq!(f[1], k * 1e-3 + c * 0.2);
        assert_eq!(f[0], -0.6 * f[1]);
    }

    #[test]
    fn the_structured_solve_agrees_with_nalgebra_and_refuses_indefinite_matrices() {
        let model = Model::new(ModelParams::CANID);
        for q in [
            [-1.1, 0.05, -0.02, -1.2, 0.29, 0.3, 0.4, 0.3],
            [-2.3, 0.6, -0.9, 0.4, 0.21, 0.34, -3.0, 0.1],
        ] {
            let m = model.mass_matrix(&q);
            let b: [f64; DOF] = core::array::from_fn(|i| (i as f64 - 3.0) * 1.7);
            let rows: Matrix8 = core::array::from_fn(|r| core::array::from_fn(|c| m[(r, c)]));
            let ours = equations::solve(&rows, &b).expect("M is positive definite");
            let theirs = m
                .cholesky()
                .expect("spd")
                .solve(&nalgebra::SVector::from(b));
            for i in 0..DOF {
                assert!(
                    (ours[i] - theirs[i]).abs() < 1e-10 * theirs[i].abs().max(1.0),
                    "{i}: {} vs {}",
                    ours[i],
                    theirs[i]
                );
            }
        }
        let mut bad = [[0.0; DOF]; DOF];
        bad[0][0] = -1.0;
        assert!(equations::solve(&bad, &[1.0; DOF]).is_none());
        let mut nan = [[0.0; DOF]; DOF];
        for (i, row) in nan.iter_mut().enumerate() {
            row[i] = f64::NAN;
        }
        assert!(equations::solve(&nan, &[1.0; DOF]).is_none());
    }
}
