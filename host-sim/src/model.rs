//! The 8-DOF equations of motion (SPEC section 2, paper Sec. IV-A):
//! `M(q) qddot = Q(q, qdot, tau, ground)`, from the Lagrangian of the six point
//! masses and the two body inertias of [`Kinematics`].
//!
//! `M = sum_i m_i J_i^T J_i + diag(J2 on th2, J3 on th3)`, and the
//! velocity-product and gravity terms are `-sum_i m_i J_i^T (Jdot_i qdot + g y^)`.
//! Passive leg and spine forces, actuator torques and the Kelvin-Voigt ground
//! (eqs. 15-17) enter Q.

use canid_shared::kinematics::{mass_index, Kinematics, Pose};
use canid_shared::{Coordinate, ModelParams, DOF};
use nalgebra::SMatrix;

/// The full state x = [q, qdot].
pub type State = [f64; 2 * DOF];

/// Which leg.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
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

/// Solves `M x = b` for symmetric positive definite `M` by Cholesky
/// factorisation, in place on fixed arrays (the model's hot path: nalgebra's
/// generic version cost 3x more here). `None` when M is not positive definite.
pub fn cholesky_solve(mut m: Matrix8, mut b: [f64; DOF]) -> Option<[f64; DOF]> {
    for j in 0..DOF {
        let mut d = m[j][j];
        for k in 0..j {
            d -= m[j][k] * m[j][k];
        }
        // Also refuses NaN.
        if d.is_nan() || d <= 0.0 {
            return None;
        }
        let d = d.sqrt();
        m[j][j] = d;
        for i in j + 1..DOF {
            let mut s = m[i][j];
            for k in 0..j {
                s -= m[i][k] * m[j][k];
            }
            m[i][j] = s / d;
        }
    }
    // L y = b, then L^T x = y.
    for i in 0..DOF {
        let mut s = b[i];
        for k in 0..i {
            s -= m[i][k] * b[k];
        }
        b[i] = s / m[i][i];
    }
    for i in (0..DOF).rev() {
        let mut s = b[i];
        for k in i + 1..DOF {
            s -= m[k][i] * b[k];
        }
        b[i] = s / m[i][i];
    }
    Some(b)
}

/// Ground anchors of the toes in contact: where each touched down.
pub type Anchors = [Option<[f64; 2]>; 2];

/// The part of the hybrid (discrete) state that the continuous dynamics
/// depend on: each toe's ground anchor while it is in stance, and each leg
/// spring's rest length, which the 4-bar linkage shortens in swing (paper
/// Sec. IV-A; see [`ModelParams::spring_rest_length`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiscreteState {
    /// Where each toe in stance is anchored, [rear, front].
    pub anchors: Anchors,
    /// Rest length of each leg spring, [rear, front], m.
    pub rest_lengths: [f64; 2],
}

impl DiscreteState {
    /// Both legs in the air at their full rest length.
    pub fn flight(params: &ModelParams) -> DiscreteState {
        DiscreteState {
            anchors: [None; 2],
            rest_lengths: [params.leg_rest_length; 2],
        }
    }
}

