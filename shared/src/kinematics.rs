//! Where the point masses of the 8-DOF model are (SPEC section 2, paper Fig. 6).
//!
//! Every point of interest is the rear hip plus a chain of at most three arms,
//! each along an absolute angle with a fixed or a variable (leg) length:
//! `p = (x1, y1) + sum_k a_k e(phi_k)`, `e(phi) = (cos phi, sin phi)`.
//! From that one description follow positions, velocities, the Jacobians
//! `dp/dq` and the velocity-product acceleration `Jdot qdot` that the
//! simulator's Lagrangian needs, generic over the float type so the firmware
//! evaluates the same geometry in f32.

use crate::ModelParams;
use num_traits::Float;

/// Number of generalized coordinates, q = [th1, th2, th3, th4, r1, r4, x1, y1].
pub const DOF: usize = 8;

/// Indices of the generalized coordinates in q.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Coordinate {
    /// Rear leg angle th1.
    Th1 = 0,
    /// Rear body angle th2.
    Th2 = 1,
    /// Front body angle th3.
    Th3 = 2,
    /// Front leg angle th4.
    Th4 = 3,
    /// Rear leg length r1.
    R1 = 4,
    /// Front leg length r4.
    R4 = 5,
    /// Rear hip x1.
    X1 = 6,
    /// Rear hip y1.
    Y1 = 7,
}

impl Coordinate {
    /// Position of this coordinate in q.
    pub const fn index(self) -> usize {
        self as usize
    }
}

/// Length of one arm: a model constant or one of the generalized coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ArmLength<T> {
    /// A fixed length, m.
    Fixed(T),
    /// The (leg) length coordinate at this index of q.
    Variable(Coordinate),
}

/// One arm of a kinematic chain: a length along an absolute angle coordinate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arm<T> {
    /// The absolute angle the arm lies along.
    pub angle: Coordinate,
    /// Its length.
    pub length: ArmLength<T>,
}

/// A point fixed in the model: the rear hip plus up to three arms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point<T> {
    arms: [Arm<T>; 3],
    count: usize,
}

/// A configuration q with the sines and cosines of its four angles, computed
/// once: every point of the model reuses them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose<T> {
    /// The generalized coordinates.
    pub q: [T; DOF],
    cos: [T; 4],
    sin: [T; 4],
}

impl<T: Float> Pose<T> {
    /// The pose of configuration `q`.
    pub fn new(q: &[T; DOF]) -> Pose<T> {
        Pose {
            q: *q,
            cos: core::array::from_fn(|i| q[i].cos()),
            sin: core::array::from_fn(|i| q[i].sin()),
        }
    }

    /// The pose of configuration `q` whose angles' cosines and sines the
    /// caller has already (the simulator shares them with its equations of
    /// motion); they must be `q[i].cos()` and `q[i].sin()`, as
    /// [`Pose::new`] computes them.
    pub fn from_trigonometry(q: &[T; DOF], cos: [T; 4], sin: [T; 4]) -> Pose<T> {
        Pose { q: *q, cos, sin }
    }
}

/// One arm evaluated at a pose: all the Lagrangian needs of it. The arm
/// contributes the Jacobian column `length (-sin, cos)` for its angle and,
/// when its length is a coordinate, the column `(cos, sin)` for that length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmTerm<T> {
    /// Index in q of the arm's angle.
    pub angle: usize,
    /// The arm's length now, m.
    pub length: T,
    /// cos of the angle.
    pub cos: T,
    /// sin of the angle.
    pub sin: T,
    /// Index in q of the length, when it is a coordinate (a leg).
    pub length_coordinate: Option<usize>,
}

/// Everything about one point's motion at once (one pass over its arms).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointMotion<T> {
    /// Position.
    pub position: [T; 2],
    /// Velocity.
    pub velocity: [T; 2],
    /// `Jdot qdot`: the acceleration when qddot = 0 (centripetal
    /// `-a w^2 e` and Coriolis `2 adot w e_perp` terms).
    pub velocity_product_acceleration: [T; 2],
    arms: [ArmTerm<T>; 3],
    count: usize,
}

impl<T> PointMotion<T> {
    /// The evaluated arms, rear hip outwards; with the x1 and y1 columns
    /// (1, 0) and (0, 1) they give the point's Jacobian.
    pub fn arms(&self) -> &[ArmTerm<T>] {
        &self.arms[..self.count]
    }
}

fn real<T: Float>(x: f64) -> T {
    // f64 -> f32/f64 conversion never fails for finite model constants.
    T::from(x).unwrap_or_else(T::nan)
}

