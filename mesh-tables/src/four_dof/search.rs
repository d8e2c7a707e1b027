//! The controller search of Sec. III-B: Newton-Raphson with the Armijo rule
//! (Alg. 3, eqs. 6-9) inside the iterative process of Fig. 4.
//!
//! * **Alg. 3** minimizes `C(u, x)` over `u` for a fixed start `x`: `u(k) =
//!   u(k-1) - alpha H^-1 grad C`. Our H is the generalized Gauss-Newton
//!   matrix `J^T (d2C/dr2) J`, with `J = dr/du` the residual's Jacobian by
//!   forward differences (one step per parameter, [`SearchSettings::difference_steps`]):
//!   the exact Hessian of C but for the residual's own curvature, which
//!   differences of a simulation cannot give cleanly (see the doc).
//!   `alpha = s beta^m` with the least m for which the Armijo test holds:
//!   `C(u(k-1)) - C(u(k)) >= sigma alpha grad C . d` (eq. 9 is printed as
//!   the test that *fails*). It stops when `|u(k) - u(k-1)| < epsilon`,
//!   after `N_max` iterations, or when no `m <= max_backtracks` decreases C.
//! * **Fig. 4** repeats Alg. 3 from the state the last step ended in:
//!   `u(i+1) = Alg3(u(i), x(i))`, `x(i+1) = P(x(i); u(i+1))`, until
//!   `C(u(i+1), x(i+1)) < 1e-2` (or [`SearchSettings::max_outer`] rounds).

use super::control::{project, Controller, CONTROL_DIM};
use super::cost::{residual, CostWeights, Residual, RESIDUAL_DIM};
use super::fixed_point::{find_fixed_point, FixedPointSettings};
use super::section::{to_section, Section, StepMap};
use nalgebra::{SMatrix, SVector};
use serde::Serialize;

type Parameters = [f64; CONTROL_DIM];

/// What Fig. 4 takes as the next round's state `x(i+1)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum StateUpdate {
    /// The paper's: where the step from `x(i)` with `u(i+1)` ended.
    StepEnd,
    /// Ours: the fixed point of `u(i+1)` by Newton from there (the step's
    /// end where Newton fails), so an unstable fixed point is not chased.
    FixedPoint,
}

/// The search's settings (the paper's, and ours where it says nothing).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SearchSettings {
    /// N_max of Alg. 3: 50.
    pub max_iterations: usize,
    /// epsilon of Alg. 3: stop when `|u(k) - u(k-1)| < 1e-13`.
    pub step_tolerance: f64,
    /// sigma of eq. (9): 1e-3.
    pub armijo_sigma: f64,
    /// beta of eq. (9): 1/3.
    pub armijo_beta: f64,
    /// s of eq. (9): 1.
    pub armijo_initial: f64,
    /// Ours: the largest m tried in eq. (9) (beta^20 ~ 3e-10).
    pub max_backtracks: usize,
    /// Eqs. (6), (8): w_p, w_s, C2.
    pub weights: CostWeights,
    /// Fig. 4's threshold on `C(u(i+1), x(i+1))`: 1e-2.
    pub outer_tolerance: f64,
    /// Ours: the most rounds of Fig. 4.
    pub max_outer: usize,
    /// What `x(i+1)` is.
    pub state_update: StateUpdate,
    /// Ours: the forward-difference step of each parameter of `u`.
    pub difference_steps: Parameters,
    /// Ours: the size of a typical change of each parameter, which scales
    /// the damping.
    pub parameter_scales: Parameters,
    /// Ours: the first Levenberg-Marquardt damping mu.
    pub initial_damping: f64,
    /// Ours: mu is divided by this after a full Newton step and multiplied
    /// by it after a backtracked one.
    pub damping_factor: f64,
    /// Ours: mu never falls below this.
    pub min_damping: f64,
}

impl Default for SearchSettings {
    fn default() -> Self {
        SearchSettings {
            max_iterations: 50,
            step_tolerance: 1e-13,
            armijo_sigma: 1e-3,
            armijo_beta: 1.0 / 3.0,
            armijo_initial: 1.0,
            max_backtracks: 20,
            weights: CostWeights::default(),
            outer_tolerance: 1e-2,
            max_outer: 40,
            state_update: StateUpdate::StepEnd,
            // rad, rad, rad/s, 1/s, s, rad: about 1e-5 of each one's range,
            // far above the map's integration noise (~1e-9).
            difference_steps: [1e-5, 1e-5, 1e-4, 1e-3, 1e-6, 1e-5],
            parameter_scales: [0.1, 0.1, 1.0, 10.0, 0.01, 0.1],
            initial_damping: 1.0,
            damping_factor: 10.0,
            min_damping: 1e-9,
        }
    }
}

