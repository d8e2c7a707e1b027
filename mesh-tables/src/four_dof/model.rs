//! The 4-DOF model of paper Sec. III-A (Fig. 2): a planar three-link robot
//! whose two body masses sit at the hips, on massless spring-damper legs.
//!
//! The legs carry no mass, so the robot's configuration is the body's alone
//! in every phase: `z = [x1, y1, th2, th3]`, the rear hip `P1 = (x1, y1)`,
//! the rear body segment's angle `th2` and the front segment's `th3`
//! (absolute, from +x, CCW positive; SPEC section 1). The spine joint is
//! `S = P1 + L2 e(th2)`, the front hip `P2 = S + L3 e(th3)`, `e(a) = (cos a,
//! sin a)`. A leg in stance is a spring-damper from its hip to a pinned toe
//! and adds forces, not coordinates. In rear stance the paper's coordinates
//! `q = [th1, th2, th3, l]` (eq. 3) are this `z` with the rear hip written
//! in polar form about the toe ([`paper_coordinates`]): the same Lagrangian,
//! and the same motion (see `docs/four-dof-model.md`).
//!
//! Kinetic energy: `T = m1 |P1'|^2 / 2 + J1 th2'^2 / 2 + m2 |P2'|^2 / 2 +
//! J2 th3'^2 / 2` (each hip mass turns with its own segment). Potential:
//! gravity, the spine spring `K (th3 - th2)^2 / 2` (straight at rest) and,
//! per stance leg, `k (l - l0)^2 / 2`. Lagrange's equations give eq. (4) as
//! `M(z) z'' = Q(z, z', ...)`, assembled from the hips' Jacobians.

pub use canid_plant::Leg;
use serde::Serialize;

/// Generalized coordinates.
pub const DOF: usize = 4;
/// Dimension of the continuous state `[z, z']`.
pub const STATE_DIM: usize = 2 * DOF;
/// Index of x1 (rear hip, forward), m.
pub const X1: usize = 0;
/// Index of y1 (rear hip height), m.
pub const Y1: usize = 1;
/// Index of th2 (rear body segment), rad.
pub const TH2: usize = 2;
/// Index of th3 (front body segment), rad.
pub const TH3: usize = 3;

/// Generalized coordinates `z`.
pub type Coordinates = [f64; DOF];
/// The continuous state `[z, z']`.
pub type State = [f64; STATE_DIM];
/// Where each stance toe is pinned, `[rear, front]` (`None`: in the air).
pub type Anchors = [Option<[f64; 2]>; 2];

/// Physical parameters (paper Fig. 2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Params {
    /// Rear hip mass m1, kg.
    pub rear_mass: f64,
    /// Front hip mass m2, kg.
    pub front_mass: f64,
    /// Rotational inertia J1 of the rear mass (turns with th2), kg m^2.
    pub rear_inertia: f64,
    /// Rotational inertia J2 of the front mass (turns with th3), kg m^2.
    pub front_inertia: f64,
    /// Rest length l0 of the rear leg, m.
    pub rear_leg_rest_length: f64,
    /// Rest length l0' of the front leg, m.
    pub front_leg_rest_length: f64,
    /// Rear body segment L2, rear hip to spine joint, m.
    pub rear_segment: f64,
    /// Front body segment L3, spine joint to front hip, m.
    pub front_segment: f64,
    /// Leg stiffness k_leg (both legs), N/m.
    pub leg_stiffness: f64,
    /// Leg damping b_leg (both legs), N s/m.
    pub leg_damping: f64,
    /// Spine stiffness K_spine, N m/rad.
    pub spine_stiffness: f64,
    /// Spine damping B_spine, N m s/rad.
    pub spine_damping: f64,
    /// Gravity, m/s^2.
    pub gravity: f64,
}

impl Params {
    /// The paper's parameters (Fig. 2), g = 9.81 m/s^2 (SPEC section 1).
    pub const PAPER: Params = Params {
        rear_mass: 2.0,
        front_mass: 2.0,
        rear_inertia: 0.0052,
        front_inertia: 0.0052,
        rear_leg_rest_length: 0.254,
        front_leg_rest_length: 0.254,
        rear_segment: 0.254,
        front_segment: 0.254,
        leg_stiffness: 1550.0,
        leg_damping: 79.0,
        spine_stiffness: 60.0,
        spine_damping: 2.0,
        gravity: 9.81,
    };

    /// The same robot without damping (for conservation tests).
    pub fn undamped(self) -> Params {
        Params {
            leg_damping: 0.0,
            spine_damping: 0.0,
            ..self
        }
    }

    /// m1 + m2, kg.
    pub fn total_mass(&self) -> f64 {
        self.rear_mass + self.front_mass
    }

