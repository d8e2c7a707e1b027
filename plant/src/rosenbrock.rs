//! Linearly implicit integration for the stiff toe modes: the Rosenbrock-W
//! method ROS34PW2 (Rang and Angermann 2005; order 3, four stages,
//! L-stable, an embedded order-2 solution for the step size and a
//! third-order continuous extension), with exact guard location on that
//! extension as in [`crate::integrator`].
//!
//! Why: the toe masses (43 g) on the ground and leg springs have
//! eigenvalues near -3100 1/s in stance and -1100 1/s in flight. An explicit
//! method is stable only for steps below about 1 ms there, whatever the
//! tolerance; a W-method treats those modes implicitly and takes steps the
//! accuracy asks for.
//!
//! A W-method may use any approximation of the Jacobian and keeps its
//! order. We give it exactly the stiff part: for `M(q) q'' = Q(q, q')` with
//! stiff springs `K` and dampers `C` (leg springs, toe-ground spring-dampers),
//! `J = [[0, I], [-M^-1 K, -M^-1 C]]`. A stage
//! `(I - h gamma J) u = rho` then needs one solve with
//! `W = M + h gamma C + (h gamma)^2 K`, factored once per step:
//! `W u_v = M rho_v - h gamma K rho_q`, `u_q = rho_q + h gamma u_v`.
//!
//! The stages are in Hairer and Wanner's transformed variables
//! (Solving ODEs II, eq. IV.7.4'): no Jacobian-vector products.

// The tableau keeps the published digits (Rang and Angermann 2005, as in
// PETSc's TSROSWRA34PW2), more than an f64 holds.
#![allow(clippy::excessive_precision)]

use crate::integrator::{
    end_of_step, error_norm, guards_at_start, Dense, StepObserver, StepSizeController, Stop,
    Tolerances, Unobserved, Verdict,
};
use canid_shared::DOF;

/// The full state y = [q, qdot].
pub type Vector = [f64; 2 * DOF];

/// A mechanical system `M(q) q'' = Q(t, q, q')` whose stiff forces are
/// linear springs `K` and dampers `C`, seen by the integrator.
///
/// `Q` may depend on time (the 4-bar moves a leg spring's rest length
/// along a path). A stage is evaluated at its time `t0 + alpha_i h`; the
/// Rosenbrock term `gamma_i h^2 df/dt` is left out, which is a W-method's
/// Jacobian with a zero time column: the time dependence is not stiff, and
/// the error control answers for it.
pub trait StiffMechanics {
    /// The system linearized at a step's start: M, K, C there. `Default`
    /// gives the integrator's buffer, which [`StiffMechanics::linearize`]
    /// overwrites.
    type Linearization: Default;
    /// The stage matrix `W = M + s C + s^2 K`, factored.
    type Stage;
    /// `q''` at `(t, q, qd)`, or `None` where the equations cannot be solved.
    fn acceleration(&self, t: f64, q: &[f64; DOF], qd: &[f64; DOF]) -> Option<[f64; DOF]>;
    /// Writes the linearization at `(t, q, qd)` into `out` and returns `q''`
    /// there (one assembly for both). In place: M, K and C are 1.5 KB,
    /// which a returned value copied once more every step.
    fn linearize(
        &self,
        t: f64,
        q: &[f64; DOF],
        qd: &[f64; DOF],
        out: &mut Self::Linearization,
    ) -> Option<[f64; DOF]>;
    /// Factors `W` for the shift `s = h gamma`.
    fn stage(&self, linearization: &Self::Linearization, s: f64) -> Option<Self::Stage>;
    /// Solves `W u_v = M rho_v - s K rho_q` for `u_v`.
    fn solve(
        &self,
        linearization: &Self::Linearization,
        stage: &Self::Stage,
        s: f64,
        rho_q: &[f64; DOF],
        rho_v: &[f64; DOF],
    ) -> [f64; DOF];
}