impl<T: Float> Point<T> {
    /// The rear hip itself.
    pub fn hip() -> Point<T> {
        Point {
            arms: [Arm {
                angle: Coordinate::Th1,
                length: ArmLength::Fixed(T::zero()),
            }; 3],
            count: 0,
        }
    }

    /// This point with one more arm at the end of its chain.
    pub fn then(mut self, angle: Coordinate, length: ArmLength<T>) -> Point<T> {
        if self.count < 3 {
            self.arms[self.count] = Arm { angle, length };
            self.count += 1;
        }
        self
    }

    /// The arms of the chain.
    pub fn arms(&self) -> &[Arm<T>] {
        &self.arms[..self.count]
    }

    fn arm_terms(arm: &Arm<T>, pose: &Pose<T>) -> (T, T, T) {
        // Angle coordinates are th1..th4, indices 0..4 of q.
        let k = arm.angle.index();
        let a = match arm.length {
            ArmLength::Fixed(l) => l,
            ArmLength::Variable(c) => pose.q[c.index()],
        };
        (a, pose.cos[k], pose.sin[k])
    }

    /// Position, velocity, `Jdot qdot` and the evaluated arms in one pass:
    /// the simulator's equations of motion are built from this.
    pub fn motion(&self, pose: &Pose<T>, qd: &[T; DOF]) -> PointMotion<T> {
        let q = &pose.q;
        let two = T::one() + T::one();
        let unused = ArmTerm {
            angle: 0,
            length: T::zero(),
            cos: T::zero(),
            sin: T::zero(),
            length_coordinate: None,
        };
        let mut m = PointMotion {
            position: [q[Coordinate::X1.index()], q[Coordinate::Y1.index()]],
            velocity: [qd[Coordinate::X1.index()], qd[Coordinate::Y1.index()]],
            velocity_product_acceleration: [T::zero(); 2],
            arms: [unused; 3],
            count: 0,
        };
        for arm in self.arms() {
            let (a, c, s) = Self::arm_terms(arm, pose);
            let k = arm.angle.index();
            let w = qd[k];
            let (a_dot, length_coordinate) = match arm.length {
                ArmLength::Fixed(_) => (T::zero(), None),
                ArmLength::Variable(r) => (qd[r.index()], Some(r.index())),
            };
            m.position[0] = m.position[0] + a * c;
            m.position[1] = m.position[1] + a * s;
            m.velocity[0] = m.velocity[0] + (a_dot * c - a * w * s);
            m.velocity[1] = m.velocity[1] + (a_dot * s + a * w * c);
            let acc = &mut m.velocity_product_acceleration;
            acc[0] = acc[0] + (-a * w * w * c - two * a_dot * w * s);
            acc[1] = acc[1] + (-a * w * w * s + two * a_dot * w * c);
            m.arms[m.count] = ArmTerm {
                angle: k,
                length: a,
                cos: c,
                sin: s,
                length_coordinate,
            };
            m.count += 1;
        }
        m
    }

    /// Position in the world frame.
    pub fn position(&self, pose: &Pose<T>) -> [T; 2] {
        let q = &pose.q;
        let mut p = [q[Coordinate::X1.index()], q[Coordinate::Y1.index()]];
        for arm in self.arms() {
            let (a, c, s) = Self::arm_terms(arm, pose);
            p[0] = p[0] + a * c;
            p[1] = p[1] + a * s;
        }
        p
    }

    /// Velocity in the world frame.
    pub fn velocity(&self, pose: &Pose<T>, qd: &[T; DOF]) -> [T; 2] {
        let mut v = [qd[Coordinate::X1.index()], qd[Coordinate::Y1.index()]];
        for arm in self.arms() {
            let (a, c, s) = Self::arm_terms(arm, pose);
            let w = qd[arm.angle.index()];
            let a_dot = match arm.length {
                ArmLength::Fixed(_) => T::zero(),
                ArmLength::Variable(k) => qd[k.index()],
            };
            v[0] = v[0] + a_dot * c - a * w * s;
            v[1] = v[1] + a_dot * s + a * w * c;
        }
        v
    }
}

/// A point with mass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointMass<T> {
    /// Where it is.
    pub point: Point<T>,
    /// Its mass, kg.
    pub mass: T,
}