/// The model: parameters and geometry.
#[derive(Debug, Clone)]
pub struct Model {
    /// Physical parameters.
    pub params: ModelParams,
    /// Geometry in f64.
    pub kinematics: Kinematics<f64>,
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
            params,
        }
    }

    /// The toe point mass index of a leg.
    fn toe_mass(leg: Leg) -> usize {
        match leg {
            Leg::Rear => mass_index::REAR_TOE,
            Leg::Front => mass_index::FRONT_TOE,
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

    /// Radial leg force (eq. 15) on r_i about the spring's rest length,
    /// positive in compression.
    pub fn leg_force(&self, leg: Leg, q: &[f64; DOF], qd: &[f64; DOF], rest_length: f64) -> f64 {
        let i = leg.length().index();
        self.params
            .leg_force(leg == Leg::Front, q[i], qd[i], rest_length)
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
    /// mass matrix (assembled in the same pass) and the ground forces.
    pub fn forces(
        &self,
        q: &[f64; DOF],
        qd: &[f64; DOF],
        actuation: &Actuation,
        discrete: &DiscreteState,
    ) -> (Matrix8, [f64; DOF], [[f64; 2]; 2]) {
        let p = &self.params;
        let mut m = [[0.0; DOF]; DOF];
        let mut h = [0.0; DOF];
        let mut ground_forces = [[0.0; 2]; 2];
        let pose = Pose::new(q);
        let (x, y) = (Coordinate::X1.index(), Coordinate::Y1.index());
        // Upper triangle only; mirrored below.
        let mut add = |r: usize, c: usize, v: f64| {
            if r <= c {
                m[r][c] += v;
            } else {
                m[c][r] += v;
            }
        };
        for (index, pm) in self.kinematics.masses.iter().enumerate() {
            let motion = pm.point.motion(&pose, qd);
            let (pos, vel, acc) = (
                motion.position,
                motion.velocity,
                motion.velocity_product_acceleration,
            );
            let mass = pm.mass;
            // External force on this point: gravity, velocity-product terms, ground.
            let mut f = [-mass * acc[0], -mass * (acc[1] + p.gravity)];
            for leg in Leg::BOTH {
                if index == Self::toe_mass(leg) {
                    if let Some(anchor) = discrete.anchors[leg.index()] {
                        let g = self.ground_force(pos, vel, anchor);
                        ground_forces[leg.index()] = g;
                        f[0] += g[0];
                        f[1] += g[1];
                    }
                }
            }
            // Q += J^T f and M += m J^T J, column by column of J: x1 (1, 0),
            // y1 (0, 1), each angle a (-s, c), each variable length (c, s).
            h[x] += f[0];
            h[y] += f[1];
            add(x, x, mass);
            add(y, y, mass);
            let arms = motion.arms();
            for (i, arm) in arms.iter().enumerate() {
                let (k, a, c, s, var) = (
                    arm.angle,
                    arm.length,
                    arm.cos,
                    arm.sin,
                    arm.length_coordinate,
                );
                h[k] += a * (-s * f[0] + c * f[1]);
                add(x, k, -mass * a * s);
                add(y, k, mass * a * c);
                for aj in &arms[i..] {
                    add(
                        k,
                        aj.angle,
                        mass * a * aj.length * (c * aj.cos + s * aj.sin),
                    );
                }
                if let Some(r) = var {
                    h[r] += c * f[0] + s * f[1];
                    add(x, r, mass * c);
                    add(y, r, mass * s);
                    add(r, r, mass);
                    for aj in arms {
                        // e_perp(phi_j) . e(phi_i)
                        add(aj.angle, r, mass * aj.length * (aj.cos * s - aj.sin * c));
                    }
                }
            }
        }
        for (c, inertia) in &self.kinematics.body_inertias {
            m[c.index()][c.index()] += inertia;
        }
        for r in 0..DOF {
            for c in 0..r {
                m[r][c] = m[c][r];
            }
        }
        use Coordinate::*;
        h[R1.index()] += self.leg_force(Leg::Rear, q, qd, discrete.rest_lengths[0]);
        h[R4.index()] += self.leg_force(Leg::Front, q, qd, discrete.rest_lengths[1]);
        let spine = -p.k3 * (q[Th3.index()] - q[Th2.index()])
            - p.c3 * (qd[Th3.index()] - qd[Th2.index()])
            + actuation.spine;
        h[Th3.index()] += spine;
        h[Th2.index()] -= spine;
        h[Th1.index()] += actuation.rear_hip;
        h[Th2.index()] -= actuation.rear_hip;
        h[Th4.index()] += actuation.front_hip;
        h[Th3.index()] -= actuation.front_hip;
        (m, h, ground_forces)
    }

    /// Solves the equations of motion. A mass matrix that is not positive
    /// definite (never for a finite state) gives NaN accelerations, which the
    /// simulator reports as a non-finite failure.
    pub fn dynamics(&self, x: &State, actuation: &Actuation, discrete: &DiscreteState) -> Dynamics {
        let (q, qd) = split(x);
        let (m, h, ground_forces) = self.forces(&q, &qd, actuation, discrete);
        let qdd = cholesky_solve(m, h).unwrap_or([f64::NAN; DOF]);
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

    /// Energy stored in the ground springs of the toes in contact, J.
    pub fn ground_spring_energy(&self, q: &[f64; DOF], anchors: &Anchors) -> f64 {
        let mut e = 0.0;
        for leg in Leg::BOTH {
            if let Some(a) = anchors[leg.index()] {
                let p = self.toe_position(leg, q);
                let (dx, dy) = (p[0] - a[0], p[1] - a[1]);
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
            + self.ground_spring_energy(&q, &discrete.anchors)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solve_agrees_with_nalgebra_and_refuses_indefinite_matrices() {
        let model = Model::new(ModelParams::CANID);
        let q = [-1.1, 0.05, -0.02, -1.2, 0.29, 0.3, 0.4, 0.3];
        let m = model.mass_matrix(&q);
        let b: [f64; DOF] = core::array::from_fn(|i| (i as f64 - 3.0) * 1.7);
        let ours = cholesky_solve(
            core::array::from_fn(|r| core::array::from_fn(|c| m[(r, c)])),
            b,
        )
        .expect("M is positive definite");
        let theirs = m
            .cholesky()
            .expect("spd")
            .solve(&nalgebra::SVector::from(b));
        for i in 0..DOF {
            assert!((ours[i] - theirs[i]).abs() < 1e-9 * theirs[i].abs().max(1.0));
        }
        let mut bad = [[0.0; DOF]; DOF];
        bad[0][0] = -1.0;
        assert!(cholesky_solve(bad, b).is_none());
    }
}