const STAGES: usize = 4;
/// gamma (the diagonal of Gamma).
const GAMMA: f64 = 4.3586652150845900e-01;
/// alpha (the propagation table), strictly lower triangular.
const ALPHA: [[f64; STAGES]; STAGES] = [
    [0.0, 0.0, 0.0, 0.0],
    [8.7173304301691801e-01, 0.0, 0.0, 0.0],
    [8.4457060015369423e-01, -1.1299064236484185e-01, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
];
/// Gamma, lower triangular with GAMMA on the diagonal.
const GAMMA_TABLE: [[f64; STAGES]; STAGES] = [
    [GAMMA, 0.0, 0.0, 0.0],
    [-8.7173304301691801e-01, GAMMA, 0.0, 0.0],
    [-9.0338057013044082e-01, 5.4180672388095326e-02, GAMMA, 0.0],
    [
        2.4212380706095346e-01,
        -1.2232505839045147e+00,
        5.4526025533510214e-01,
        GAMMA,
    ],
];
/// The order-3 solution's weights.
const B: [f64; STAGES] = [
    2.4212380706095346e-01,
    -1.2232505839045147e+00,
    1.5452602553351020e+00,
    4.3586652150845900e-01,
];
/// The embedded order-2 solution's weights.
const B_EMBEDDED: [f64; STAGES] = [
    3.7810903145819369e-01,
    -9.6042292212423178e-02,
    5.0000000000000000e-01,
    2.1793326075422950e-01,
];
/// The stage times: stage `i` is at `t0 + NODES[i] h`, `NODES[i]` being the
/// row sums of alpha.
const NODES: [f64; STAGES] = [
    0.0,
    ALPHA[1][0],
    ALPHA[2][0] + ALPHA[2][1],
    ALPHA[3][0] + ALPHA[3][1] + ALPHA[3][2],
];
/// The continuous extension: `b_i(theta) = sum_p BINTERP[i][p] theta^(p+1)`.
const BINTERP: [[f64; 3]; STAGES] = [
    [1.0564298455794094, -1.3864882699759573, 0.5721822314575016],
    [2.296429974281067, -8.262611700275677, 4.742931142090097],
    [-1.307599564525376, 7.250979895056055, -4.398120075195578],
    [-1.045260255335102, 2.398120075195581, -0.9169932983520199],
];

/// The tableau in transformed variables.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Transformed {
    /// Gamma^-1.
    gamma_inverse: [[f64; STAGES]; STAGES],
    /// a = alpha Gamma^-1.
    a: [[f64; STAGES]; STAGES],
    /// c = diag(1 / gamma) - Gamma^-1.
    c: [[f64; STAGES]; STAGES],
    /// m = b^T Gamma^-1.
    m: [f64; STAGES],
    /// (b - b_embedded)^T Gamma^-1: the error estimate's weights.
    e: [f64; STAGES],
}

impl Transformed {
    /// Computed at compile time (loops as `while`: const fns have no `for`).
    const fn new() -> Transformed {
        let g = GAMMA_TABLE;
        // Inverse of a lower triangular matrix, column by column.
        let mut inv = [[0.0; STAGES]; STAGES];
        let mut j = 0;
        while j < STAGES {
            inv[j][j] = 1.0 / g[j][j];
            let mut i = j + 1;
            while i < STAGES {
                let mut s = 0.0;
                let mut k = j;
                while k < i {
                    s += g[i][k] * inv[k][j];
                    k += 1;
                }
                inv[i][j] = -s / g[i][i];
                i += 1;
            }
            j += 1;
        }
        let mut a = [[0.0; STAGES]; STAGES];
        let mut c = [[0.0; STAGES]; STAGES];
        let mut m = [0.0; STAGES];
        let mut e = [0.0; STAGES];
        let mut i = 0;
        while i < STAGES {
            let mut j = 0;
            while j < STAGES {
                let mut k = 0;
                while k < STAGES {
                    a[i][j] += ALPHA[i][k] * inv[k][j];
                    k += 1;
                }
                if i != j {
                    c[i][j] = -inv[i][j];
                }
                m[j] += B[i] * inv[i][j];
                e[j] += (B[i] - B_EMBEDDED[i]) * inv[i][j];
                j += 1;
            }
            i += 1;
        }
        Transformed {
            gamma_inverse: inv,
            a,
            c,
            m,
            e,
        }
    }
}

/// The tableau in transformed variables, computed at compile time.
const TABLEAU: Transformed = Transformed::new();

/// One accepted step's continuous extension.
#[derive(Debug, Clone)]
struct DenseStep {
    t0: f64,
    h: f64,
    y0: Vector,
    u: [Vector; STAGES],
    gamma_inverse: [[f64; STAGES]; STAGES],
}