/// One evaluation of `C(u, x)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// C of eq. (6).
    pub cost: f64,
    /// `[e (cm), dx]`, when the step did not fail.
    pub residual: Option<Residual>,
    /// Where the step ended, when it did not fail.
    pub end: Option<Section>,
    /// Why it failed, when it did.
    pub failure: Option<String>,
}

/// `C(u, x)` for a step from `start` aiming at `target_m`.
pub fn evaluate(
    map: &StepMap,
    start: &Section,
    u: &Parameters,
    target_m: f64,
    weights: &CostWeights,
) -> Evaluation {
    let controller = Controller::from_vector(u);
    let outcome = if controller.is_admissible() {
        map.step(start, &controller)
            .and_then(|r| Ok((r.step_length()?, to_section(&r.end))))
            .map_err(|f| f.to_string())
    } else {
        Err("controller outside its admissible domain".to_string())
    };
    match outcome {
        Ok((length, end)) => {
            let r = residual(length, target_m, start, &end);
            Evaluation {
                cost: weights.cost(&r),
                residual: Some(r),
                end: Some(end),
                failure: None,
            }
        }
        Err(f) => Evaluation {
            cost: weights.failure_cost,
            residual: None,
            end: None,
            failure: Some(f),
        },
    }
}

/// Why Alg. 3 stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum InnerStop {
    /// `|u(k) - u(k-1)| < epsilon`.
    Converged,
    /// N_max iterations.
    IterationLimit,
    /// No Armijo step decreased C.
    NoDescent,
    /// The step from `x` with the starting `u` fails (C = C2: no gradient).
    StartFails,
    /// A step within a difference step of `u` fails.
    DifferenceFails,
    /// The Gauss-Newton matrix is singular.
    SingularHessian,
}

/// What one run of Alg. 3 returned.
#[derive(Debug, Clone, PartialEq)]
pub struct InnerResult {
    /// The last accepted controller.
    pub u: Parameters,
    /// C at it, from the start state.
    pub evaluation: Evaluation,
    /// Accepted iterations.
    pub iterations: usize,
    /// Why it stopped.
    pub stop: InnerStop,
}

/// `J = dr/du` by forward differences from `r(u) = at_u` (backward at the
/// upper bound of the box or next to a failing step).
fn residual_jacobian(
    map: &StepMap,
    start: &Section,
    u: &Parameters,
    at_u: &Residual,
    target_m: f64,
    settings: &SearchSettings,
) -> Option<SMatrix<f64, RESIDUAL_DIM, CONTROL_DIM>> {
    let mut j = SMatrix::<f64, RESIDUAL_DIM, CONTROL_DIM>::zeros();
    for c in 0..CONTROL_DIM {
        let h = settings.difference_steps[c];
        let at = |step: f64| {
            let mut v = *u;
            v[c] += step;
            evaluate(map, start, &v, target_m, &settings.weights).residual
        };
        let (moved, step) = match at(h) {
            Some(r) => (r, h),
            None => (at(-h)?, -h),
        };
        for r in 0..RESIDUAL_DIM {
            j[(r, c)] = (moved[r] - at_u[r]) / step;
        }
    }
    Some(j)
}