/// Indices into [`Kinematics::masses`].
pub mod mass_index {
    /// Rear toe m0.
    pub const REAR_TOE: usize = 0;
    /// Rear leg m1.
    pub const REAR_LEG: usize = 1;
    /// Rear body m2.
    pub const REAR_BODY: usize = 2;
    /// Front body m3.
    pub const FRONT_BODY: usize = 3;
    /// Front leg m4.
    pub const FRONT_LEG: usize = 4;
    /// Front toe m5.
    pub const FRONT_TOE: usize = 5;
}

/// Names of the body points that must never reach the ground (SPEC section 2,
/// failure), in the order of [`Kinematics::body_points`].
pub const BODY_POINT_NAMES: [&str; 5] = [
    "rear hip",
    "spine joint",
    "front hip",
    "rear body COM",
    "front body COM",
];

/// The model's geometry and mass distribution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kinematics<T> {
    /// The six point masses m0..m5 (see [`mass_index`]).
    pub masses: [PointMass<T>; 6],
    /// Body segment inertias about their COMs, on th2 and th3.
    pub body_inertias: [(Coordinate, T); 2],
    /// Rear hip, spine joint, front hip, and the two body COMs.
    pub body_points: [Point<T>; 5],
    /// The rear toe (m0) and front toe (m5) points.
    pub toes: [Point<T>; 2],
    /// The rear and front hips.
    pub hips: [Point<T>; 2],
    /// Total mass, kg.
    pub total_mass: T,
}

impl<T: Float> Kinematics<T> {
    /// The geometry of SPEC section 2 for the given parameters, with the
    /// constants converted to `T` once.
    pub fn new(p: &ModelParams) -> Kinematics<T> {
        use ArmLength::{Fixed, Variable};
        use Coordinate::*;
        let f = |x: f64| Fixed(real::<T>(x));
        let hip_r = Point::hip();
        let spine = hip_r.then(Th2, f(p.r2));
        let hip_f = spine.then(Th3, f(p.r3));
        let toe_r = hip_r.then(Th1, Variable(R1));
        let toe_f = hip_f.then(Th4, Variable(R4));
        let com_r = hip_r.then(Th2, f(p.d2));
        // m3 at H_f - d3 e(th3) = S + (r3 - d3) e(th3).
        let com_f = spine.then(Th3, f(p.r3 - p.d3));
        let pm = |point, mass: f64| PointMass {
            point,
            mass: real(mass),
        };
        Kinematics {
            masses: [
                pm(toe_r, p.m0),
                pm(hip_r.then(Th1, f(p.d1)), p.m1),
                pm(com_r, p.m2),
                pm(com_f, p.m3),
                pm(hip_f.then(Th4, f(p.d4)), p.m4),
                pm(toe_f, p.m5),
            ],
            body_inertias: [(Th2, real(p.j2)), (Th3, real(p.j3))],
            body_points: [hip_r, spine, hip_f, com_r, com_f],
            toes: [toe_r, toe_f],
            hips: [hip_r, hip_f],
            total_mass: real(p.total_mass()),
        }
    }

    /// Centre of mass position.
    pub fn com_position(&self, q: &[T; DOF]) -> [T; 2] {
        let pose = Pose::new(q);
        let mut c = [T::zero(); 2];
        for m in &self.masses {
            let p = m.point.position(&pose);
            let w = m.mass;
            c[0] = c[0] + w * p[0];
            c[1] = c[1] + w * p[1];
        }
        [c[0] / self.total_mass, c[1] / self.total_mass]
    }

    /// Centre of mass velocity.
    pub fn com_velocity(&self, q: &[T; DOF], qd: &[T; DOF]) -> [T; 2] {
        self.com_velocity_at(&Pose::new(q), qd)
    }

    /// [`Kinematics::com_velocity`] at a pose already evaluated.
    pub fn com_velocity_at(&self, pose: &Pose<T>, qd: &[T; DOF]) -> [T; 2] {
        let mut c = [T::zero(); 2];
        for m in &self.masses {
            let v = m.point.velocity(pose, qd);
            let w = m.mass;
            c[0] = c[0] + w * v[0];
            c[1] = c[1] + w * v[1];
        }
        [c[0] / self.total_mass, c[1] / self.total_mass]
    }

    /// Kinetic energy `1/2 sum m |v|^2 + 1/2 J w^2`.
    pub fn kinetic_energy(&self, q: &[T; DOF], qd: &[T; DOF]) -> T {
        let half: T = real(0.5);
        let pose = Pose::new(q);
        let mut e = T::zero();
        for m in &self.masses {
            let v = m.point.velocity(&pose, qd);
            e = e + half * m.mass * (v[0] * v[0] + v[1] * v[1]);
        }
        for (c, j) in &self.body_inertias {
            let w = qd[c.index()];
            e = e + half * *j * w * w;
        }
        e
    }