impl Dense<{ 2 * DOF }> for DenseStep {
    fn at(&self, t: f64) -> Vector {
        let theta = ((t - self.t0) / self.h).clamp(0.0, 1.0);
        let powers = [theta, theta * theta, theta * theta * theta];
        let bt: [f64; STAGES] =
            core::array::from_fn(|i| (0..3).map(|p| BINTERP[i][p] * powers[p]).sum());
        let w: [f64; STAGES] =
            core::array::from_fn(|j| (j..STAGES).map(|i| bt[i] * self.gamma_inverse[i][j]).sum());
        let mut y = self.y0;
        for (wj, uj) in w.iter().zip(&self.u) {
            for (yk, uk) in y.iter_mut().zip(uj) {
                *yk += wj * uk;
            }
        }
        y
    }
}

/// The integrator: remembers its step size.
#[derive(Debug, Clone)]
pub struct Ros34pw2 {
    control: StepSizeController,
    /// Acceleration evaluations (each one assembly and one solve) so far.
    pub evaluations: u64,
}

fn split(y: &Vector) -> ([f64; DOF], [f64; DOF]) {
    (
        core::array::from_fn(|i| y[i]),
        core::array::from_fn(|i| y[DOF + i]),
    )
}

impl Ros34pw2 {
    /// A new integrator with a first step guess of `first_step` seconds.
    pub fn new(tolerances: Tolerances, first_step: f64) -> Self {
        Ros34pw2 {
            control: StepSizeController::new(tolerances, first_step),
            evaluations: 0,
        }
    }

    /// Accepted steps so far.
    pub fn accepted_steps(&self) -> u64 {
        self.control.accepted
    }

    /// Rejected steps so far.
    pub fn rejected_steps(&self) -> u64 {
        self.control.rejected
    }

    /// Integrates from `(t, y)` towards `t_end`, stopping at the first guard
    /// crossing; the same contract as [`crate::integrator::Dopri5::integrate`].
    pub fn integrate<S: StiffMechanics, const G: usize>(
        &mut self,
        system: &S,
        guards: &impl Fn(f64, &Vector) -> [f64; G],
        t: &mut f64,
        y: &mut Vector,
        t_end: f64,
    ) -> Stop<{ 2 * DOF }> {
        self.integrate_observed(system, guards, t, y, t_end, &mut Unobserved)
    }

    /// [`Ros34pw2::integrate`], with `observer` shown every accepted step.
    pub fn integrate_observed<S: StiffMechanics, const G: usize>(
        &mut self,
        system: &S,
        guards: &impl Fn(f64, &Vector) -> [f64; G],
        t: &mut f64,
        y: &mut Vector,
        t_end: f64,
        observer: &mut impl StepObserver<{ 2 * DOF }>,
    ) -> Stop<{ 2 * DOF }> {
        let mut g0 = match guards_at_start(guards, *t, y) {
            Ok(g0) => g0,
            Err(stop) => return stop,
        };
        // The linearization at the step's start and q'' there, made when a
        // step starts from a new state (`start` is then None).
        let mut linearization = S::Linearization::default();
        let mut start: Option<[f64; DOF]> = None;
        // The stages of the last attempt, kept here rather than returned
        // (a 512-byte copy per step).
        let mut u = [[0.0; 2 * DOF]; STAGES];
        while *t < t_end {
            let (q0, v0) = split(y);
            if start.is_none() {
                self.evaluations += 1;
                start = system.linearize(*t, &q0, &v0, &mut linearization);
            }
            let Some(a0) = start.as_ref() else {
                return Stop::Failed;
            };
            let (h, remaining) = self.control.trial(*t, t_end);
            let attempt = self.attempt(system, &linearization, a0, *t, y, h, &mut u);
            let (y1, verdict) = match attempt.filter(|a| a.1.is_finite()) {
                // The embedded solution is of order 2: the error goes as h^3.
                Some((y1, err)) => (y1, self.control.judge(err, h, remaining, -1.0 / 3.0)),
                None => (*y, self.control.not_a_number(h)),
            };
            match verdict {
                Verdict::Accept => {}
                Verdict::Retry => continue,
                Verdict::Fail => return Stop::Failed,
            }
            let t1 = *t + h;
            let g1 = guards(t1, &y1);
            let dense = || DenseStep {
                t0: *t,
                h,
                y0: *y,
                u,
                gamma_inverse: TABLEAU.gamma_inverse,
            };
            if let Some(stop) = end_of_step(dense, guards, (*t, &g0), (t1, &g1), observer) {
                return stop;
            }
            *t = t1;
            *y = y1;
            g0 = g1;
            start = None;
        }
        Stop::Reached
    }