    /// Rest length of a leg, m.
    pub fn rest_length(&self, leg: Leg) -> f64 {
        match leg {
            Leg::Rear => self.rear_leg_rest_length,
            Leg::Front => self.front_leg_rest_length,
        }
    }
}

/// A point of the body: position, velocity, Jacobian `d p / d z` and the
/// velocity-product part of its acceleration (`p'' = J z'' + bias`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointMotion {
    /// Position, m.
    pub position: [f64; 2],
    /// Velocity, m/s.
    pub velocity: [f64; 2],
    /// Rows x and y of the Jacobian.
    pub jacobian: [[f64; DOF]; 2],
    /// `J' z'`, m/s^2.
    pub bias: [f64; 2],
}

/// The points the model knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum BodyPoint {
    /// P1, where m1 and the rear leg are.
    RearHip,
    /// S, the spine joint.
    Spine,
    /// P2, where m2 and the front leg are.
    FrontHip,
}

impl BodyPoint {
    /// All three, rear to front.
    pub const ALL: [BodyPoint; 3] = [BodyPoint::RearHip, BodyPoint::Spine, BodyPoint::FrontHip];

    /// The hip a leg hangs from.
    pub fn hip(leg: Leg) -> BodyPoint {
        match leg {
            Leg::Rear => BodyPoint::RearHip,
            Leg::Front => BodyPoint::FrontHip,
        }
    }

    /// A short name.
    pub fn name(self) -> &'static str {
        match self {
            BodyPoint::RearHip => "rear hip",
            BodyPoint::Spine => "spine joint",
            BodyPoint::FrontHip => "front hip",
        }
    }
}

/// What one stance leg does to the robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegLoad {
    /// Leg length l = |hip - toe|, m.
    pub length: f64,
    /// l', m/s.
    pub length_rate: f64,
    /// Axial spring-damper force `k (l0 - l) - b l'`, N (positive pushes).
    pub axial: f64,
    /// The force on the hip, N: equal to the ground's force on the toe,
    /// since the leg has no mass (axial part plus `tau / l` across the leg).
    pub ground_force: [f64; 2],
    /// Rate of the leg angle (hip to toe), rad/s.
    pub angle_rate: f64,
}

/// The generalized forces at one state and where they come from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Forces {
    /// `Q`: everything in Lagrange's equations but `M z''`.
    pub generalized: Coordinates,
    /// The stance legs' loads, `[rear, front]`.
    pub legs: [Option<LegLoad>; 2],
    /// Power the rear hip motor puts in, W.
    pub actuator_power: f64,
    /// Power the leg and spine dampers take out, W (>= 0).
    pub dissipated_power: f64,
}

/// Everything the dynamics produce at one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dynamics {
    /// z'', eq. (4).
    pub acceleration: Coordinates,
    /// The forces behind it.
    pub forces: Forces,
}

fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// The leg angle (hip to toe, absolute) and length for a toe at `toe`.
fn leg_geometry(hip: [f64; 2], toe: [f64; 2]) -> (f64, f64) {
    let d = [toe[0] - hip[0], toe[1] - hip[1]];
    (d[1].atan2(d[0]), d[0].hypot(d[1]))
}

/// The paper's rear-stance coordinates `q = [th1, th2, th3, l]` (eq. 3) of
/// configuration `z` with the rear toe pinned at `toe`: th1 is the rear
/// leg's angle (hip to toe, absolute from +x, so -90 deg points straight
/// down), l its length.
pub fn paper_coordinates(z: &Coordinates, toe: [f64; 2]) -> [f64; DOF] {
    let (th1, l) = leg_geometry([z[X1], z[Y1]], toe);
    [th1, z[TH2], z[TH3], l]
}

/// The paper's rear-stance state `[q, q']` (eq. 3 and below) of state `x`
/// with the rear toe pinned at `toe`.
pub fn paper_state(x: &State, toe: [f64; 2]) -> [f64; STATE_DIM] {
    let (z, zd) = split(x);
    let q = paper_coordinates(&z, toe);
    // d = toe - P1 with the toe fixed: d' = -P1'.
    let d = [toe[0] - z[X1], toe[1] - z[Y1]];
    let l = q[3];
    let leg_rate = (d[1] * zd[X1] - d[0] * zd[Y1]) / (l * l);
    let length_rate = -(d[0] * zd[X1] + d[1] * zd[Y1]) / l;
    [
        q[0],
        q[1],
        q[2],
        q[3],
        leg_rate,
        zd[TH2],
        zd[TH3],
        length_rate,
    ]
}

/// The inverse of [`paper_coordinates`].
pub fn from_paper_coordinates(q: &[f64; DOF], toe: [f64; 2]) -> Coordinates {
    let [th1, th2, th3, l] = *q;
    [toe[0] - l * th1.cos(), toe[1] - l * th1.sin(), th2, th3]
}

