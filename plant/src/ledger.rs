//! The energy ledger: where the mechanical energy of the model goes.
//!
//! Between two instants the change of mechanical energy (kinetic, gravity,
//! leg, spine and ground springs: [`Model::energy`]) is the work the
//! actuators did less what was dissipated:
//!
//! `E(t1) - E(t0) = W_motors + W_retraction - D_dampers - R_ground - D_friction`
//!
//! * `W_motors`: the three motors, `tau * d(relative joint angle)` with the
//!   torque held between control ticks, summed exactly over each piece of
//!   integration;
//! * `W_retraction`: the 4-bar linkages, which move each leg spring's rest
//!   length `l`: the leg force `f = -k (r - l) - c (r' - l')` (eq. 15 about
//!   the moving rest length) times `l'`;
//! * `D_dampers`: the leg dampers `c (r' - l')^2`, the spine's `c3 (th3' -
//!   th2')^2` (eq. 14) and the ground's `c_gnd |v_surface|^2` on each toe in
//!   stance (eqs. 16-17; the surface moves with a toe that sticks);
//! * `R_ground`: what the ground spring holds at a liftoff, left in the
//!   relaxing surface (and burnt by its damper), less what a toe landing on
//!   the still relaxing dent takes back;
//! * `D_friction`: with Coulomb friction on, what it takes from a sliding
//!   toe, `-f_x (v_toe - v_surface) = mu f_y |v_toe - v_surface|`
//!   ([`crate::model::Slip`]), never negative.
//!
//! The powers are integrated on each accepted integrator step's continuous
//! extension by 3-point Gauss-Legendre quadrature (order 6, exact for
//! polynomials of degree 5; the steps are below a millisecond, the control
//! period), so what remains of the balance is the integrator's own error in
//! energy (docs/physics-tests.md). The ledger is kept only when asked for
//! ([`crate::Simulator::open_ledger`]); it only reads the integration, and
//! the trajectory is the same to the bit with it or without.

use crate::integrator::{Dense, StepObserver};
use crate::model::{Actuation, DiscreteState, Model, Ramps, State};
use canid_shared::{Coordinate, DOF};

/// Work and dissipation since the ledger was opened, J.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Ledger {
    /// The mechanical energy when the ledger was opened, J.
    pub start_energy: f64,
    /// Work of the rear hip, front hip and spine motors.
    pub motors: f64,
    /// Work of the 4-bar linkages on the leg springs (`integral f l' dt`).
    pub retraction: f64,
    /// Energy the leg, spine and ground dampers dissipated.
    pub damped: f64,
    /// Ground-spring energy left in the surface at liftoffs, less what
    /// toes meeting a relaxing dent took back.
    pub released: f64,
    /// Energy Coulomb friction took from sliding toes.
    pub friction: f64,
}

impl Ledger {
    /// A ledger opened at mechanical energy `energy`.
    pub fn opened_at(energy: f64) -> Ledger {
        Ledger {
            start_energy: energy,
            ..Ledger::default()
        }
    }

    /// Everything that left the mechanical energy: the dampers' share, the
    /// ground's and friction's.
    pub fn dissipated(&self) -> f64 {
        self.damped + self.released + self.friction
    }

    /// The actuators' work less the dissipation: what the energy should
    /// have changed by.
    pub fn net(&self) -> f64 {
        self.motors + self.retraction - self.dissipated()
    }

    /// How far the energy `energy` now is from what the ledger accounts
    /// for, J.
    pub fn residual(&self, energy: f64) -> f64 {
        energy - self.start_energy - self.net()
    }

    /// The size of the flows: the scale a residual is relative to, J.
    pub fn flows(&self) -> f64 {
        self.motors.abs()
            + self.retraction.abs()
            + self.damped
            + self.released.abs()
            + self.friction.abs()
    }

    /// The flows between `earlier` (the same ledger, before) and this one,
    /// as a ledger opened at `earlier_energy`.
    pub fn since(&self, earlier: &Ledger, earlier_energy: f64) -> Ledger {
        Ledger {
            start_energy: earlier_energy,
            motors: self.motors - earlier.motors,
            retraction: self.retraction - earlier.retraction,
            damped: self.damped - earlier.damped,
            released: self.released - earlier.released,
            friction: self.friction - earlier.friction,
        }
    }
}

/// The power the linkages put into the model and the power its dampers and
/// friction take out at one state, W.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Powers {
    /// `sum f_i l_i'` over the legs.
    pub retraction: f64,
    /// The leg, spine and ground dampers' dissipation.
    pub damped: f64,
    /// Coulomb friction's dissipation on the sliding toes.
    pub friction: f64,
}