    /// One trial step of size `h` from `t0`: the new state and the scaled
    /// error norm, the stages written to `u`; `None` when a stage cannot be
    /// solved.
    #[allow(clippy::too_many_arguments)]
    fn attempt<S: StiffMechanics>(
        &mut self,
        system: &S,
        linearization: &S::Linearization,
        a0: &[f64; DOF],
        t0: f64,
        y: &Vector,
        h: f64,
        u: &mut [Vector; STAGES],
    ) -> Option<(Vector, f64)> {
        let s = h * GAMMA;
        let stage = system.stage(linearization, s)?;
        let tab = &TABLEAU;
        for i in 0..STAGES {
            let mut yi = *y;
            for j in 0..i {
                for k in 0..2 * DOF {
                    yi[k] += tab.a[i][j] * u[j][k];
                }
            }
            let (qi, vi) = split(&yi);
            let acceleration = if i == 0 {
                *a0
            } else {
                self.evaluations += 1;
                system.acceleration(t0 + NODES[i] * h, &qi, &vi)?
            };
            // rho = s (f(Y_i) + sum_j c_ij / h u_j).
            let mut rho_q = vi;
            let mut rho_v = acceleration;
            for j in 0..i {
                let c = tab.c[i][j] / h;
                for k in 0..DOF {
                    rho_q[k] += c * u[j][k];
                    rho_v[k] += c * u[j][DOF + k];
                }
            }
            for k in 0..DOF {
                rho_q[k] *= s;
                rho_v[k] *= s;
            }
            let uv = system.solve(linearization, &stage, s, &rho_q, &rho_v);
            for k in 0..DOF {
                u[i][k] = rho_q[k] + s * uv[k];
                u[i][DOF + k] = uv[k];
            }
        }
        let mut y1 = *y;
        let mut error = [0.0; 2 * DOF];
        for (i, ui) in u.iter().enumerate() {
            for k in 0..2 * DOF {
                y1[k] += tab.m[i] * ui[k];
                error[k] += tab.e[i] * ui[k];
            }
        }
        Some((
            y1,
            error_norm(&self.control.tolerances, y, &y1, |k| error[k]),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Eight damped oscillators `q'' = -k (q - d q0) - c q' + g + p t`: M = I,
    /// with all of k and c treated as stiff; `d` couples a coordinate to
    /// the first one (a spring dragged along by it).
    struct Oscillators {
        k: [f64; DOF],
        c: [f64; DOF],
        g: f64,
        dragged: [f64; DOF],
        /// A force growing with time, `push * t`.
        push: f64,
    }

    impl Oscillators {
        /// The full stiffness matrix, couplings included.
        fn stiffness(&self) -> nalgebra::SMatrix<f64, DOF, DOF> {
            let mut k = nalgebra::SMatrix::<f64, DOF, DOF>::from_diagonal(&self.k.into());
            for i in 0..DOF {
                k[(i, 0)] -= self.k[i] * self.dragged[i];
            }
            k
        }
    }

    impl StiffMechanics for Oscillators {
        type Linearization = ();
        type Stage = nalgebra::LU<f64, nalgebra::Const<DOF>, nalgebra::Const<DOF>>;
        fn acceleration(&self, t: f64, q: &[f64; DOF], qd: &[f64; DOF]) -> Option<[f64; DOF]> {
            Some(core::array::from_fn(|i| {
                -self.k[i] * (q[i] - self.dragged[i] * q[0]) - self.c[i] * qd[i]
                    + self.g
                    + self.push * t
            }))
        }
        fn linearize(
            &self,
            t: f64,
            q: &[f64; DOF],
            qd: &[f64; DOF],
            _: &mut (),
        ) -> Option<[f64; DOF]> {
            self.acceleration(t, q, qd)
        }
        fn stage(&self, _: &(), s: f64) -> Option<Self::Stage> {
            let c = nalgebra::SMatrix::<f64, DOF, DOF>::from_diagonal(&self.c.into());
            let w =
                nalgebra::SMatrix::<f64, DOF, DOF>::identity() + c * s + self.stiffness() * (s * s);
            Some(w.lu())
        }
        fn solve(
            &self,
            _: &(),
            w: &Self::Stage,
            s: f64,
            rho_q: &[f64; DOF],
            rho_v: &[f64; DOF],
        ) -> [f64; DOF] {
            let rhs = nalgebra::SVector::<f64, DOF>::from(*rho_v)
                - self.stiffness() * nalgebra::SVector::<f64, DOF>::from(*rho_q) * s;
            let x = w
                .solve(&rhs)
                .unwrap_or_else(|| nalgebra::SVector::from([f64::NAN; DOF]));
            core::array::from_fn(|i| x[i])
        }
    }

    fn tight() -> Tolerances {
        Tolerances {
            relative: 1e-9,
            absolute: 1e-11,
            ..Tolerances::default()
        }
    }

    #[test]
    fn the_transformed_tableau_is_consistent() {
        let t = TABLEAU;
        // m = b Gamma^-1 reproduces b through Gamma: sum_i m_i Gamma_ij = b_j.
        for j in 0..STAGES {
            let back: f64 = (0..STAGES).map(|i| t.m[i] * GAMMA_TABLE[i][j]).sum();
            assert!((back - B[j]).abs() < 1e-14);
        }
        // The continuous extension ends at the step's solution.
        for i in 0..STAGES {
            let end: f64 = BINTERP[i].iter().sum();
            assert!((end - B[i]).abs() < 1e-12, "{i}: {end}");
        }
        // Order 1 and 2 conditions of the solution: sum b = 1,
        // sum b (alpha + gamma) row sums = 1/2.
        assert!((B.iter().sum::<f64>() - 1.0).abs() < 1e-14);
        let beta: [f64; STAGES] =
            core::array::from_fn(|i| (0..STAGES).map(|j| ALPHA[i][j] + GAMMA_TABLE[i][j]).sum());
        let second: f64 = (0..STAGES).map(|i| B[i] * beta[i]).sum();
        assert!((second - 0.5).abs() < 1e-14, "{second}");
    }

    #[test]
    fn a_damped_oscillator_matches_the_analytic_solution_and_converges_at_order_three() {
        // q'' = -w^2 q - 2 zeta w q', zeta = 0.1, from q = 1 at rest.
        let (w, zeta) = (30.0f64, 0.1f64);
        let wd = w * (1.0 - zeta * zeta).sqrt();
        let exact =
            |t: f64| (-zeta * w * t).exp() * ((wd * t).cos() + zeta * w / wd * (wd * t).sin());
        let sys = Oscillators {
            k: [w * w; DOF],
            c: [2.0 * zeta * w; DOF],
            g: 0.0,
            dragged: [0.0; DOF],
            push: 0.0,
        };
        let none = |_: f64, _: &Vector| [0.0_f64; 0];
        let run = |h: f64| {
            let tol = Tolerances {
                relative: 1.0,
                absolute: 1.0,
                max_step: h,
                ..Tolerances::default()
            };
            let mut int = Ros34pw2::new(tol, h);
            let (mut t, mut y) = (0.0, [0.0; 2 * DOF]);
            y[..DOF].fill(1.0);
            let stop = int.integrate(&sys, &none, &mut t, &mut y, 0.5);
            assert_eq!(stop, Stop::Reached);
            (y[0] - exact(0.5)).abs()
        };
        let (coarse, fine) = (run(2e-3), run(1e-3));
        let order = (coarse / fine).log2();
        assert!(order > 2.7 && order < 3.5, "observed order {order}");
        let mut int = Ros34pw2::new(tight(), 1e-4);
        let (mut t, mut y) = (0.0, [0.0; 2 * DOF]);
        y[..DOF].fill(1.0);
        assert_eq!(
            int.integrate(&sys, &none, &mut t, &mut y, 1.0),
            Stop::Reached
        );
        assert!(
            (y[3] - exact(1.0)).abs() < 1e-7,
            "{} vs {}",
            y[3],
            exact(1.0)
        );
    }

    #[test]
    fn stiff_modes_do_not_limit_the_step() {
        // A slow oscillator drags a stiff, critically damped spring (poles
        // at -1e5 1/s) along: the pair takes no more steps than the slow
        // oscillator alone (within a quarter: the spring is a component to
        // keep accurate too), where an explicit method would need steps below
        // 3e-5 s (more than 30000 of them).
        let run = |stiff: bool| {
            let mut k = [0.0; DOF];
            let mut c = [0.0; DOF];
            let mut dragged = [0.0; DOF];
            k[0] = 100.0;
            if stiff {
                k[7] = 1e10;
                c[7] = 2e5;
                dragged[7] = 1.0;
            }
            let sys = Oscillators {
                k,
                c,
                g: 0.0,
                dragged,
                push: 0.0,
            };
            let tol = Tolerances {
                relative: 1e-5,
                absolute: 1e-7,
                ..Tolerances::default()
            };
            let mut int = Ros34pw2::new(tol, 1e-4);
            let none = |_: f64, _: &Vector| [0.0_f64; 0];
            let (mut t, mut y) = (0.0, [0.0; 2 * DOF]);
            y[0] = 1.0;
            y[7] = if stiff { 1.0 } else { 0.0 };
            assert_eq!(
                int.integrate(&sys, &none, &mut t, &mut y, 1.0),
                Stop::Reached
            );
            assert!((y[0] - 10.0f64.cos()).abs() < 1e-3, "{}", y[0]);
            // Quasi-static: the spring lags its anchor by c q0' / k.
            assert!(
                (y[7] - y[0] * f64::from(u8::from(stiff))).abs() < 2e-4,
                "{}",
                y[7]
            );
            int.accepted_steps() + int.rejected_steps()
        };
        let (slow, both) = (run(false), run(true));
        assert!(
            both as f64 <= 1.25 * slow as f64,
            "{both} steps with the stiff spring, {slow} without"
        );
    }

    #[test]
    fn a_time_dependent_force_is_met_at_each_stage_time() {
        // q'' = p t from rest: q = p t^3 / 6, a cubic, which the order-3
        // method integrates exactly when each stage sees its own time; an
        // observer sees steps that tile the interval.
        struct Tiles(f64, u64);
        impl StepObserver<{ 2 * DOF }> for Tiles {
            fn step(&mut self, dense: &impl Dense<{ 2 * DOF }>, t0: f64, t1: f64) {
                assert_eq!(t0, self.0, "a gap or an overlap");
                let q = dense.at(t1)[0];
                assert!((q - t1 * t1 * t1).abs() < 1e-12, "{q} at {t1}");
                self.0 = t1;
                self.1 += 1;
            }
        }
        let sys = Oscillators {
            k: [0.0; DOF],
            c: [0.0; DOF],
            g: 0.0,
            dragged: [0.0; DOF],
            push: 6.0,
        };
        let none = |_: f64, _: &Vector| [0.0_f64; 0];
        let tol = Tolerances {
            max_step: 0.1,
            ..Tolerances::default()
        };
        let mut int = Ros34pw2::new(tol, 0.1);
        let (mut t, mut y) = (0.0, [0.0; 2 * DOF]);
        let mut tiles = Tiles(0.0, 0);
        let stop = int.integrate_observed(&sys, &none, &mut t, &mut y, 1.0, &mut tiles);
        assert_eq!(stop, Stop::Reached);
        assert!((y[0] - 1.0).abs() < 1e-12, "{}", y[0]);
        assert!((y[DOF] - 3.0).abs() < 1e-12, "{}", y[DOF]);
        assert_eq!(tiles.0, 1.0);
        assert_eq!(tiles.1, int.accepted_steps());
    }

    #[test]
    fn locates_a_falling_ball_touchdown_exactly() {
        let g = 9.81;
        let sys = Oscillators {
            k: [0.0; DOF],
            c: [0.0; DOF],
            g: -g,
            dragged: [0.0; DOF],
            push: 0.0,
        };
        let guard = |_: f64, y: &Vector| [y[0]];
        let mut int = Ros34pw2::new(Tolerances::default(), 1e-3);
        let (mut t, mut y) = (0.0, [0.0; 2 * DOF]);
        y[..DOF].fill(1.0);
        y[DOF..].fill(0.0);
        match int.integrate(&sys, &guard, &mut t, &mut y, 2.0) {
            Stop::Guard { index, time, state } => {
                assert_eq!(index, 0);
                // A quadratic is integrated exactly by an order-3 method.
                assert!((time - (2.0 / g).sqrt()).abs() < 1e-11, "{time}");
                assert!(state[0].abs() < 1e-10);
            }
            other => panic!("no touchdown: {other:?}"),
        }
    }
}