/// Alg. 3 from `u0` for the step from `start`.
pub fn newton_armijo(
    map: &StepMap,
    start: &Section,
    u0: &Parameters,
    target_m: f64,
    settings: &SearchSettings,
) -> InnerResult {
    let weights = &settings.weights;
    let mut u = *u0;
    let mut current = evaluate(map, start, &u, target_m, weights);
    let mut mu = settings.initial_damping;
    let mut backtracks = 0;
    let finish = |u, evaluation, iterations, stop| InnerResult {
        u,
        evaluation,
        iterations,
        stop,
    };
    for k in 0..settings.max_iterations {
        let Some(r) = current.residual else {
            return finish(u, current, k, InnerStop::StartFails);
        };
        let Some(j) = residual_jacobian(map, start, &u, &r, target_m, settings) else {
            return finish(u, current, k, InnerStop::DifferenceFails);
        };
        let (g_r, h_r) = weights.derivatives(&r);
        let g_r = SVector::<f64, RESIDUAL_DIM>::from_column_slice(&g_r);
        let h_r = SMatrix::<f64, RESIDUAL_DIM, RESIDUAL_DIM>::from_fn(|a, b| h_r[a][b]);
        let gradient = j.transpose() * g_r;
        let hessian = j.transpose() * h_r * j;
        let damping = SMatrix::<f64, CONTROL_DIM, CONTROL_DIM>::from_fn(|a, b| {
            if a == b {
                mu / (settings.parameter_scales[a] * settings.parameter_scales[a])
            } else {
                0.0
            }
        });
        let Some(direction) = (hessian + damping).cholesky().map(|c| c.solve(&gradient)) else {
            return finish(u, current, k, InnerStop::SingularHessian);
        };
        if std::env::var("DEBUG4").is_ok() {
            eprintln!(
                "k {k} cost {:.4e} mu {mu:.1e} bt {backtracks} e {:.3e} |dx| {:.3e}",
                current.cost,
                r[0],
                r[1..].iter().map(|v| v * v).sum::<f64>().sqrt()
            );
        }
        // Armijo (eq. 9) along the projection arc onto the admissible box
        // (Bertsekas): the first alpha = s beta^m with
        // C(u) - C(u(alpha)) >= sigma grad C . (u - u(alpha)),
        // u(alpha) = project(u - alpha d); inside the box this is eq. (9).
        let mut alpha = settings.armijo_initial;
        let mut accepted = None;
        for m in 0..=settings.max_backtracks {
            backtracks = m;
            let trial = project(&core::array::from_fn(|i| u[i] - alpha * direction[i]));
            let moved: f64 = (0..CONTROL_DIM)
                .map(|i| gradient[i] * (u[i] - trial[i]))
                .sum();
            let e = evaluate(map, start, &trial, target_m, weights);
            if moved > 0.0 && current.cost - e.cost >= settings.armijo_sigma * moved {
                accepted = Some((trial, e));
                break;
            }
            alpha *= settings.armijo_beta;
        }
        let Some((next, e)) = accepted else {
            return finish(u, current, k, InnerStop::NoDescent);
        };
        // Levenberg-Marquardt: towards Newton after a full step, away after backtracking.
        mu = if backtracks == 0 {
            (mu / settings.damping_factor).max(settings.min_damping)
        } else {
            mu * settings.damping_factor
        };
        let change = next
            .iter()
            .zip(&u)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt();
        u = next;
        current = e;
        if change < settings.step_tolerance {
            return finish(u, current, k + 1, InnerStop::Converged);
        }
    }
    finish(
        u,
        current,
        settings.max_iterations,
        InnerStop::IterationLimit,
    )
}

/// One round of Fig. 4.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OuterRound {
    /// Alg. 3's accepted iterations.
    pub iterations: usize,
    /// Why Alg. 3 stopped.
    pub stop: InnerStop,
    /// `C(u(i+1), x(i))`: what Alg. 3 reached.
    pub inner_cost: f64,
    /// `C(u(i+1), x(i+1))`: the test of Fig. 4.
    pub cost: f64,
}

/// What the process of Fig. 4 found.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchResult {
    /// The desired step length L_d, m.
    pub target_m: f64,
    /// The controller found.
    pub u: Parameters,
    /// The state x(i) of the final round.
    pub state: Section,
    /// Every round.
    pub rounds: Vec<OuterRound>,
    /// The final round's C was below the threshold.
    pub converged: bool,
    /// Why it ended without converging, if it did.
    pub failure: Option<String>,
}

/// Fig. 4: Alg. 3 again and again from the state the last step ended in.
pub fn find_controller(
    map: &StepMap,
    start: &Section,
    u0: &Parameters,
    target_m: f64,
    settings: &SearchSettings,
) -> SearchResult {
    let mut x = *start;
    let mut u = *u0;
    let mut rounds = Vec::new();
    let mut failure = None;
    let mut converged = false;
    for _ in 0..settings.max_outer {
        let inner = newton_armijo(map, &x, &u, target_m, settings);
        u = inner.u;
        let Some(end) = inner.evaluation.end else {
            failure = Some(format!(
                "Alg. 3 stopped ({:?}) on a failing step: {}",
                inner.stop,
                inner.evaluation.failure.unwrap_or_default()
            ));
            break;
        };
        x = match settings.state_update {
            StateUpdate::StepEnd => end,
            StateUpdate::FixedPoint => {
                let controller = Controller::from_vector(&u);
                let fp = find_fixed_point(
                    &|s: &Section| map.map(s, &controller),
                    &end,
                    &FixedPointSettings::default(),
                );
                if fp.converged {
                    fp.point
                } else {
                    end
                }
            }
        };
        let next = evaluate(map, &x, &u, target_m, &settings.weights);
        rounds.push(OuterRound {
            iterations: inner.iterations,
            stop: inner.stop,
            inner_cost: inner.evaluation.cost,
            cost: next.cost,
        });
        if next.cost < settings.outer_tolerance {
            converged = true;
            break;
        }
    }
    if !converged && failure.is_none() {
        failure = Some(format!(
            "C above {} after {} rounds",
            settings.outer_tolerance,
            rounds.len()
        ));
    }
    SearchResult {
        target_m,
        u,
        state: x,
        rounds,
        converged,
        failure,
    }
}