impl Model {
    /// The linkages', dampers' and friction's powers at `x` with the
    /// contact modes and rest lengths of `discrete`.
    pub fn powers(&self, x: &State, discrete: &DiscreteState) -> Powers {
        use crate::model::{split, Leg};
        let (q, qd) = split(x);
        let p = &self.params;
        let mut out = Powers::default();
        for leg in Leg::BOTH {
            let i = leg.index();
            let (rest, rate) = (discrete.rest_lengths[i], discrete.rest_rates[i]);
            let c = if leg == Leg::Front { p.c4 } else { p.c1 };
            let relative = qd[leg.length().index()] - rate;
            out.retraction += self.leg_force(leg, &q, &qd, rest, rate) * rate;
            out.damped += c * relative * relative;
        }
        let spine = qd[Coordinate::Th3.index()] - qd[Coordinate::Th2.index()];
        out.damped += p.c3 * spine * spine;
        if discrete.anchors.iter().any(Option::is_some) {
            let pose = canid_shared::kinematics::Pose::new(&q);
            for leg in Leg::BOTH {
                let i = leg.index();
                let Some(anchor) = discrete.anchors[i] else {
                    continue;
                };
                let v = self.kinematics.toes[i].velocity(&pose, &qd);
                match &discrete.slips[i] {
                    None => out.damped += p.c_ground * (v[0] * v[0] + v[1] * v[1]),
                    Some(slip) => {
                        // The surface moves at the shear's rate under the
                        // toe, which slides over it.
                        let surface = slip.shear_rate(v[1]);
                        out.damped += p.c_ground * (surface * surface + v[1] * v[1]);
                        let position = self.kinematics.toes[i].position(&pose);
                        let f = self.contact_force(position, v, anchor, Some(slip));
                        out.friction -= f[0] * (v[0] - surface);
                    }
                }
            }
        }
        out
    }
}

/// The work of the torques `actuation` from `x0` to `x1`, J: exact, the
/// torques being held between the two.
pub fn motor_work(actuation: &Actuation, x0: &State, x1: &State) -> f64 {
    use Coordinate::*;
    let moved = |a: Coordinate, b: Coordinate| {
        (x1[a.index()] - x1[b.index()]) - (x0[a.index()] - x0[b.index()])
    };
    actuation.rear_hip * moved(Th1, Th2)
        + actuation.front_hip * moved(Th4, Th3)
        + actuation.spine * moved(Th3, Th2)
}

/// Gauss-Legendre nodes on [-1, 1] and weights, 3 points.
const NODES: [f64; 3] = [-0.774_596_669_241_483_4, 0.0, 0.774_596_669_241_483_4];
const WEIGHTS: [f64; 3] = [5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0];

/// The integrator's observer that sums the powers over each accepted step.
pub(crate) struct PowerQuadrature<'a> {
    /// The model.
    pub model: &'a Model,
    /// The contact modes and rest lengths where no ramp moves them.
    pub discrete: &'a DiscreteState,
    /// The linkages' ramps under way.
    pub ramps: &'a Ramps,
    /// The sums so far, J.
    pub sum: Powers,
}

impl StepObserver<{ 2 * DOF }> for PowerQuadrature<'_> {
    fn step(&mut self, dense: &impl Dense<{ 2 * DOF }>, t0: f64, t1: f64) {
        let half = 0.5 * (t1 - t0);
        let mid = 0.5 * (t0 + t1);
        for (node, weight) in NODES.iter().zip(WEIGHTS) {
            let t = mid + half * node;
            let powers = self
                .model
                .powers(&dense.at(t), &self.discrete.at(self.ramps, t));
            self.sum.retraction += half * weight * powers.retraction;
            self.sum.damped += half * weight * powers.damped;
            self.sum.friction += half * weight * powers.friction;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_quadrature_is_exact_for_degree_five() {
        for degree in 0..=5 {
            let integral: f64 = NODES
                .iter()
                .zip(WEIGHTS)
                .map(|(x, w)| w * x.powi(degree))
                .sum();
            let exact = if degree % 2 == 0 {
                2.0 / f64::from(degree + 1)
            } else {
                0.0
            };
            assert!((integral - exact).abs() < 1e-15, "x^{degree}: {integral}");
        }
    }

    #[test]
    fn a_ledger_balances_what_it_books() {
        let mut l = Ledger::opened_at(50.0);
        l.motors = 9.0;
        l.retraction = 1.5;
        l.damped = 8.0;
        l.released = 0.5;
        l.friction = 0.25;
        assert_eq!(l.net(), 1.75);
        assert_eq!(l.residual(51.75), 0.0);
        assert_eq!(l.flows(), 19.25);
        let earlier = Ledger {
            motors: 4.0,
            ..Ledger::opened_at(50.0)
        };
        let step = l.since(&earlier, 51.0);
        assert_eq!(step.motors, 5.0);
        assert_eq!(step.friction, 0.25);
        assert_eq!(step.residual(51.75), 3.0);
    }
}