/// The model: parameters, kinematics, energy and equations of motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Model {
    /// Physical parameters.
    pub params: Params,
}

impl Model {
    /// The model with these parameters.
    pub fn new(params: Params) -> Model {
        Model { params }
    }

    /// Position, velocity, Jacobian and bias acceleration of a body point.
    pub fn point(&self, point: BodyPoint, z: &Coordinates, zd: &Coordinates) -> PointMotion {
        let p = &self.params;
        let mut m = PointMotion {
            position: [z[X1], z[Y1]],
            velocity: [zd[X1], zd[Y1]],
            jacobian: [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]],
            bias: [0.0; 2],
        };
        let segments: &[(usize, f64)] = match point {
            BodyPoint::RearHip => &[],
            BodyPoint::Spine => &[(TH2, p.rear_segment)],
            BodyPoint::FrontHip => &[(TH2, p.rear_segment), (TH3, p.front_segment)],
        };
        for &(k, length) in segments {
            let (s, c) = z[k].sin_cos();
            let w = zd[k];
            m.position[0] += length * c;
            m.position[1] += length * s;
            m.velocity[0] -= length * s * w;
            m.velocity[1] += length * c * w;
            m.jacobian[0][k] = -length * s;
            m.jacobian[1][k] = length * c;
            m.bias[0] -= length * c * w * w;
            m.bias[1] -= length * s * w * w;
        }
        m
    }

    /// Position of a body point, m.
    pub fn position(&self, point: BodyPoint, z: &Coordinates) -> [f64; 2] {
        self.point(point, z, &[0.0; DOF]).position
    }

    /// Centre of mass position and velocity.
    pub fn com(&self, z: &Coordinates, zd: &Coordinates) -> ([f64; 2], [f64; 2]) {
        let p = &self.params;
        let (r, f) = (
            self.point(BodyPoint::RearHip, z, zd),
            self.point(BodyPoint::FrontHip, z, zd),
        );
        let m = p.total_mass();
        let avg = |a: f64, b: f64| (p.rear_mass * a + p.front_mass * b) / m;
        (
            [
                avg(r.position[0], f.position[0]),
                avg(r.position[1], f.position[1]),
            ],
            [
                avg(r.velocity[0], f.velocity[0]),
                avg(r.velocity[1], f.velocity[1]),
            ],
        )
    }

    /// The mass matrix `M(z) = sum m J^T J + diag(0, 0, J1, J2)`.
    pub fn mass_matrix(&self, z: &Coordinates) -> [[f64; DOF]; DOF] {
        let p = &self.params;
        let mut m = [[0.0; DOF]; DOF];
        m[TH2][TH2] = p.rear_inertia;
        m[TH3][TH3] = p.front_inertia;
        for (point, mass) in [
            (BodyPoint::RearHip, p.rear_mass),
            (BodyPoint::FrontHip, p.front_mass),
        ] {
            let j = self.point(point, z, &[0.0; DOF]).jacobian;
            for a in 0..DOF {
                for b in 0..DOF {
                    m[a][b] += mass * (j[0][a] * j[0][b] + j[1][a] * j[1][b]);
                }
            }
        }
        m
    }

    /// Kinetic energy, J.
    pub fn kinetic_energy(&self, z: &Coordinates, zd: &Coordinates) -> f64 {
        let m = self.mass_matrix(z);
        let mut t = 0.0;
        for a in 0..DOF {
            for b in 0..DOF {
                t += 0.5 * zd[a] * m[a][b] * zd[b];
            }
        }
        t
    }

    /// Potential energy (gravity, spine, stance leg springs), J.
    pub fn potential_energy(&self, z: &Coordinates, anchors: &Anchors) -> f64 {
        let p = &self.params;
        let (r, f) = (
            self.position(BodyPoint::RearHip, z),
            self.position(BodyPoint::FrontHip, z),
        );
        let bend = z[TH3] - z[TH2];
        let mut v = p.gravity * (p.rear_mass * r[1] + p.front_mass * f[1])
            + 0.5 * p.spine_stiffness * bend * bend;
        for leg in Leg::BOTH {
            v += self.leg_spring_energy(leg, z, anchors);
        }
        v
    }

    /// Energy held by a stance leg's spring, J (0 in the air).
    pub fn leg_spring_energy(&self, leg: Leg, z: &Coordinates, anchors: &Anchors) -> f64 {
        anchors[leg.index()].map_or(0.0, |toe| {
            let hip = self.position(BodyPoint::hip(leg), z);
            let stretch = leg_geometry(hip, toe).1 - self.params.rest_length(leg);
            0.5 * self.params.leg_stiffness * stretch * stretch
        })
    }

    /// Total mechanical energy, J.
    pub fn energy(&self, x: &State, anchors: &Anchors) -> f64 {
        let (z, zd) = split(x);
        self.kinetic_energy(&z, &zd) + self.potential_energy(&z, anchors)
    }

    /// A stance leg's load. `hip_torque` is the motor torque on the leg
    /// (CCW positive; its reaction `-hip_torque` acts on the body segment).
    pub fn leg_load(&self, leg: Leg, hip: &PointMotion, toe: [f64; 2], hip_torque: f64) -> LegLoad {
        let p = &self.params;
        let (_, length) = leg_geometry(hip.position, toe);
        // u: unit vector toe -> hip; w: u turned 90 deg CCW.
        let u = [
            (hip.position[0] - toe[0]) / length,
            (hip.position[1] - toe[1]) / length,
        ];
        let w = [-u[1], u[0]];
        let length_rate = dot(u, hip.velocity);
        let axial = p.leg_stiffness * (p.rest_length(leg) - length) - p.leg_damping * length_rate;
        // Moments about the hip on the massless leg: tau + (toe - hip) x G = 0
        // gives G . w = tau / l; the hip turning about the toe turns the leg
        // angle at (w . P') / l.
        let across = hip_torque / length;
        LegLoad {
            length,
            length_rate,
            axial,
            ground_force: [axial * u[0] + across * w[0], axial * u[1] + across * w[1]],
            angle_rate: dot(w, hip.velocity) / length,
        }
    }

    /// The generalized forces `Q` (everything but `M z''`) and the stance
    /// legs' loads. `rear_hip_torque` acts only while the rear toe is
    /// pinned: a massless leg in the air cannot react a torque.
    pub fn forces(
        &self,
        z: &Coordinates,
        zd: &Coordinates,
        anchors: &Anchors,
        rear_hip_torque: f64,
    ) -> Forces {
        let p = &self.params;
        let mut q = [0.0; DOF];
        let mut legs = [None; 2];
        let mut actuator_power = 0.0;
        let mut dissipated = 0.0;
        for (leg, mass) in [(Leg::Rear, p.rear_mass), (Leg::Front, p.front_mass)] {
            let hip = self.point(BodyPoint::hip(leg), z, zd);
            // Gravity and the velocity-product (Coriolis, centripetal) terms.
            let mut force = [-mass * hip.bias[0], -mass * (p.gravity + hip.bias[1])];
            if let Some(toe) = anchors[leg.index()] {
                let torque = if leg == Leg::Rear {
                    rear_hip_torque
                } else {
                    0.0
                };
                let load = self.leg_load(leg, &hip, toe, torque);
                force[0] += load.ground_force[0];
                force[1] += load.ground_force[1];
                if leg == Leg::Rear {
                    // The reaction on the rear body segment.
                    q[TH2] -= torque;
                    actuator_power += torque * (load.angle_rate - zd[TH2]);
                }
                dissipated += p.leg_damping * load.length_rate * load.length_rate;
                legs[leg.index()] = Some(load);
            }
            for k in 0..DOF {
                q[k] += hip.jacobian[0][k] * force[0] + hip.jacobian[1][k] * force[1];
            }
        }
        let bend_rate = zd[TH3] - zd[TH2];
        let spine = -p.spine_stiffness * (z[TH3] - z[TH2]) - p.spine_damping * bend_rate;
        q[TH3] += spine;
        q[TH2] -= spine;
        dissipated += p.spine_damping * bend_rate * bend_rate;
        Forces {
            generalized: q,
            legs,
            actuator_power,
            dissipated_power: dissipated,
        }
    }

    /// Eq. (4): `z'' = M^-1 Q`; `None` if M is not positive definite (it
    /// always is for positive masses and inertias) or the state is not finite.
    pub fn dynamics(&self, x: &State, anchors: &Anchors, rear_hip_torque: f64) -> Option<Dynamics> {
        let (z, zd) = split(x);
        let forces = self.forces(&z, &zd, anchors, rear_hip_torque);
        let m = self.mass_matrix(&z);
        let m = nalgebra::Matrix4::from_fn(|r, c| m[r][c]);
        let solved = m
            .cholesky()?
            .solve(&nalgebra::Vector4::from_column_slice(&forces.generalized));
        let acceleration: Coordinates = core::array::from_fn(|k| solved[k]);
        acceleration
            .iter()
            .all(|a| a.is_finite())
            .then_some(Dynamics {
                acceleration,
                forces,
            })
    }
}

/// Splits `[z, z']`.
pub fn split(x: &State) -> (Coordinates, Coordinates) {
    (
        core::array::from_fn(|k| x[k]),
        core::array::from_fn(|k| x[DOF + k]),
    )
}

/// Joins `z` and `z'`.
pub fn join(z: &Coordinates, zd: &Coordinates) -> State {
    core::array::from_fn(|k| if k < DOF { z[k] } else { zd[k - DOF] })
}