    /// Gravitational potential energy `sum m g y`.
    pub fn gravitational_energy(&self, q: &[T; DOF], gravity: T) -> T {
        let pose = Pose::new(q);
        let mut e = T::zero();
        for m in &self.masses {
            e = e + m.mass * gravity * m.point.position(&pose)[1];
        }
        e
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_q() -> ([f64; DOF], [f64; DOF]) {
        (
            [-1.2, 0.1, -0.05, -1.9, 0.29, 0.31, 0.4, 0.35],
            [3.0, -0.7, 1.1, -2.0, 0.4, -0.3, 2.1, -0.5],
        )
    }

    #[test]
    fn geometry_matches_spec_section_2() {
        let p = ModelParams::CANID;
        let k = Kinematics::<f64>::new(&p);
        let (q, _) = sample_q();
        let e = |a: f64| [a.cos(), a.sin()];
        let s = [q[6] + p.r2 * e(q[1])[0], q[7] + p.r2 * e(q[1])[1]];
        let hf = [s[0] + p.r3 * e(q[2])[0], s[1] + p.r3 * e(q[2])[1]];
        let m3 = [hf[0] - p.d3 * e(q[2])[0], hf[1] - p.d3 * e(q[2])[1]];
        let toe_f = [hf[0] + q[5] * e(q[3])[0], hf[1] + q[5] * e(q[3])[1]];
        let close = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs() + (a[1] - b[1]).abs() < 1e-14;
        let pose = Pose::new(&q);
        assert!(close(k.body_points[1].position(&pose), s));
        assert!(close(k.body_points[2].position(&pose), hf));
        assert!(close(
            k.masses[mass_index::FRONT_BODY].point.position(&pose),
            m3
        ));
        assert!(close(k.toes[1].position(&pose), toe_f));
    }

    #[test]
    fn jacobian_and_velocity_product_agree_with_finite_differences() {
        let k = Kinematics::<f64>::new(&ModelParams::CANID);
        let (q, qd) = sample_q();
        let h = 1e-6;
        let pose = Pose::new(&q);
        for m in &k.masses {
            let motion = m.point.motion(&pose, &qd);
            // velocity = J qd, with J from the arms.
            let mut v = [qd[Coordinate::X1.index()], qd[Coordinate::Y1.index()]];
            for arm in motion.arms() {
                let w = qd[arm.angle];
                v[0] += -arm.length * arm.sin * w;
                v[1] += arm.length * arm.cos * w;
                if let Some(r) = arm.length_coordinate {
                    v[0] += arm.cos * qd[r];
                    v[1] += arm.sin * qd[r];
                }
            }
            let v_direct = m.point.velocity(&pose, &qd);
            assert!((v[0] - v_direct[0]).abs() < 1e-12 && (v[1] - v_direct[1]).abs() < 1e-12);
            assert!((motion.velocity[0] - v_direct[0]).abs() < 1e-12);
            assert!((motion.velocity[1] - v_direct[1]).abs() < 1e-12);
            assert_eq!(motion.position, m.point.position(&pose));
            // Jdot qd = d/dt (J qd) at qdd = 0, by a central difference along qd.
            let shift = |sign: f64| {
                let qs: [f64; DOF] = core::array::from_fn(|i| q[i] + sign * h * qd[i]);
                m.point.velocity(&Pose::new(&qs), &qd)
            };
            let (vp, vm) = (shift(1.0), shift(-1.0));
            let fd = [(vp[0] - vm[0]) / (2.0 * h), (vp[1] - vm[1]) / (2.0 * h)];
            let a = motion.velocity_product_acceleration;
            assert!((fd[0] - a[0]).abs() < 1e-6 && (fd[1] - a[1]).abs() < 1e-6);
        }
    }

    #[test]
    fn f32_and_f64_agree() {
        let k = Kinematics::<f64>::new(&ModelParams::CANID);
        let k32 = Kinematics::<f32>::new(&ModelParams::CANID);
        let (q, qd) = sample_q();
        let q32: [f32; DOF] = core::array::from_fn(|i| q[i] as f32);
        let qd32: [f32; DOF] = core::array::from_fn(|i| qd[i] as f32);
        let v64 = k.com_velocity(&q, &qd);
        let v32 = k32.com_velocity(&q32, &qd32);
        assert!((v64[1] - v32[1] as f64).abs() < 1e-5);
    }
}
